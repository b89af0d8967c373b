//! The `vello_cpu` peer row: usvg's tree drawn through `vello_cpu::RenderContext` (one thread),
//! as a renderer embedding `vello_cpu` for SVG would: fills and strokes with solid and gradient
//! paints, groups with opacity and blend modes, clip paths and masks as alpha and luminance
//! masks rendered on contexts of their own, text through its outlines. Patterns and images are
//! left out (drawn as nothing), as they are a small share of both corpora.

use super::Engine;
use resvg::usvg;
use vello_cpu::color::{AlphaColor, Srgb};
use vello_cpu::kurbo::{self, Affine, BezPath};
use vello_cpu::peniko::{self, BlendMode, ColorStop, Compose, Extend, Fill, Mix};
use vello_cpu::{Mask, Pixmap, RenderContext, Resources};

pub(super) struct VelloCpu {
    /// The same usvg options as resvg's row.
    fonts: casteljau::raster::SvgLoader,
}

impl VelloCpu {
    pub(super) fn new() -> Self {
        VelloCpu {
            fonts: casteljau::raster::SvgLoader::new(),
        }
    }
}

impl Engine for VelloCpu {
    fn name(&self) -> &'static str {
        "vello_cpu 0.5"
    }
    fn render(&self, _: &str, text: &str) -> Option<image::RgbaImage> {
        let tree = usvg::Tree::from_str(text, self.fonts.usvg_options()).ok()?;
        let size = tree.size().to_int_size();
        let (w, h) = (
            u16::try_from(size.width()).ok()?,
            u16::try_from(size.height()).ok()?,
        );
        let pixmap = draw(tree.root(), Affine::IDENTITY, w, h, false);
        let data = pixmap.take_rgba8(vello_cpu::peniko::ImageAlphaType::Alpha);
        image::RgbaImage::from_raw(u32::from(w), u32::from(h), data)
    }
    fn encode(&self, img: &image::RgbaImage) -> Vec<u8> {
        // The same encoder as resvg's row.
        super::png_defaults(img)
    }
}

/// `group` drawn on a new `w` × `h` pixmap under `ts`; `clip` draws every path opaque white
/// (a clip path's coverage).
fn draw(group: &usvg::Group, ts: Affine, w: u16, h: u16, clip: bool) -> Pixmap {
    let mut ctx = RenderContext::new(w, h);
    children(&mut ctx, group, ts, w, h, clip);
    let mut pixmap = Pixmap::new(w, h);
    ctx.flush();
    ctx.render(&mut pixmap, &mut Resources::new());
    pixmap
}

fn affine(t: usvg::Transform) -> Affine {
    Affine::new([t.sx, t.ky, t.kx, t.sy, t.tx, t.ty].map(f64::from))
}

fn children(ctx: &mut RenderContext, group: &usvg::Group, ts: Affine, w: u16, h: u16, clip: bool) {
    for node in group.children() {
        match node {
            usvg::Node::Group(g) => draw_group(ctx, g, ts, w, h, clip),
            usvg::Node::Path(p) => draw_path(ctx, p, ts, clip),
            usvg::Node::Text(t) => draw_group(ctx, t.flattened(), ts, w, h, clip),
            usvg::Node::Image(_) => {}
        }
    }
}

fn draw_group(ctx: &mut RenderContext, g: &usvg::Group, ts: Affine, w: u16, h: u16, clip: bool) {
    let ts = ts * affine(g.transform());
    let mut masks: Vec<Mask> = Vec::new();
    if let Some(c) = g.clip_path() {
        let cts = ts * affine(c.transform());
        masks.push(Mask::new_alpha(&draw(c.root(), cts, w, h, true)));
    }
    let mut mask = g.mask();
    while let Some(m) = mask {
        let content = draw(m.root(), ts, w, h, false);
        masks.push(match m.kind() {
            usvg::MaskType::Alpha => Mask::new_alpha(&content),
            usvg::MaskType::Luminance => Mask::new_luminance(&content),
        });
        mask = m.mask();
    }
    let opacity = g.opacity().get();
    let blend = blend_mode(g.blend_mode());
    let layers = masks.len() + usize::from(opacity < 1.0 || blend.is_some());
    for m in masks {
        ctx.push_mask_layer(m);
    }
    if opacity < 1.0 || blend.is_some() {
        ctx.push_layer(None, blend, Some(opacity), None, None);
    }
    children(ctx, g, ts, w, h, clip);
    for _ in 0..layers {
        ctx.pop_layer();
    }
}

fn blend_mode(m: usvg::BlendMode) -> Option<BlendMode> {
    use usvg::BlendMode as B;
    let mix = match m {
        B::Normal => return None,
        B::Multiply => Mix::Multiply,
        B::Screen => Mix::Screen,
        B::Overlay => Mix::Overlay,
        B::Darken => Mix::Darken,
        B::Lighten => Mix::Lighten,
        B::ColorDodge => Mix::ColorDodge,
        B::ColorBurn => Mix::ColorBurn,
        B::HardLight => Mix::HardLight,
        B::SoftLight => Mix::SoftLight,
        B::Difference => Mix::Difference,
        B::Exclusion => Mix::Exclusion,
        B::Hue => Mix::Hue,
        B::Saturation => Mix::Saturation,
        B::Color => Mix::Color,
        B::Luminosity => Mix::Luminosity,
        B::PlusLighter => return Some(BlendMode::new(Mix::Normal, Compose::PlusLighter)),
    };
    Some(BlendMode::new(mix, Compose::SrcOver))
}

