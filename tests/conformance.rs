//! Conformance over resvg's SVG test suite (`../shared/svg-suite`, not part of the project): the
//! path comes from `CASTELJAU_SVG_SUITE` (set by `.ci/run`). Each in-scope test is rendered on the
//! CPU backend at its reference's size over a transparent background; both images are composited
//! over white, and a test passes when the mean absolute difference is at most 1.5/255 and at most
//! 0.5 % of the pixels differ by more than 64/255 (the corpus README's rule). Out of scope: files
//! with `<image`, `<text`, `<filter` or `<foreignObject`.
//!
//! The passing tests are recorded in `tests/data/svg-suite-passing.txt`: the test fails when one of
//! them no longer passes, and when the GPU backend fails one of them or differs from the CPU
//! backend. New passes are printed; `CASTELJAU_UPDATE_SUITE=1` rewrites the list.

mod common;

use casteljau::raster::{parse_svg, rasterize, PathRenderer, RasterOptions};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const OUT_OF_SCOPE: [&str; 4] = ["<image", "<text", "<filter", "<foreignObject"];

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

/// (mean absolute difference in 1/255, share of pixels off by more than 64/255), over white.
fn difference(a: &image::RgbaImage, b: &image::RgbaImage) -> (f64, f64) {
    let over_white = |p: &image::Rgba<u8>| {
        let alpha = f64::from(p.0[3]) / 255.0;
        [0, 1, 2].map(|c| f64::from(p.0[c]) * alpha + 255.0 * (1.0 - alpha))
    };
    let (mut sum, mut big) = (0.0, 0usize);
    for (p, q) in a.pixels().zip(b.pixels()) {
        let (p, q) = (over_white(p), over_white(q));
        let d = [0, 1, 2].map(|c| (p[c] - q[c]).abs());
        sum += d.iter().sum::<f64>();
        big += usize::from(d.iter().any(|&x| x > 64.0));
    }
    let n = (a.width() * a.height()).max(1) as f64;
    (sum / (3.0 * n), big as f64 / n)
}

fn passes(a: &image::RgbaImage, b: &image::RgbaImage) -> bool {
    let (mean, big) = difference(a, b);
    a.dimensions() == b.dimensions() && mean <= 1.5 && big <= 0.005
}

fn options(w: u32, h: u32) -> RasterOptions {
    let mut o = RasterOptions::default();
    o.width = w;
    o.height = h;
    o.background = [0; 4];
    o
}

