//! Filled rasterization against resvg (golden comparisons on SVGs and glyphs of two fonts), GPU
//! fill against the CPU fallback, fill rules, empty drawings and bad sizes.

mod common;

use casteljau::raster::{
    fit, mean_gray_difference, output_size, raster_cpu, rasterize, PathRenderer, RasterOptions,
};
use casteljau::raster::{parse_svg, text_drawing, Drawing};
use casteljau::Curve;
use std::path::PathBuf;

/// Mean gray difference allowed against resvg, in 1/255.
const GOLDEN: f64 = 1.5;

fn out_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("casteljau-raster-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn corpus(name: &str) -> String {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// resvg's rendering of an SVG document at `w` × `h` on white, straight RGBA.
fn resvg_png(svg: &str, w: u32, h: u32) -> image::RgbaImage {
    let tree = resvg::usvg::Tree::from_str(svg, &resvg::usvg::Options::default()).expect("usvg");
    let mut pixmap = resvg::tiny_skia::Pixmap::new(w, h).unwrap();
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    let size = tree.size();
    let t =
        resvg::tiny_skia::Transform::from_scale(w as f32 / size.width(), h as f32 / size.height());
    resvg::render(&tree, t, &mut pixmap.as_mut());
    let mut img = image::RgbaImage::new(w, h);
    for (p, q) in img.pixels_mut().zip(pixmap.pixels()) {
        let c = q.demultiply();
        p.0 = [c.red(), c.green(), c.blue(), c.alpha()];
    }
    img
}

/// Write |a − b| (gray, ×8) and both images when a comparison fails; returns the diff path.
fn write_diff(name: &str, a: &image::RgbaImage, b: &image::RgbaImage) -> PathBuf {
    let dir = out_dir();
    let mut diff = image::GrayImage::new(a.width(), a.height());
    for ((d, p), q) in diff.pixels_mut().zip(a.pixels()).zip(b.pixels()) {
        let g = |p: &image::Rgba<u8>| {
            0.299 * f64::from(p.0[0]) + 0.587 * f64::from(p.0[1]) + 0.114 * f64::from(p.0[2])
        };
        d.0 = [(255.0 - ((g(p) - g(q)).abs() * 8.0).min(255.0)) as u8];
    }
    let path = dir.join(format!("{name}-diff.png"));
    diff.save(&path).unwrap();
    a.save(dir.join(format!("{name}-ours.png"))).unwrap();
    b.save(dir.join(format!("{name}-reference.png"))).unwrap();
    path
}

fn options(w: u32, h: u32) -> RasterOptions {
    let mut o = RasterOptions::default();
    o.width = w;
    o.height = h;
    o
}

fn compare(name: &str, ours: &image::RgbaImage, reference: &image::RgbaImage, limit: f64) -> f64 {
    let d = mean_gray_difference(ours, reference).expect("same size");
    eprintln!("{name}: mean gray difference {d:.3}/255");
    if d > limit {
        let p = write_diff(name, ours, reference);
        panic!(
            "{name}: mean difference {d:.3}/255 > {limit}; diff image {}",
            p.display()
        );
    }
    d
}

/// Both backends of ours against resvg, and GPU against CPU.
fn check_svg(name: &str, svg: &str) {
    let drawing = parse_svg(svg, name).expect("parses");
    let (w, h) = output_size(drawing.width, drawing.height, None, None, None).unwrap();
    check_backends(name, &drawing, &resvg_png(svg, w, h));
}

/// Our CPU and GPU images of `drawing` against `reference`, and against each other.
fn check_backends(name: &str, drawing: &Drawing, reference: &image::RgbaImage) {
    let (w, h) = reference.dimensions();
    let cpu = rasterize(None, drawing, &options(w, h)).unwrap();
    compare(&format!("{name} cpu"), &cpu, reference, GOLDEN);
    if let Some(ctx) = common::gpu(name) {
        let gpu = rasterize(Some(&ctx), drawing, &options(w, h)).unwrap();
        compare(&format!("{name} gpu"), &gpu, reference, GOLDEN);
        // The CPU's coverage is the exact area, the GPU's a 16-sample estimate whose error adds
        // up over the many edges of text (0.5–0.6/255 on the glyph rows).
        compare(&format!("{name} gpu vs cpu"), &gpu, &cpu, 1.0);
    }
}

#[test]
fn svg_with_transforms_and_both_fill_rules_matches_resvg() {
    check_svg("transforms_rules", &corpus("transforms_rules.svg"));
}

#[test]
fn svg_arcs_match_resvg() {
    check_svg("arcs", &corpus("arcs.svg"));
}

#[test]
fn thin_shapes_match_resvg() {
    check_svg("thin", &corpus("thin.svg"));
}

#[test]
fn strokes_match_resvg() {
    // Joins, caps, miter limits, dashes, a non-uniform scale, paint-order, stroke-opacity and
    // zero-length subpaths, on both backends.
    check_svg("strokes", &corpus("strokes.svg"));
}

#[test]
fn demo_svg_matches_resvg() {
    check_svg("demo", include_str!("../assets/demo.svg"));
}

/// An SVG path of a glyph run, drawn with ttf-parser independently of our layout code's pen.
fn glyph_svg(font: &[u8], text: &str, size: f64, drawing: &Drawing) -> String {
    struct P(String, f64, f64, f64);
    impl ttf_parser::OutlineBuilder for P {
        fn move_to(&mut self, x: f32, y: f32) {
            let (a, b) = (
                self.1 + f64::from(x) * self.3,
                self.2 - f64::from(y) * self.3,
            );
            self.0 += &format!("M{a} {b}");
        }
        fn line_to(&mut self, x: f32, y: f32) {
            let (a, b) = (
                self.1 + f64::from(x) * self.3,
                self.2 - f64::from(y) * self.3,
            );
            self.0 += &format!("L{a} {b}");
        }
        fn quad_to(&mut self, x1: f32, y1: f32, x: f32, y: f32) {
            let s = self.3;
            self.0 += &format!(
                "Q{} {} {} {}",
                self.1 + f64::from(x1) * s,
                self.2 - f64::from(y1) * s,
                self.1 + f64::from(x) * s,
                self.2 - f64::from(y) * s
            );
        }
        fn curve_to(&mut self, x1: f32, y1: f32, x2: f32, y2: f32, x: f32, y: f32) {
            let s = self.3;
            let (ox, oy) = (self.1, self.2);
            self.0 += &format!(
                "C{} {} {} {} {} {}",
                ox + f64::from(x1) * s,
                oy - f64::from(y1) * s,
                ox + f64::from(x2) * s,
                oy - f64::from(y2) * s,
                ox + f64::from(x) * s,
                oy - f64::from(y) * s
            );
        }
        fn close(&mut self) {
            self.0 += "Z";
        }
    }
    let face = ttf_parser::Face::parse(font, 0).unwrap();
    let scale = size / f64::from(face.units_per_em());
    let margin = size * 0.25;
    let base = margin + f64::from(face.ascender()) * scale;
    let mut x = margin;
    let mut d = P(String::new(), 0.0, base, scale);
    for ch in text.chars() {
        let id = face.glyph_index(ch).unwrap_or(ttf_parser::GlyphId(0));
        d.1 = x;
        face.outline_glyph(id, &mut d);
        x += f64::from(face.glyph_hor_advance(id).unwrap_or(0)) * scale;
    }
    format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}" height="{}"><path d="{}"/></svg>"#,
        drawing.width, drawing.height, d.0
    )
}