fn bez(path: &usvg::tiny_skia_path::Path) -> BezPath {
    use usvg::tiny_skia_path::PathSegment as S;
    let p = |q: usvg::tiny_skia_path::Point| kurbo::Point::new(f64::from(q.x), f64::from(q.y));
    let mut out = BezPath::new();
    for s in path.segments() {
        match s {
            S::MoveTo(a) => out.move_to(p(a)),
            S::LineTo(a) => out.line_to(p(a)),
            S::QuadTo(a, b) => out.quad_to(p(a), p(b)),
            S::CubicTo(a, b, c) => out.curve_to(p(a), p(b), p(c)),
            S::Close => out.close_path(),
        }
    }
    out
}

/// Set `paint` at `opacity` on `ctx`; `false` when it is a pattern (left out).
fn set_paint(ctx: &mut RenderContext, paint: &usvg::Paint, opacity: f32) -> bool {
    let color = |c: usvg::Color, a: f32| {
        AlphaColor::<Srgb>::from_rgba8(c.red, c.green, c.blue, (a * 255.0).round() as u8)
    };
    let stops = |s: &[usvg::Stop]| -> Vec<ColorStop> {
        s.iter()
            .map(|s| {
                ColorStop::from((
                    s.offset().get(),
                    color(s.color(), s.opacity().get() * opacity),
                ))
            })
            .collect()
    };
    let extend = |m: usvg::SpreadMethod| match m {
        usvg::SpreadMethod::Pad => Extend::Pad,
        usvg::SpreadMethod::Reflect => Extend::Reflect,
        usvg::SpreadMethod::Repeat => Extend::Repeat,
    };
    match paint {
        usvg::Paint::Color(c) => {
            ctx.set_paint(color(*c, opacity));
            ctx.reset_paint_transform();
        }
        usvg::Paint::LinearGradient(g) => {
            let grad = peniko::Gradient::new_linear(
                (f64::from(g.x1()), f64::from(g.y1())),
                (f64::from(g.x2()), f64::from(g.y2())),
            )
            .with_extend(extend(g.spread_method()))
            .with_stops(stops(g.stops()).as_slice());
            ctx.set_paint(grad);
            ctx.set_paint_transform(affine(g.transform()));
        }
        usvg::Paint::RadialGradient(g) => {
            let grad = peniko::Gradient::new_two_point_radial(
                (f64::from(g.fx()), f64::from(g.fy())),
                g.fr().get(),
                (f64::from(g.cx()), f64::from(g.cy())),
                g.r().get(),
            )
            .with_extend(extend(g.spread_method()))
            .with_stops(stops(g.stops()).as_slice());
            ctx.set_paint(grad);
            ctx.set_paint_transform(affine(g.transform()));
        }
        usvg::Paint::Pattern(_) => return false,
    }
    true
}

fn draw_path(ctx: &mut RenderContext, p: &usvg::Path, ts: Affine, clip: bool) {
    if !p.is_visible() {
        return;
    }
    let path = bez(p.data());
    ctx.set_transform(ts);
    let fill = |ctx: &mut RenderContext| {
        let Some(f) = p.fill() else {
            return;
        };
        let ok = if clip {
            ctx.set_paint(AlphaColor::<Srgb>::from_rgba8(255, 255, 255, 255));
            true
        } else {
            set_paint(ctx, f.paint(), f.opacity().get())
        };
        if ok {
            ctx.set_fill_rule(match f.rule() {
                usvg::FillRule::NonZero => Fill::NonZero,
                usvg::FillRule::EvenOdd => Fill::EvenOdd,
            });
            ctx.fill_path(&path);
        }
    };
    let stroke = |ctx: &mut RenderContext| {
        let Some(s) = p.stroke() else {
            return;
        };
        if clip || !set_paint(ctx, s.paint(), s.opacity().get()) {
            return;
        }
        let mut k = kurbo::Stroke::new(f64::from(s.width().get()))
            .with_miter_limit(f64::from(s.miterlimit().get()))
            .with_join(match s.linejoin() {
                usvg::LineJoin::Miter | usvg::LineJoin::MiterClip => kurbo::Join::Miter,
                usvg::LineJoin::Round => kurbo::Join::Round,
                usvg::LineJoin::Bevel => kurbo::Join::Bevel,
            })
            .with_caps(match s.linecap() {
                usvg::LineCap::Butt => kurbo::Cap::Butt,
                usvg::LineCap::Round => kurbo::Cap::Round,
                usvg::LineCap::Square => kurbo::Cap::Square,
            });
        if let Some(d) = s.dasharray() {
            k = k.with_dashes(
                f64::from(s.dashoffset()),
                d.iter().map(|&v| f64::from(v)).collect::<Vec<_>>(),
            );
        }
        ctx.set_stroke(k);
        ctx.stroke_path(&path);
    };
    match p.paint_order() {
        usvg::PaintOrder::FillAndStroke => {
            fill(ctx);
            stroke(ctx);
        }
        usvg::PaintOrder::StrokeAndFill => {
            stroke(ctx);
            fill(ctx);
        }
    }
}
