//! Offline rasterization against resvg (and `vello_cpu`, fed the same usvg tree): files/s over
//! resvg's SVG test suite (`CASTELJAU_SVG_SUITE`) and over a real-world corpus of editor-made
//! files (`CASTELJAU_SVG_CORPUS`, a folder; `CASTELJAU_SVG_CORPUS_EVERY=N` keeps every N-th file
//! in sorted order), each file at its natural size (one unit a pixel, as resvg draws it) on a
//! transparent background, one font database per engine for the whole batch. Files that use
//! what casteljau leaves out (`<filter`, `<image`, `<foreignObject`) are left out of both
//! corpora, so that every engine draws the same things. Rows, one run: parse + raster ("render") and
//! PNG encoding timed apart on one thread, all cores beside, PNG bytes ÷ resvg's, the ten
//! slowest files with their ratio to resvg, and the GPU backend when an adapter is present
//! (`--no-gpu` leaves it out). Then peak memory (`VmHWM`, each case in a process of its own) on
//! generated cases: 300 000 stroked paths, 300 nested masks, a gradient of 200 000 stops and
//! 80 000 characters of text.
//!
//! `cargo bench --bench svg_batch [-- --no-gpu]`.

use casteljau::gpu::GpuContext;
use casteljau::raster::{
    encode_png, fit_to, output_fit, rasterize_svg_cpu, Drawing, PathRenderer, RasterOptions,
    SvgLoader,
};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[path = "svg_batch/vello_peer.rs"]
mod vello_peer;

fn svg_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            svg_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "svg") {
            out.push(p);
        }
    }
}

/// One engine: parse and draw a file at its natural size (`None` when it cannot), and encode.
trait Engine: Sync {
    fn name(&self) -> &'static str;
    /// Parse and draw; the image as straight RGBA8 rows.
    fn render(&self, path: &str, text: &str) -> Option<image::RgbaImage>;
    fn encode(&self, img: &image::RgbaImage) -> Vec<u8>;
}

struct Casteljau {
    loader: SvgLoader,
}

fn natural(d: &Drawing) -> Option<(RasterOptions, casteljau::raster::OutputFit)> {
    natural_size(d.width, d.height)
}

fn natural_size(w: f64, h: f64) -> Option<(RasterOptions, casteljau::raster::OutputFit)> {
    let fit = output_fit(w, h, None, None, None).ok()?;
    let mut o = RasterOptions::default();
    o.width = fit.width;
    o.height = fit.height;
    o.background = [0; 4];
    o.validate().ok()?;
    Some((o, fit))
}

impl Engine for Casteljau {
    fn name(&self) -> &'static str {
        "casteljau CPU"
    }
    fn render(&self, path: &str, text: &str) -> Option<image::RgbaImage> {
        // As `casteljau raster --backend cpu` draws a file: painted as it is converted.
        let natural = |w, h| {
            natural_size(w, h).ok_or(casteljau::Error::InvalidArgument {
                name: "size",
                reason: "no natural size".into(),
            })
        };
        let r = rasterize_svg_cpu(&self.loader, text, path, natural).ok()?;
        Some(r.image)
    }
    fn encode(&self, img: &image::RgbaImage) -> Vec<u8> {
        encode_png(img).expect("encode")
    }
}

/// resvg, parsing with casteljau's `SvgLoader`'s usvg options (the system fonts, the generic
/// families and the default family pointed at installed faces), so that every engine draws the
/// same text (with usvg's defaults, "Times New Roman" where it is not installed, resvg leaves
/// such text out and looks faster for it).
struct Resvg {
    fonts: SvgLoader,
}

impl Resvg {
    fn new() -> Self {
        Resvg {
            fonts: SvgLoader::new(),
        }
    }
}

impl Engine for Resvg {
    fn name(&self) -> &'static str {
        "resvg"
    }
    fn render(&self, _: &str, text: &str) -> Option<image::RgbaImage> {
        let tree = resvg::usvg::Tree::from_str(text, self.fonts.usvg_options()).ok()?;
        let size = tree.size().to_int_size();
        let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())?;
        resvg::render(&tree, Default::default(), &mut pixmap.as_mut());
        // Straight RGBA, as resvg's CLI writes it.
        let mut img = image::RgbaImage::new(size.width(), size.height());
        for (p, c) in img.pixels_mut().zip(pixmap.pixels()) {
            let c = c.demultiply();
            p.0 = [c.red(), c.green(), c.blue(), c.alpha()];
        }
        Some(img)
    }
    fn encode(&self, img: &image::RgbaImage) -> Vec<u8> {
        png_defaults(img)
    }
}