fn check_font(name: &str, font: &[u8]) {
    let text = "Quartz glyph 0189 &@ Wavy";
    let size = 40.0;
    let drawing = text_drawing(font, name, text, size).expect("lays out");
    assert!(drawing.warnings.is_empty(), "{:?}", drawing.warnings);
    let (w, h) = (drawing.width as u32, drawing.height as u32);
    check_backends(
        name,
        &drawing,
        &resvg_png(&glyph_svg(font, text, size, &drawing), w, h),
    );
}

#[test]
fn ubuntu_glyphs_match_resvg() {
    check_font("ubuntu-light", epaint_default_fonts::UBUNTU_LIGHT);
}

#[test]
fn hack_glyphs_match_resvg() {
    check_font("hack-regular", epaint_default_fonts::HACK_REGULAR);
}

/// A CFF (OpenType, cubic) font: `CASTELJAU_CFF_FONT`, which `.ci/run` sets to a TeX Gyre font
/// it installs (Debian's `fonts-texgyre`); the two fonts above are TrueType (quadratics).
#[test]
fn cff_glyphs_match_resvg() {
    let Some(path) = std::env::var_os("CASTELJAU_CFF_FONT") else {
        eprintln!(
            "cff_glyphs_match_resvg: skipped: CASTELJAU_CFF_FONT is not set (.ci/run sets it to a TeX Gyre OpenType font)"
        );
        return;
    };
    let font = std::fs::read(&path)
        .unwrap_or_else(|e| panic!("CASTELJAU_CFF_FONT={}: {e}", path.to_string_lossy()));
    let face = ttf_parser::Face::parse(&font, 0).expect("parses");
    assert!(
        face.tables().cff.is_some(),
        "{}: not a CFF font",
        path.to_string_lossy()
    );
    // Its outlines reach the fill as cubics.
    let drawing = text_drawing(&font, "cff", "Quartz", 40.0).expect("lays out");
    let cubics = drawing
        .paths
        .iter()
        .flat_map(|p| p.contours.iter().flatten())
        .filter(|s| s.control_points().len() == 4)
        .count();
    assert!(cubics > 20, "{cubics} cubic segments");
    check_font("cff", &font);
    // Text the font does not cover (its .notdef is empty) is an error that says so.
    let e = text_drawing(&font, "cff.otf", "日本", 40.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("a glyph for none of its characters"), "{e}");
}

/// The centre pixel of the pentagrams: inside under non-zero, outside under even-odd.
#[test]
fn fill_rules_differ_at_the_pentagram_centre() {
    let star = |rule: &str| {
        format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="80" height="80"><path d="M 40 5 L 60.6 68.3 L 6.7 29.2 L 73.3 29.2 L 19.4 68.3 Z" fill="black" fill-rule="{rule}"/></svg>"#
        )
    };
    let ctx = common::gpu("fill_rules");
    for (rule, inside) in [("nonzero", true), ("evenodd", false)] {
        let d = parse_svg(&star(rule), rule).unwrap();
        let mut images = vec![rasterize(None, &d, &options(80, 80)).unwrap()];
        if let Some(ctx) = &ctx {
            images.push(rasterize(Some(ctx), &d, &options(80, 80)).unwrap());
        }
        for img in &images {
            let centre = img.get_pixel(40, 42).0[0];
            let arm = img.get_pixel(40, 15).0[0];
            assert_eq!(arm, 0, "{rule}: an arm is inside under both rules");
            assert_eq!(centre == 0, inside, "{rule}: centre value {centre}");
        }
    }
}