#[test]
fn svg_suite_conformance() {
    let Some(root) = std::env::var_os("CASTELJAU_SVG_SUITE").map(PathBuf::from) else {
        eprintln!(
            "svg_suite_conformance: skipped: CASTELJAU_SVG_SUITE is not set (.ci/run sets it to ../shared/svg-suite)"
        );
        return;
    };
    assert!(
        root.is_dir(),
        "CASTELJAU_SVG_SUITE={} is not a folder",
        root.display()
    );
    let list_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/svg-suite-passing.txt");
    let recorded: Vec<String> = std::fs::read_to_string(&list_path)
        .unwrap_or_default()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(String::from)
        .collect();
    let mut files = Vec::new();
    svg_files(&root, &mut files);
    // category → (in scope, passed, errors)
    let mut table: BTreeMap<String, (usize, usize, usize)> = BTreeMap::new();
    let mut passed: Vec<(String, String, image::RgbaImage)> = Vec::new();
    let mut failed: Vec<String> = Vec::new();
    let mut strokes = (0usize, 0usize);
    for svg in &files {
        let reference = svg.with_extension("png");
        let Ok(reference) = image::open(&reference).map(|i| i.to_rgba8()) else {
            continue;
        };
        let text = std::fs::read_to_string(svg).unwrap_or_default();
        if OUT_OF_SCOPE.iter().any(|t| text.contains(t)) {
            continue;
        }
        let rel = svg
            .strip_prefix(&root)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let category = rel.split('/').next().unwrap_or("").to_string();
        // The strokes' own tests get a row too (issue 12's target).
        let stroke = rel.starts_with("painting/stroke");
        let row = table.entry(category).or_default();
        row.0 += 1;
        if stroke {
            strokes.0 += 1;
        }
        let (w, h) = reference.dimensions();
        let ours = parse_svg(&text, &rel).and_then(|d| rasterize(None, &d, &options(w, h)));
        match ours {
            Ok(img) if passes(&img, &reference) => {
                row.1 += 1;
                strokes.1 += usize::from(stroke);
                passed.push((rel, text, img));
            }
            Ok(img) => {
                let (mean, big) = difference(&img, &reference);
                failed.push(format!(
                    "{rel}: mean {mean:.2}/255, {:.2} % of pixels off by > 64",
                    big * 100.0
                ));
            }
            Err(e) => {
                row.2 += 1;
                failed.push(format!("{rel}: error: {}", e.report()));
            }
        }
    }
    assert!(
        !table.is_empty(),
        "no in-scope tests with reference PNGs under {}",
        root.display()
    );
    eprintln!("| category | in scope | pass | errors |\n|---|---|---|---|");
    let (mut total, mut pass) = (0, 0);
    for (cat, (n, p, e)) in &table {
        eprintln!(
            "| {cat} | {n} | {p} ({:.0} %) | {e} |",
            100.0 * *p as f64 / *n as f64
        );
        total += n;
        pass += p;
    }
    eprintln!(
        "| all | {total} | {pass} ({:.0} %) | |",
        100.0 * pass as f64 / total as f64
    );
    eprintln!(
        "| (painting/stroke*) | {} | {} ({:.0} %) | |",
        strokes.0,
        strokes.1,
        100.0 * strokes.1 as f64 / strokes.0.max(1) as f64
    );
    let names: Vec<&str> = passed.iter().map(|p| p.0.as_str()).collect();
    let regressed: Vec<&String> = recorded
        .iter()
        .filter(|r| !names.contains(&r.as_str()))
        .collect();
    let new: Vec<&&str> = names
        .iter()
        .filter(|n| !recorded.iter().any(|r| r == **n))
        .collect();
    if !new.is_empty() {
        eprintln!(
            "{} tests pass that tests/data/svg-suite-passing.txt does not record (CASTELJAU_UPDATE_SUITE=1 records them): {new:?}",
            new.len()
        );
    }
    if std::env::var("CASTELJAU_UPDATE_SUITE").is_ok_and(|v| v == "1") {
        let mut text = String::from(
            "# svg-suite tests that pass on the CPU backend (tests/conformance.rs); a regression fails CI.\n",
        );
        for n in &names {
            text.push_str(n);
            text.push('\n');
        }
        std::fs::write(&list_path, text).unwrap();
    }
    // The GPU backend on every passing test: it must pass too, and agree with the CPU. The CPU's
    // coverage is the exact area and the GPU's a 16-sample estimate of it, whose error adds up
    // over many edges (a rotated pattern of 290 tiles: 0.65/255 at 16 samples, 0.35/255 at 64),
    // hence 1/255.
    let mut gpu_failures = Vec::new();
    if let Some(ctx) = common::gpu("svg_suite_conformance") {
        let renderer = PathRenderer::new(&ctx.device).unwrap();
        for (rel, text, cpu) in &passed {
            let drawing = parse_svg(text, rel).unwrap();
            let (w, h) = cpu.dimensions();
            let fitted = casteljau::raster::fit(&drawing, w, h).unwrap();
            match renderer.render(&ctx, &fitted, &options(w, h)) {
                Ok(gpu) => {
                    let (vs_cpu, _) = difference(&gpu, cpu);
                    let reference = image::open(root.join(rel).with_extension("png"))
                        .unwrap()
                        .to_rgba8();
                    if !passes(&gpu, &reference) || vs_cpu > 1.0 {
                        let (mean, big) = difference(&gpu, &reference);
                        gpu_failures.push(format!(
                            "{rel}: GPU mean {mean:.2}/255 ({:.2} % off by > 64), {vs_cpu:.2}/255 from the CPU backend",
                            big * 100.0
                        ));
                    }
                }
                Err(e) => gpu_failures.push(format!("{rel}: GPU error: {}", e.report())),
            }
        }
        eprintln!(
            "GPU backend: {} of {} CPU passes pass and agree",
            passed.len() - gpu_failures.len(),
            passed.len()
        );
    }
    assert!(
        regressed.is_empty() && gpu_failures.is_empty(),
        "recorded passes that fail now: {regressed:?}\nGPU failures: {gpu_failures:#?}\nall failures: {failed:#?}"
    );
}