/// What resvg's CLI writes: tiny-skia's `Pixmap::encode_png` (the png crate's defaults).
fn png_defaults(img: &image::RgbaImage) -> Vec<u8> {
    let mut out = Vec::new();
    let mut e = png::Encoder::new(&mut out, img.width(), img.height());
    e.set_color(png::ColorType::Rgba);
    e.set_depth(png::BitDepth::Eight);
    let mut w = e.write_header().expect("header");
    w.write_image_data(img.as_raw()).expect("data");
    w.finish().expect("finish");
    out
}

/// Corpora of at most this many files keep every engine's images for the difference column.
const KEEP_IMAGES: usize = 1000;

/// A batch's figures for one engine.
struct Run {
    name: String,
    drawn: usize,
    /// The images, for comparing engines (downsampled to a mean gray per file is not enough:
    /// kept whole, the corpora are small).
    images: Vec<Option<image::RgbaImage>>,
    /// Seconds per file, parse + raster.
    times: Vec<f64>,
    render: f64,
    encode: f64,
    bytes: usize,
}

fn run(engine: &dyn Engine, texts: &[(String, String)]) -> Run {
    let (mut render, mut encode, mut bytes, mut drawn) = (0.0, 0.0, 0usize, 0usize);
    let mut times = Vec::with_capacity(texts.len());
    let mut images = Vec::with_capacity(texts.len());
    for (path, text) in texts {
        let start = Instant::now();
        let img = engine.render(path, text);
        let t = start.elapsed().as_secs_f64();
        times.push(t);
        render += t;
        if let Some(img) = &img {
            let start = Instant::now();
            bytes += engine.encode(img).len();
            encode += start.elapsed().as_secs_f64();
            drawn += 1;
        }
        // Kept for the difference column only where the corpus is small enough to hold them.
        images.push(img.filter(|_| texts.len() <= KEEP_IMAGES));
    }
    Run {
        name: engine.name().into(),
        drawn,
        images,
        times,
        render,
        encode,
        bytes,
    }
}

/// Parse, raster and encode every file on `threads` threads (files taken in turn); seconds.
fn run_parallel(engine: &dyn Engine, texts: &[(String, String)], threads: usize) -> f64 {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let start = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some((path, text)) = texts.get(i) else {
                    break;
                };
                if let Some(img) = engine.render(path, text) {
                    std::hint::black_box(engine.encode(&img));
                }
            });
        }
    });
    start.elapsed().as_secs_f64()
}