#[test]
fn empty_drawing_is_a_blank_image_and_absurd_sizes_are_refused() {
    let d = parse_svg(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="30" height="20"><g/></svg>"#,
        "empty",
    )
    .unwrap();
    assert!(d.paths.is_empty());
    let mut o = options(30, 20);
    o.background = [10, 20, 30, 255];
    let img = raster_cpu(&fit(&d, 30, 20).unwrap(), &o).unwrap();
    assert_eq!(img.dimensions(), (30, 20));
    assert!(img.pixels().all(|p| p.0 == [10, 20, 30, 255]));
    if let Some(ctx) = common::gpu("empty") {
        let r = PathRenderer::new(&ctx.device).unwrap();
        let img = r.render(&ctx, &fit(&d, 30, 20).unwrap(), &o).unwrap();
        assert!(img.pixels().all(|p| p.0 == [10, 20, 30, 255]));
    }
    for (w, h) in [
        (1_000_000, 1_000_000),
        (0, 10),
        (16_385, 10),
        (16_000, 16_000),
    ] {
        let e = options(w, h).validate().unwrap_err().to_string();
        assert!(e.contains("pixels"), "{e}");
    }
    assert!(output_size(100.0, 50.0, None, None, Some(1e5)).is_err());
    assert_eq!(
        output_size(100.0, 50.0, Some(40), None, None).unwrap(),
        (40, 20)
    );
    assert_eq!(
        output_size(100.0, 50.0, None, None, Some(2.0)).unwrap(),
        (200, 100)
    );
}

#[test]
fn svg_errors_name_the_file_and_reason() {
    let cases = [
        ("<svg", "bad.svg"),
        (r#"<html xmlns="http://www.w3.org/2000/svg"/>"#, "not <svg>"),
        (
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="0" height="10"/>"#,
            "no valid size",
        ),
    ];
    for (text, needle) in cases {
        let e = parse_svg(text, "bad.svg").unwrap_err().to_string();
        assert!(e.starts_with("bad.svg"), "{e}");
        assert!(e.contains(needle), "{text}: {e}");
    }
    // Unsupported elements and malformed attributes are warnings, not errors: one per kind,
    // naming the element and its line.
    let d = parse_svg(
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 0 10"/>"#,
        "empty.svg",
    )
    .unwrap();
    assert!(
        d.paths.is_empty() && d.warnings[0].contains("viewBox"),
        "{d:?}"
    );
    let d = parse_svg(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"10\" height=\"10\">\n<g transform=\"rotate(x)\"/><image href=\"a.png\"/>\n<image href=\"b.png\"/><filter id=\"f\"><feGaussianBlur stdDeviation=\"1\"/></filter><rect width=\"5\" height=\"5\" stroke=\"red\" filter=\"url(#f)\"/></svg>",
        "warn.svg",
    )
    .unwrap();
    // The rect's fill and its stroke.
    assert_eq!(d.paths.len(), 2);
    assert!(d.paths[1].stroke.is_some());
    assert_eq!(d.warnings.len(), 3, "{:?}", d.warnings);
    for (w, needle) in d.warnings.iter().zip([
        "warn.svg:2: <g>: transform",
        "warn.svg:2: <image>",
        "warn.svg:3: <rect>: filters",
    ]) {
        assert!(w.starts_with(needle), "{w}");
    }
    // Bad path data draws up to the error (as SVG says), with a warning naming the line.
    let d = parse_svg(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"><path d="M 0 0 L 5 0 L 5 5 L 1"/></svg>"#,
        "bad-d.svg",
    )
    .unwrap();
    assert_eq!(d.paths.len(), 1);
    assert_eq!(
        d.paths[0].contours[0].len(),
        3,
        "two lines and the closing one"
    );
    assert!(
        d.warnings.len() == 1 && d.warnings[0].contains("bad-d.svg:1: <path>"),
        "{:?}",
        d.warnings
    );
    assert!(text_drawing(b"not a font", "bad.ttf", "a", 10.0)
        .unwrap_err()
        .to_string()
        .starts_with("bad.ttf"));
}

#[test]
fn deep_nesting_is_an_error_naming_the_line_not_a_stack_overflow() {
    let deep = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"10\" height=\"10\">\n{}<rect width=\"5\" height=\"5\"/>{}</svg>",
        "<g>\n".repeat(10_000),
        "</g>".repeat(10_000)
    );
    let e = parse_svg(&deep, "deep.svg").unwrap_err().to_string();
    let limit = casteljau::raster::MAX_DEPTH;
    assert!(
        e.contains("deep.svg") && e.contains(&format!("nested deeper than {limit}")),
        "{e}"
    );
    // The element is named by its line (one <g> per line: the first too deep is on line limit + 2).
    assert!(e.contains(&format!("line {}", limit + 2)), "{e}");
    // Just inside the limit parses.
    let ok = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"10\" height=\"10\">{}<rect width=\"5\" height=\"5\"/>{}</svg>",
        "<g>".repeat(limit - 1),
        "</g>".repeat(limit - 1)
    );
    assert_eq!(parse_svg(&ok, "ok.svg").unwrap().paths.len(), 1);
}

#[test]
fn warnings_name_the_right_line_in_long_documents() {
    // Line numbers come from an index built once (the old per-element scan was quadratic).
    let mut svg =
        String::from("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"10\" height=\"10\">\n");
    for _ in 0..5_000 {
        svg.push_str("<rect width=\"1\" height=\"1\"/>\n");
    }
    svg.push_str("<image href=\"x.png\"/>\n</svg>\n");
    let d = parse_svg(&svg, "long.svg").unwrap();
    assert_eq!(d.paths.len(), 5_000);
    assert!(
        d.warnings.iter().any(|w| w.contains("5002")),
        "{:?}",
        d.warnings
    );
}

