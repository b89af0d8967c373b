//! Batch rasterization of resvg's SVG test suite (`CASTELJAU_SVG_SUITE`, as `.ci/run` sets it):
//! files/s for casteljau's GPU and CPU backends, each with one renderer and one font database for
//! the whole batch (as `casteljau raster DIR -o OUT/` runs), beside resvg's own `render` on the
//! same files, in the same run. Each file is drawn with its longer side at 300 px (16 samples per
//! pixel for casteljau, resvg's analytic anti-aliasing). Parsing is counted in every row.
//! `cargo bench --bench svg_batch`.

use casteljau::gpu::GpuContext;
use casteljau::raster::{fit, raster_cpu, PathRenderer, RasterOptions, SvgLoader};
use std::path::{Path, PathBuf};
use std::time::Instant;

const SIDE: f64 = 300.0;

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

/// Output size: the longer side at 300 px.
fn size(w: f64, h: f64) -> (u32, u32) {
    let s = SIDE / w.max(h);
    (
        ((w * s).round() as u32).max(1),
        ((h * s).round() as u32).max(1),
    )
}

fn main() {
    let Some(root) = std::env::var_os("CASTELJAU_SVG_SUITE").map(PathBuf::from) else {
        eprintln!("svg_batch: skipped: CASTELJAU_SVG_SUITE is not set");
        return;
    };
    let mut files = Vec::new();
    svg_files(&root, &mut files);
    let texts: Vec<(String, String)> = files
        .iter()
        .filter_map(|f| {
            let text = std::fs::read_to_string(f).ok()?;
            Some((f.display().to_string(), text))
        })
        .collect();
    println!("{} SVG files under {}", texts.len(), root.display());
    let mut rows = Vec::new();

    let loader = SvgLoader::new();
    let run = |name: &str, paint: &dyn Fn(&casteljau::raster::Drawing, u32, u32) -> bool| {
        let start = Instant::now();
        let mut ok = 0usize;
        for (path, text) in &texts {
            if let Ok(d) = loader.load(text, path) {
                let (w, h) = size(d.width, d.height);
                ok += usize::from(paint(&d, w, h));
            }
        }
        let s = start.elapsed().as_secs_f64();
        (name.to_string(), ok, s)
    };
    let options = |w, h| {
        let mut o = RasterOptions::default();
        o.width = w;
        o.height = h;
        o
    };
    match GpuContext::headless() {
        Ok(ctx) => {
            let start = Instant::now();
            let renderer = PathRenderer::new(&ctx.device).expect("pipelines");
            let setup = start.elapsed().as_secs_f64();
            println!(
                "adapter: {} (renderer set up in {setup:.2} s)",
                ctx.describe()
            );
            rows.push(run("casteljau GPU batch", &|d, w, h| {
                fit(d, w, h)
                    .and_then(|f| renderer.render(&ctx, &f, &options(w, h)))
                    .is_ok()
            }));
        }
        Err(e) => println!("GPU row skipped: {e}"),
    }
    rows.push(run("casteljau CPU batch (1 thread)", &|d, w, h| {
        fit(d, w, h)
            .and_then(|f| raster_cpu(&f, &options(w, h)))
            .is_ok()
    }));
    // resvg: its own parse and render, one font database for the batch.
    let mut opt = resvg::usvg::Options::default();
    opt.fontdb_mut().load_system_fonts();
    let start = Instant::now();
    let mut ok = 0usize;
    for (_, text) in &texts {
        if let Ok(tree) = resvg::usvg::Tree::from_str(text, &opt) {
            let s = tree.size();
            let (w, h) = size(f64::from(s.width()), f64::from(s.height()));
            if let Some(mut pixmap) = resvg::tiny_skia::Pixmap::new(w, h) {
                let t = resvg::tiny_skia::Transform::from_scale(
                    w as f32 / s.width(),
                    h as f32 / s.height(),
                );
                resvg::render(&tree, t, &mut pixmap.as_mut());
                ok += 1;
            }
        }
    }
    rows.push((
        "resvg render (1 thread)".into(),
        ok,
        start.elapsed().as_secs_f64(),
    ));

    let resvg_rate = rows
        .last()
        .map(|r| texts.len() as f64 / r.2)
        .unwrap_or(f64::NAN);
    println!("| row | files drawn | seconds | files/s | ÷ resvg |");
    println!("|---|---|---|---|---|");
    for (name, ok, s) in &rows {
        let rate = texts.len() as f64 / s;
        println!(
            "| {name} | {ok} of {} | {s:.2} | {rate:.1} | {:.2} |",
            texts.len(),
            rate / resvg_rate
        );
    }
}