fn corpus(name: &str, texts: &[(String, String)], gpu: Option<&(GpuContext, PathRenderer)>) {
    println!("\n## {name}: {} files\n", texts.len());
    let ours = Casteljau {
        loader: SvgLoader::new(),
    };
    let resvg = Resvg::new();
    let vello = vello_peer::VelloCpu::new();
    let engines: [&dyn Engine; 3] = [&ours, &resvg, &vello];
    let runs: Vec<Run> = engines.iter().map(|e| run(*e, texts)).collect();
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let all: Vec<f64> = engines
        .iter()
        .map(|e| run_parallel(*e, texts, threads))
        .collect();
    let n = texts.len() as f64;
    let base = &runs[1];
    println!("| engine | drawn | render s (parse + raster) | encode s | files/s, 1 thread | ÷ resvg | render only ÷ resvg | files/s, {threads} threads | PNG bytes ÷ resvg | median difference from resvg (/255) |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for (r, all) in runs.iter().zip(&all) {
        let rate = n / (r.render + r.encode);
        // Each file's mean difference from resvg's image over white (both drawn), the median.
        let mut diffs: Vec<f64> = r
            .images
            .iter()
            .zip(&base.images)
            .filter_map(|(a, b)| casteljau::raster::mean_gray_difference(a.as_ref()?, b.as_ref()?))
            .collect();
        diffs.sort_by(f64::total_cmp);
        let median = diffs
            .get(diffs.len() / 2)
            .map_or("—".to_string(), |d| format!("{d:.2}"));
        println!(
            "| {} | {} | {:.2} | {:.2} | {:.1} | {:.2} | {:.2} | {:.1} | {:.3} | {median} |",
            r.name,
            r.drawn,
            r.render,
            r.encode,
            rate,
            rate / (n / (base.render + base.encode)),
            base.render / r.render,
            n / all,
            r.bytes as f64 / base.bytes.max(1) as f64
        );
    }
    if let Some((ctx, renderer)) = gpu {
        let start = Instant::now();
        let mut drawn = 0;
        for (path, text) in texts {
            let ok = ours.loader.load(text, path).ok().and_then(|d| {
                let (o, fit) = natural(&d)?;
                renderer.render(ctx, &fit_to(&d, &fit).ok()?, &o).ok()
            });
            drawn += usize::from(ok.is_some());
        }
        let s = start.elapsed().as_secs_f64();
        println!(
            "| casteljau GPU ({}) | {drawn} | {s:.2} | — | {:.1} | — | {:.2} | — | — |",
            ctx.describe(),
            n / s,
            base.render / s
        );
    }
    // The ten files that take casteljau longest, and the ten with the largest ratio to resvg's
    // time (files that take resvg under 1 ms left out: their ratio is timer noise and start-up).
    let ratio = |i: usize| runs[0].times[i] / runs[1].times[i];
    let mut slowest: Vec<usize> = (0..texts.len()).collect();
    slowest.sort_by(|&a, &b| runs[0].times[b].total_cmp(&runs[0].times[a]));
    let mut order: Vec<usize> = (0..texts.len())
        .filter(|&i| runs[1].times[i] >= 1e-3)
        .collect();
    order.sort_by(|&a, &b| ratio(b).total_cmp(&ratio(a)));
    for (title, files) in [
        ("slowest for casteljau (parse + raster)", &slowest),
        (
            "largest ratios to resvg (files resvg takes ≥ 1 ms on)",
            &order,
        ),
    ] {
        println!("\n{title}:\n");
        println!("| file | casteljau ms | resvg ms | ratio | vello_cpu ms |");
        println!("|---|---|---|---|---|");
        for &i in files.iter().take(10) {
            let name = Path::new(&texts[i].0)
                .file_name()
                .map_or(texts[i].0.clone(), |f| f.to_string_lossy().into_owned());
            println!(
                "| {name} | {:.1} | {:.1} | {:.2} | {:.1} |",
                runs[0].times[i] * 1e3,
                runs[1].times[i] * 1e3,
                ratio(i),
                runs[2].times[i] * 1e3
            );
        }
    }
    let worst = order.first().map_or(f64::NAN, |&i| ratio(i));
    println!("\nlargest ratio to resvg on one file (resvg ≥ 1 ms): {worst:.2}");
}

/// The files' texts, less those that use what casteljau leaves out.
fn load(files: &[PathBuf]) -> Vec<(String, String)> {
    files
        .iter()
        .filter_map(|f| Some((f.display().to_string(), std::fs::read_to_string(f).ok()?)))
        .filter(|(_, t)| {
            !["<filter", "<image", "<foreignObject"]
                .iter()
                .any(|k| t.contains(k))
        })
        .collect()
}