/// The font with its `glyf` table overwritten: the table directory still parses, the outlines
/// do not.
fn corrupt_glyf(font: &[u8]) -> Vec<u8> {
    let mut data = font.to_vec();
    let tables = u16::from_be_bytes([data[4], data[5]]) as usize;
    for i in 0..tables {
        let at = 12 + 16 * i;
        if &data[at..at + 4] == b"glyf" {
            let be = |o: usize| {
                u32::from_be_bytes([data[o], data[o + 1], data[o + 2], data[o + 3]]) as usize
            };
            let (offset, len) = (be(at + 8), be(at + 12));
            data[offset..offset + len].fill(0xff);
            return data;
        }
    }
    panic!("the test font has no glyf table");
}

#[test]
fn corrupt_fonts_are_reported_not_drawn_blank() {
    let font = epaint_default_fonts::UBUNTU_LIGHT;
    let bad = corrupt_glyf(font);
    let e = text_drawing(&bad, "corrupt.ttf", "Hello", 32.0)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("corrupt.ttf") && e.contains("could be drawn"),
        "{e}"
    );
    // Blank text is still fine, and a good font draws without warnings.
    assert!(text_drawing(&bad, "corrupt.ttf", "  ", 32.0).is_ok());
    let good = text_drawing(font, "ubuntu.ttf", "Hello", 32.0).unwrap();
    assert!(good.warnings.is_empty(), "{:?}", good.warnings);
    assert_eq!(good.paths.len(), 1);
}

#[test]
fn huge_attribute_values_are_not_echoed_whole() {
    let huge = "x".repeat(5_000_000);
    let svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"10\" height=\"10\"><rect width=\"5\" height=\"5\" fill=\"{huge}\"/></svg>"
    );
    let message = match parse_svg(&svg, "huge.svg") {
        Ok(d) => d.warnings.join("\n"),
        Err(e) => e.to_string(),
    };
    assert!(
        message.contains("5000000 bytes"),
        "{}",
        &message[..message.len().min(300)]
    );
    assert!(message.len() < 400, "message of {} bytes", message.len());
}

#[test]
fn gradients_match_resvg() {
    // Linear with pad, reflect and repeat, bounding-box and user-space units, gradientTransform,
    // stop opacity; radial with a focal point and focal radius, coincident stops, a repeated
    // elliptical ring; a gradient stroke.
    check_svg("gradients", &corpus("gradients.svg"));
}

#[test]
fn clips_masks_and_group_opacity_match_resvg() {
    // Nested clip paths with evenodd and a transformed child, objectBoundingBox clip units, a
    // luminance mask with content units, an alpha mask masked in turn, group opacity.
    check_svg("layers", &corpus("layers.svg"));
}

/// A translucent group is composited as one layer: where its children overlap, the result is
/// the group's colour at the group's opacity, not the children's darkened twice (closed form:
/// crimson at 0.5 over white).
#[test]
fn group_opacity_composites_the_group_once() {
    let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="40" height="20"><g opacity="0.5"><rect width="30" height="20" fill="rgb(220,20,60)"/><rect x="10" width="30" height="20" fill="rgb(220,20,60)"/></g></svg>"#;
    let d = parse_svg(svg, "opacity.svg").unwrap();
    assert_eq!(d.groups.len(), 1);
    let expect = [220u8, 20, 60].map(|c| (0.5 * f64::from(c) + 0.5 * 255.0).round() as i32);
    let mut images = vec![rasterize(None, &d, &options(40, 20)).unwrap()];
    if let Some(ctx) = common::gpu("group_opacity") {
        images.push(rasterize(Some(&ctx), &d, &options(40, 20)).unwrap());
    }
    for img in &images {
        for x in [5, 20, 35] {
            let p = img.get_pixel(x, 10).0;
            for c in 0..3 {
                assert!(
                    (i32::from(p[c]) - expect[c]).abs() <= 1,
                    "pixel {x}: {p:?}, expected {expect:?}"
                );
            }
        }
    }
}

/// `mix-blend-mode` on both backends: closed forms on opaque colours for separable modes, and
/// resvg for every mode (non-separable ones included) over a gradient backdrop.
#[test]
fn blend_modes_match_their_formulas_and_resvg() {
    let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="40" height="20"><rect width="40" height="20" fill="rgb(204,102,51)"/><g style="mix-blend-mode:multiply"><rect x="10" width="30" height="20" fill="rgb(128,128,255)"/></g></svg>"#;
    let d = parse_svg(svg, "multiply.svg").unwrap();
    assert!(d.warnings.is_empty(), "{:?}", d.warnings);
    let expect = [204.0 * 128.0 / 255.0, 102.0 * 128.0 / 255.0, 51.0f64].map(|c| c.round() as i32);
    let mut backends = vec![None];
    let ctx = common::gpu("blend_modes");
    if ctx.is_some() {
        backends.push(ctx.as_ref());
    }
    for ctx in &backends {
        let img = rasterize(*ctx, &d, &options(40, 20)).unwrap();
        let (outside, inside) = (img.get_pixel(5, 10).0, img.get_pixel(25, 10).0);
        assert_eq!(&outside[..3], &[204, 102, 51]);
        for c in 0..3 {
            assert!(
                (i32::from(inside[c]) - expect[c]).abs() <= 1,
                "{inside:?} vs {expect:?}"
            );
        }
    }
    let modes = [
        "multiply",
        "screen",
        "overlay",
        "darken",
        "lighten",
        "color-dodge",
        "color-burn",
        "hard-light",
        "soft-light",
        "difference",
        "exclusion",
        "hue",
        "saturation",
        "color",
        "luminosity",
    ];
    for mode in modes {
        let svg = format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="60" height="30"><linearGradient id="g"><stop offset="0" stop-color="rgb(20,180,90)"/><stop offset="1" stop-color="rgb(250,40,200)"/></linearGradient><rect width="60" height="30" fill="url(#g)"/><g style="mix-blend-mode:{mode}"><rect x="5" y="5" width="50" height="20" fill="rgb(90,60,230)" fill-opacity="0.7"/></g></svg>"#
        );
        let d = parse_svg(&svg, "blend.svg").unwrap();
        let tree = resvg::usvg::Tree::from_str(&svg, &Default::default()).unwrap();
        let mut pixmap = resvg::tiny_skia::Pixmap::new(60, 30).unwrap();
        pixmap.fill(resvg::tiny_skia::Color::WHITE);
        resvg::render(&tree, Default::default(), &mut pixmap.as_mut());
        let reference = image::RgbaImage::from_raw(60, 30, pixmap.take()).unwrap();
        for ctx in &backends {
            let img = rasterize(*ctx, &d, &options(60, 30)).unwrap();
            compare(mode, &img, &reference, GOLDEN);
        }
    }
}

#[test]
fn text_is_drawn_with_the_fonts_given() {
    let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="120" height="40"><text x="5" y="30" font-family="Ubuntu" font-size="24">Hello</text></svg>"#;
    let mut loader = casteljau::raster::SvgLoader::new();
    loader.add_font_data(epaint_default_fonts::UBUNTU_LIGHT.to_vec());
    let d = loader.load(svg, "text.svg").unwrap();
    assert!(!d.paths.is_empty(), "no glyphs drawn");
    let img = rasterize(None, &d, &options(120, 40)).unwrap();
    let ink = img.pixels().filter(|p| p.0[0] < 128).count();
    assert!(ink > 100, "{ink} dark pixels");
    // The glyphs come from the font given: compare with resvg using the same font alone.
    let mut opt = resvg::usvg::Options::default();
    opt.fontdb_mut()
        .load_font_data(epaint_default_fonts::UBUNTU_LIGHT.to_vec());
    let tree = resvg::usvg::Tree::from_str(svg, &opt).unwrap();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(120, 40).unwrap();
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(&tree, Default::default(), &mut pixmap.as_mut());
    let reference = image::RgbaImage::from_raw(120, 40, pixmap.take()).unwrap();
    compare("text", &img, &reference, GOLDEN);
}

/// usvg turns arcs into cubics (kurbo, accuracy 0.1 user units): the deviation stated in the
/// SVG front end's docs, measured on circles from radius 1 to 1000.
#[test]
fn usvg_arcs_stay_within_their_stated_deviation() {
    for r in [1.0, 10.0, 100.0, 370.0, 1000.0] {
        let svg = format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="2100" height="2100"><circle cx="1050" cy="1050" r="{r}"/></svg>"#
        );
        let d = parse_svg(&svg, "circle.svg").unwrap();
        let mut worst = 0.0f64;
        for s in d.segments() {
            let (a, b) = s.interval();
            for i in 0..=200 {
                let p = s.eval(a + (b - a) * f64::from(i) / 200.0).truncate();
                let e = ((p - glam::DVec2::splat(1050.0)).length() - r).abs();
                worst = worst.max(e);
            }
        }
        eprintln!(
            "radius {r}: worst deviation {worst:.3e} ({:.2e} × r)",
            worst / r
        );
        assert!(worst <= 2.8e-4 * r + 1e-4, "radius {r}: {worst}");
        assert!(worst <= 0.1 + 1e-4, "radius {r}: {worst} over usvg's 0.1");
    }
}

#[test]
fn dtd_entities_are_expanded_within_limits() {
    let ok = r#"<?xml version="1.0"?>
<!DOCTYPE svg PUBLIC "-//W3C//DTD SVG 1.1//EN" "http://www.w3.org/Graphics/SVG/1.1/DTD/svg11.dtd" [
  <!ENTITY shape "M 0 0 L 10 0 L 10 10 Z">
]>
<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"><path d="&shape;"/></svg>"#;
    let d = parse_svg(ok, "dtd.svg").unwrap();
    assert_eq!(d.paths.len(), 1);
    let laughs = format!(
        "<?xml version=\"1.0\"?>\n<!DOCTYPE svg [\n<!ENTITY a \"lol\">\n{}]>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"10\" height=\"10\"><desc>&j;</desc></svg>",
        (b'b'..=b'j')
            .map(|c| format!(
                "<!ENTITY {} \"{}\">\n",
                c as char,
                format!("&{};", (c - 1) as char).repeat(10)
            ))
            .collect::<String>()
    );
    let e = parse_svg(&laughs, "laughs.svg").unwrap_err().to_string();
    assert!(e.starts_with("laughs.svg"), "{e}");
    let external = r#"<?xml version="1.0"?>
<!DOCTYPE svg [<!ENTITY x SYSTEM "file:///etc/passwd">]>
<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"><desc>&x;</desc></svg>"#;
    match parse_svg(external, "external.svg") {
        Err(e) => assert!(e.to_string().starts_with("external.svg"), "{e}"),
        Ok(d) => assert!(d.paths.is_empty()),
    }
}