/// The generated memory cases: (name, SVG text).
fn memory_cases() -> Vec<(&'static str, String)> {
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut paths =
        String::from(r#"<svg xmlns="http://www.w3.org/2000/svg" width="1000" height="1000">"#);
    for _ in 0..300_000 {
        let (x, y) = (next() * 1000.0, next() * 1000.0);
        let (dx, dy) = (next() * 20.0 - 10.0, next() * 20.0 - 10.0);
        let c = (next() * 4096.0) as u32;
        paths.push_str(&format!(
            r##"<path d="M{x:.1} {y:.1}l{dx:.1} {dy:.1}" stroke="#{c:03x}"/>"##
        ));
    }
    paths.push_str("</svg>");
    let mut masks =
        String::from(r#"<svg xmlns="http://www.w3.org/2000/svg" width="500" height="500"><defs>"#);
    for i in 0..300 {
        let inner = if i + 1 < 300 {
            format!(r#" mask="url(#m{})""#, i + 1)
        } else {
            String::new()
        };
        masks.push_str(&format!(
            r#"<mask id="m{i}"><rect x="{}" y="{}" width="{}" height="{}" fill="white"{inner}/></mask>"#,
            i / 2,
            i / 3,
            500 - i,
            500 - i / 2
        ));
    }
    masks.push_str(r#"</defs><rect width="500" height="500" fill="teal" mask="url(#m0)"/></svg>"#);
    let mut stops = String::from(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="800" height="800"><linearGradient id="g" x1="0" y1="0" x2="1" y2="1">"#,
    );
    for i in 0..200_000 {
        let c = (next() * 16_777_215.0) as u32;
        stops.push_str(&format!(
            r##"<stop offset="{:.6}" stop-color="#{c:06x}"/>"##,
            i as f64 / 200_000.0
        ));
    }
    stops.push_str(r#"</linearGradient><rect width="800" height="800" fill="url(#g)"/></svg>"#);
    let mut text = String::from(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="1600" height="1700" font-family="DejaVu Sans, sans-serif" font-size="8">"#,
    );
    let line: String = (0..400)
        .map(|i| (b'a' + (i * 7 % 26) as u8) as char)
        .collect();
    for l in 0..200 {
        text.push_str(&format!(r#"<text x="4" y="{}">{line}</text>"#, 8 + l * 8));
    }
    text.push_str("</svg>");
    vec![
        ("300 000 stroked paths", paths),
        ("300 nested masks", masks),
        ("200 000 gradient stops", stops),
        ("80 000 characters", text),
    ]
}

/// Child mode: render one file with one engine, print "seconds peak-KiB".
fn one(engine: &str, file: &str) {
    let text = std::fs::read_to_string(file).expect("case file");
    let start = Instant::now();
    let e: Box<dyn Engine> = match engine {
        "casteljau" => Box::new(Casteljau {
            loader: SvgLoader::new(),
        }),
        "resvg" => Box::new(Resvg::new()),
        _ => Box::new(vello_peer::VelloCpu::new()),
    };
    let ok = e.render(file, &text).is_some();
    let s = start.elapsed().as_secs_f64();
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let peak = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        .unwrap_or(0);
    println!("{s} {peak} {ok}");
}

fn memory() {
    let dir = tempfile::tempdir().expect("temp dir");
    println!("\n## Peak memory (VmHWM of a process that parses and draws one file)\n");
    println!("| case | casteljau s | casteljau MiB | resvg s | resvg MiB | vello_cpu s | vello_cpu MiB | casteljau MiB ÷ resvg |");
    println!("|---|---|---|---|---|---|---|---|");
    let exe = std::env::current_exe().expect("exe");
    for (name, svg) in memory_cases() {
        let file = dir.path().join("case.svg");
        std::fs::write(&file, &svg).expect("write case");
        let mut cells = Vec::new();
        for engine in ["casteljau", "resvg", "vello_cpu"] {
            let out = std::process::Command::new(&exe)
                .args(["--one", engine, &file.display().to_string()])
                .output()
                .expect("child");
            let line = String::from_utf8_lossy(&out.stdout).trim().to_string();
            let mut f = line.split(' ');
            let s: f64 = f.next().and_then(|v| v.parse().ok()).unwrap_or(f64::NAN);
            let kib: f64 = f.next().and_then(|v| v.parse().ok()).unwrap_or(f64::NAN);
            let ok = f.next() == Some("true");
            cells.push((s, kib / 1024.0, ok));
        }
        let mark = |ok: bool| if ok { "" } else { " (failed)" };
        println!(
            "| {name} ({:.1} MB) | {:.2}{} | {:.0} | {:.2}{} | {:.0} | {:.2}{} | {:.0} | {:.2} |",
            svg.len() as f64 / 1e6,
            cells[0].0,
            mark(cells[0].2),
            cells[0].1,
            cells[1].0,
            mark(cells[1].2),
            cells[1].1,
            cells[2].0,
            mark(cells[2].2),
            cells[2].1,
            cells[0].1 / cells[1].1
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--one") {
        one(&args[i + 1], &args[i + 2]);
        return;
    }
    let no_gpu = args.iter().any(|a| a == "--no-gpu");
    println!(
        "# svg_batch: {} threads available",
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    let gpu = if no_gpu {
        None
    } else {
        match GpuContext::headless() {
            Ok(ctx) => {
                let r = PathRenderer::new(&ctx.device).expect("pipelines");
                Some((ctx, r))
            }
            Err(e) => {
                println!("GPU rows skipped: {e}");
                None
            }
        }
    };
    match std::env::var_os("CASTELJAU_SVG_SUITE") {
        Some(root) => {
            let mut files = Vec::new();
            svg_files(Path::new(&root), &mut files);
            corpus("resvg's test suite", &load(&files), gpu.as_ref());
        }
        None => println!("suite rows skipped: CASTELJAU_SVG_SUITE is not set"),
    }
    match std::env::var_os("CASTELJAU_SVG_CORPUS") {
        Some(root) => {
            let mut files = Vec::new();
            svg_files(Path::new(&root), &mut files);
            let every: usize = std::env::var("CASTELJAU_SVG_CORPUS_EVERY")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(1)
                .max(1);
            let files: Vec<PathBuf> = files.into_iter().step_by(every).collect();
            let name = format!(
                "real-world corpus {} (every {every}th file)",
                Path::new(&root).display()
            );
            corpus(&name, &load(&files), None);
        }
        None => println!("corpus rows skipped: CASTELJAU_SVG_CORPUS is not set"),
    }
    memory();
}