/// One renderer draws many images: its cached frames and render targets carry nothing from one
/// image into the next (sizes change, groups come and go).
#[test]
fn a_renderer_reused_across_images_draws_each_as_if_fresh() {
    let Some(ctx) = common::gpu("renderer_reuse") else {
        return;
    };
    let layers = parse_svg(&corpus("layers.svg"), "layers.svg").unwrap();
    let gradients = parse_svg(&corpus("gradients.svg"), "gradients.svg").unwrap();
    let shared = PathRenderer::new(&ctx.device).unwrap();
    let draw = |r: &PathRenderer, d: &Drawing, w: u32, h: u32| {
        r.render(&ctx, &fit(d, w, h).unwrap(), &options(w, h))
            .unwrap()
    };
    let first = draw(&shared, &layers, 120, 100);
    let other = draw(&shared, &gradients, 96, 80);
    let again = draw(&shared, &layers, 120, 100);
    assert_eq!(first, again);
    let fresh = PathRenderer::new(&ctx.device).unwrap();
    assert_eq!(other, draw(&fresh, &gradients, 96, 80));
}

/// Nested patterns multiply their tiles: a document that would expand past `MAX_PATHS` is an
/// error naming the file, found before the memory is spent.
#[test]
fn pattern_bombs_are_refused() {
    let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="1000" height="1000">
<defs>
<pattern id="a" width="1" height="1" patternUnits="userSpaceOnUse"><rect width="0.5" height="0.5"/></pattern>
<pattern id="b" width="10" height="10" patternUnits="userSpaceOnUse"><rect width="10" height="10" fill="url(#a)"/></pattern>
</defs>
<rect width="1000" height="1000" fill="url(#b)"/></svg>"#;
    let e = parse_svg(svg, "bomb.svg").unwrap_err().to_string();
    assert!(
        e.starts_with("bomb.svg") && e.contains(&casteljau::raster::MAX_PATHS.to_string()),
        "{e}"
    );
    // A modest pattern draws, on both backends alike.
    let ok = svg.replace(
        "<rect width=\"1000\" height=\"1000\"",
        "<rect width=\"30\" height=\"30\"",
    );
    let d = parse_svg(&ok, "ok.svg").unwrap();
    assert!(d.paths.len() > 100, "{}", d.paths.len());
}

/// A dash pattern too fine to cut within the dash limit leaves that stroke out with one warning
/// naming the element and its line (resvg warns too) and the rest of the file drawn; the
/// library's dashing still refuses it.
#[test]
fn a_stroke_with_too_many_dashes_is_left_out_with_a_warning() {
    let d = parse_svg(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="30" height="20">
  <rect width="10" height="20" fill="red"/>
  <path id="fine" d="M0 10 C 10 0 20 20 30 10" fill="none" stroke="blue" stroke-width="4" stroke-dasharray="0.00001"/>
</svg>"#,
        "dashes.svg",
    )
    .unwrap();
    assert_eq!(d.warnings.len(), 1, "{:?}", d.warnings);
    // The warning names the element and its line.
    assert!(
        d.warnings[0].starts_with("dashes.svg:3: path \"fine\"")
            && d.warnings[0].contains("left unpainted"),
        "{:?}",
        d.warnings
    );
    assert!(d.paths.iter().all(|p| p.stroke.is_none()));
    let o = options(30, 20);
    let img = raster_cpu(&fit(&d, 30, 20).unwrap(), &o).unwrap();
    assert_eq!(img.get_pixel(5, 10).0, [255, 0, 0, 255]);
    assert_eq!(img.get_pixel(20, 10).0, [255, 255, 255, 255]);
    if let Some(ctx) = common::gpu("too_many_dashes") {
        let r = PathRenderer::new(&ctx.device).unwrap();
        let gpu = r.render(&ctx, &fit(&d, 30, 20).unwrap(), &o).unwrap();
        assert_eq!(gpu.get_pixel(5, 10).0, [255, 0, 0, 255]);
        assert_eq!(gpu.get_pixel(20, 10).0, [255, 255, 255, 255]);
    }
    // The same pattern through the library is an error naming the dash.
    let line = casteljau::stroke::Subpath::open(vec![casteljau::Segment::Polynomial(
        casteljau::BezierCurve::new_2d(&[glam::DVec2::ZERO, glam::DVec2::new(30.0, 0.0)]).unwrap(),
    )]);
    let style = casteljau::stroke::StrokeStyle::width(4.0).dash(&[0.00001], 0.0);
    let e = casteljau::stroke::dash_subpaths(&[line], &style, 1e-9)
        .unwrap_err()
        .to_string();
    assert!(e.contains("dash") && e.contains("more than"), "{e}");
}

/// A stroke without an id whose dashes are too fine is named by the element that sets its
/// pattern, with its line: the path itself, or the group it inherits the pattern from (and how
/// many other elements set the same one).
#[test]
fn too_fine_dashes_without_an_id_name_the_element_and_its_line() {
    let warning = |svg: &str| {
        let d = parse_svg(svg, "fine.svg").unwrap();
        assert_eq!(d.warnings.len(), 1, "{:?}", d.warnings);
        assert!(d.warnings[0].contains("left unpainted"), "{:?}", d.warnings);
        d.warnings[0].clone()
    };
    let own = warning(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="30" height="20">
  <rect width="10" height="20" fill="red"/>
  <path d="M0 10 C 10 0 20 20 30 10" fill="none" stroke="blue" stroke-dasharray="0.00001"/>
</svg>"#,
    );
    assert!(own.starts_with("fine.svg:3: <path>:"), "{own}");
    let inherited = warning(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="30" height="20">
  <g style="stroke:blue; stroke-dasharray: 0.00001 0.00002 0.00001">
    <path d="M0 10 C 10 0 20 20 30 10" fill="none"/>
  </g>
  <path d="M0 5 H 30" stroke="green" stroke-dasharray="0.00001, 0.00002, 0.00001"/>
</svg>"#,
    );
    assert!(
        inherited.starts_with("fine.svg:2: <g> (or one of 1 other elements"),
        "{inherited}"
    );
}

/// A document of fractional size (Inkscape's A4 is 744.09 × 1052.36) is drawn at its natural
/// size as resvg draws it: one unit a pixel, the canvas rounded, never stretched. A black
/// rectangle at x = 90..100 of a 100.4 × 50.4 document has crisp edges at 90 and 100 on both
/// backends; an explicit size still scales.
#[test]
fn a_fractional_document_is_drawn_at_its_natural_size_unstretched() {
    use casteljau::raster::{fit_to, output_fit};
    let d = parse_svg(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="100.4" height="50.4" viewBox="0 0 100.4 50.4"><rect x="90" y="10" width="10" height="30" fill="black"/></svg>"#,
        "fractional",
    )
    .unwrap();
    let f = output_fit(d.width, d.height, None, None, None).unwrap();
    assert_eq!((f.width, f.height), (100, 50));
    assert_eq!(f.scale, glam::DVec2::ONE);
    let check = |img: &image::RgbaImage, backend: &str| {
        assert_eq!(img.dimensions(), (100, 50));
        let gray = |x: u32, y: u32| img.get_pixel(x, y).0[0];
        for y in [10, 25, 39] {
            assert_eq!(gray(89, y), 255, "{backend}: column 89, row {y}");
            for x in [90, 95, 99] {
                assert_eq!(gray(x, y), 0, "{backend}: column {x}, row {y}");
            }
        }
        assert_eq!(gray(95, 9), 255, "{backend}: row 9");
        assert_eq!(gray(95, 40), 255, "{backend}: row 40");
    };
    let o = options(f.width, f.height);
    let fitted = fit_to(&d, &f).unwrap();
    check(&raster_cpu(&fitted, &o).unwrap(), "cpu");
    if let Some(ctx) = common::gpu("fractional") {
        let r = PathRenderer::new(&ctx.device).unwrap();
        check(&r.render(&ctx, &fitted, &o).unwrap(), "gpu");
    }
    // Explicit sizes: one side keeps the aspect ratio with one scale, both sides stretch.
    let f = output_fit(100.4, 50.4, Some(201), None, None).unwrap();
    assert_eq!((f.width, f.height), (201, 101));
    assert_eq!(f.scale.x, f.scale.y);
    let f = output_fit(100.4, 50.4, Some(100), Some(100), None).unwrap();
    assert!((f.scale.y - 100.0 / 50.4).abs() < 1e-12);
    let f = output_fit(100.4, 50.4, None, None, Some(2.0)).unwrap();
    assert_eq!(
        (f.width, f.height, f.scale),
        (201, 101, glam::DVec2::splat(2.0))
    );
}

/// A stroke thinner than a pixel is a smooth faint line of the right ink, as resvg and Skia draw
/// it (1 px wide, coverage scaled by the width), not a dotted or vanished sliver: a 0.05-px line
/// at 45° puts its area's worth of ink within 10 %, no pixel above 0.25, and ink on every row
/// it crosses. The GPU follows the same rule; its coverage is a sample count, and its 16-sample
/// pattern (4× MSAA on a 2 × 2 grid) under-counts a 45° band (by 12 % for a plain 1-px line,
/// 17 % with 8-bit blending at 5 % opacity) and the 64-sample one over-counts it (+6 %, +11 %),
/// so it is held to 20 %.
#[test]
fn a_sub_pixel_stroke_is_a_smooth_faint_line_of_its_area() {
    let d = parse_svg(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100"><path d="M10 10 L90 90" stroke="black" stroke-width="0.05"/></svg>"#,
        "hairline",
    )
    .unwrap();
    let area = 0.05 * 80.0 * std::f64::consts::SQRT_2;
    let check = |img: &image::RgbaImage, backend: &str, within: f64| {
        let ink = |x: u32, y: u32| 1.0 - f64::from(img.get_pixel(x, y).0[0]) / 255.0;
        let mut total = 0.0;
        let mut most: f64 = 0.0;
        for y in 0..100 {
            let row: f64 = (0..100).map(|x| ink(x, y)).sum();
            if (11..89).contains(&y) {
                assert!(row > 0.02, "{backend}: row {y} has no ink ({row})");
            }
            total += row;
            most = most.max((0..100).map(|x| ink(x, y)).fold(0.0, f64::max));
        }
        assert!(
            (total / area - 1.0).abs() <= within,
            "{backend}: ink {total:.3} px², want {area:.3} ± {} %",
            within * 100.0
        );
        assert!(most <= 0.25, "{backend}: a pixel of coverage {most:.3}");
    };
    let mut o = options(100, 100);
    check(&rasterize(None, &d, &o).unwrap(), "cpu", 0.10);
    if let Some(ctx) = common::gpu("hairline") {
        check(&rasterize(Some(&ctx), &d, &o).unwrap(), "gpu", 0.20);
        o.samples_per_pixel = 64;
        check(&rasterize(Some(&ctx), &d, &o).unwrap(), "gpu at 64", 0.20);
    }
}

/// Drawing an SVG as it is converted (`rasterize_svg_cpu`, what `casteljau raster --backend cpu`
/// runs: parts of the drawing painted and dropped in turn) gives the image of the whole drawing
/// painted at once, to the byte: over the test corpus (groups, masks, clips, patterns, strokes,
/// gradients) and a document of 700 paths with layers among them, longer than one part.
#[test]
fn a_document_drawn_as_it_is_converted_matches_the_whole_drawing() {
    use casteljau::raster::{fit_to, output_fit, rasterize_svg_cpu, SvgLoader};
    let mut many =
        String::from(r#"<svg xmlns="http://www.w3.org/2000/svg" width="120" height="90">"#);
    for i in 0..700 {
        let (x, y) = ((i * 37) % 110, (i * 53) % 80);
        match i % 7 {
            0 => many.push_str(&format!(
                r#"<g opacity="0.5"><rect x="{x}" y="{y}" width="9" height="7" fill="teal"/><circle cx="{x}" cy="{y}" r="3" fill="red"/></g>"#
            )),
            1 => many.push_str(&format!(
                r#"<path d="M{x} {y} l8 5" stroke="navy" stroke-width="0.4" fill="none"/>"#
            )),
            _ => many.push_str(&format!(
                r##"<rect x="{x}.3" y="{y}.6" width="5" height="4" fill="#{:03x}" fill-opacity="0.8"/>"##,
                (i * 97) % 4096
            )),
        }
    }
    many.push_str("</svg>");
    let loader = SvgLoader::new();
    let mut docs: Vec<(String, String)> =
        ["layers.svg", "strokes.svg", "gradients.svg", "thin.svg"]
            .iter()
            .map(|n| (n.to_string(), corpus(n)))
            .collect();
    docs.push(("many".into(), many));
    for (name, text) in &docs {
        let whole = loader.load(text, name).unwrap();
        let fit = output_fit(whole.width, whole.height, None, None, Some(1.5)).unwrap();
        let o = options(fit.width, fit.height);
        let want = raster_cpu(&fit_to(&whole, &fit).unwrap(), &o).unwrap();
        let got = rasterize_svg_cpu(&loader, text, name, |_, _| Ok((o, fit))).unwrap();
        assert_eq!(got.paths, whole.paths.len(), "{name}: paths");
        assert_eq!(got.warnings, whole.warnings, "{name}: warnings");
        assert!(got.image == want, "{name}: the streamed image differs");
    }
}

/// Hairlines of traced art: a polyline of 320 segments a quarter pixel long, a dashed hairline
/// and one in a group at half opacity (at y = 70.3, so that its 1-px quad reaches into the row
/// above its centreline's box: the group's layer must hold it) each put down its area's ink (width × drawn length ×
/// opacity) within 10 % on the CPU.
#[test]
fn hairlines_of_many_short_segments_and_dashes_put_down_their_ink() {
    let mut d = String::from("M10 50");
    for i in 0..320 {
        d.push_str(if i % 2 == 0 {
            " l0.25 0.02"
        } else {
            " l0.25 -0.02"
        });
    }
    let length = 320.0 * (0.25f64 * 0.25 + 0.02 * 0.02).sqrt();
    // The last in a group at half opacity: its layer (the group's box) holds the whole 1-px line.
    for (name, attrs, drawn) in [
        ("polyline", format!(r#"d="{d}""#), length),
        (
            "dashed",
            r#"d="M10 30 L90 30" stroke-dasharray="2 2""#.to_string(),
            40.0,
        ),
        ("grouped", r#"d="M10.2 70.3 L90.2 70.3""#.to_string(), 40.5),
    ] {
        let path = format!(r#"<path {attrs} fill="none" stroke="black" stroke-width="0.1"/>"#);
        let body = if name == "grouped" {
            // Two children, so that the group is a layer (usvg moves a lone child's opacity
            // onto it); the rectangle adds 0.1 × 1 at half opacity.
            format!(r#"<g opacity="0.5">{path}<rect x="95" y="70.4" width="1" height="0.1"/></g>"#)
        } else {
            path
        };
        let svg = format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100">{body}</svg>"#
        );
        let doc = parse_svg(&svg, name).unwrap();
        let img = rasterize(None, &doc, &options(100, 100)).unwrap();
        let ink: f64 = img.pixels().map(|p| 1.0 - f64::from(p.0[0]) / 255.0).sum();
        let want = 0.1 * drawn;
        assert!(
            (ink / want - 1.0).abs() <= 0.10,
            "{name}: ink {ink:.3} px², want {want:.3}"
        );
    }
}

/// The PNG writer keeps every pixel: RGBA images as they are, opaque ones as RGB.
#[test]
fn png_files_decode_to_the_image_written() {
    let mut img = image::RgbaImage::from_fn(37, 11, |x, y| {
        image::Rgba([(x * 7) as u8, (y * 23) as u8, (x * y) as u8, 255])
    });
    for translucent in [false, true] {
        if translucent {
            img.put_pixel(3, 4, image::Rgba([10, 20, 30, 40]));
        }
        let bytes = casteljau::raster::encode_png(&img).unwrap();
        let back = image::load_from_memory(&bytes).unwrap();
        assert_eq!(back.color().has_alpha(), translucent);
        assert!(back.to_rgba8() == img, "translucent {translucent}");
    }
}
