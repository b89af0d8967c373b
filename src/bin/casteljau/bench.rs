//! `casteljau bench`: throughput of every kernel against the CPU reference and the peers.

use crate::args::{BenchArgs, GenDefaults, SectionArg};
use crate::{emit, io, progress_bar, Outcome};
use casteljau::gpu::GpuContext;
use casteljau::validate::bench::{BenchOptions, Section};
use casteljau::Error;
use std::path::Path;

/// `casteljau bench`.
pub(crate) fn run(args: BenchArgs) -> Result<Outcome, Error> {
    let BenchArgs {
        input,
        samples,
        tolerance,
        repeats,
        json,
        no_gpu,
        sections,
        outlines,
        without,
    } = args;
    let mut options = BenchOptions::default();
    options.samples = samples;
    options.tolerance = tolerance;
    options.repeats = repeats;
    options.gpu = !no_gpu;
    options.sections = sections
        .iter()
        .map(|s| match s {
            SectionArg::Uniform => Section::Uniform,
            SectionArg::Adaptive => Section::Adaptive,
            SectionArg::Stroke => Section::Stroke,
        })
        .collect();
    for name in &without {
        options.variants = options.variants.without(name.trim())?;
    }
    options.validate()?;
    let (segments, source) = if outlines.is_empty() {
        input.load(GenDefaults {
            count: 100_000,
            // Every row's output is held for its checks: ~4.5 KB per cubic (4.5 GB at 1 M).
            max_count: (1_000_000, ""),
            min_degree: None,
            max_degree: 3,
            rational: 0.0,
            three_d: false,
            offset: 500.0,
            gamma: 0.0,
            intervals: false,
        })?
    } else {
        outline_segments(&outlines)?
    };
    let ctx = if no_gpu {
        None
    } else {
        Some(GpuContext::headless()?)
    };
    let bar = progress_bar();
    let result = casteljau::validate::bench::run(
        ctx.as_ref(),
        &segments,
        source,
        &options,
        &|what, done, total| {
            bar.set_length(total);
            bar.set_position(done);
            bar.set_message(what.to_string());
        },
    );
    bar.finish_and_clear();
    let result = result?;
    if json {
        let text = serde_json::to_string_pretty(&result)
            .map_err(|e| io::io_error(Path::new("<stdout>"), e))?;
        emit(None, format!("{text}\n").as_bytes())?;
    } else {
        print!("{}", result.table());
    }
    Ok(Outcome::Ok)
}

/// Pixels per em of the glyphs `--outlines` takes from fonts.
const GLYPH_SIZE: f64 = 64.0;

/// The segments of `--outlines`, and a description of them.
fn outline_segments(
    paths: &[std::path::PathBuf],
) -> Result<(Vec<casteljau::Segment>, String), Error> {
    let mut segments = Vec::new();
    let mut parts = Vec::new();
    for path in paths {
        let before = segments.len();
        let name = path.display().to_string();
        if name == "embedded" {
            glyph_segments(crate::demo::FONT, "the embedded font", &mut segments)?;
            parts.push(format!(
                "the embedded font's glyphs at {GLYPH_SIZE} px ({} segments)",
                segments.len() - before
            ));
        } else if path.is_dir() {
            let (files, failed) = svg_folder(path, &mut segments)?;
            parts.push(format!("{files} SVG files under {name} ({} segments; {failed} files that do not parse left out)", segments.len() - before));
        } else if name.ends_with(".svg") {
            let text =
                String::from_utf8(io::read_input(path)?).map_err(|e| io::io_error(path, e))?;
            let drawing = casteljau::raster::parse_svg(&text, &name)?;
            segments.extend(drawing.segments().cloned());
            parts.push(format!("{name} ({} segments)", segments.len() - before));
        } else {
            let data = io::read_input(path)?;
            glyph_segments(&data, &name, &mut segments)?;
            parts.push(format!(
                "{name}'s glyphs at {GLYPH_SIZE} px ({} segments)",
                segments.len() - before
            ));
        }
    }
    if segments.is_empty() {
        return Err(Error::InvalidArgument {
            name: "outlines",
            reason: "no segments in the outlines given".into(),
        });
    }
    Ok((segments, parts.join(", ")))
}

/// Every glyph of a font's character map (one line of text), as segments.
fn glyph_segments(data: &[u8], name: &str, out: &mut Vec<casteljau::Segment>) -> Result<(), Error> {
    casteljau::raster::check_font(data, name)?;
    let face = ttf_parser::Face::parse(data, 0).map_err(|e| Error::InvalidArgument {
        name: "outlines",
        reason: format!("{name}: {e}"),
    })?;
    let text: String = (0x21u32..0x3_0000)
        .filter_map(char::from_u32)
        .filter(|&c| !c.is_whitespace() && face.glyph_index(c).is_some())
        .collect();
    let drawing = casteljau::raster::text_drawing(data, name, &text, GLYPH_SIZE)?;
    out.extend(drawing.segments().cloned());
    Ok(())
}

/// The segments of every SVG file under `dir` that parses: (files read, files left out).
fn svg_folder(dir: &Path, out: &mut Vec<casteljau::Segment>) -> Result<(usize, usize), Error> {
    // The batch rasterizer's search: sorted, each real folder once (symlinks cannot loop).
    let mut files = Vec::new();
    crate::raster::svg_files(dir, &mut Default::default(), &mut files)?;
    let (mut read, mut failed) = (0, 0);
    for f in &files {
        let parsed = io::read_input(f)
            .ok()
            .and_then(|b| String::from_utf8(b).ok())
            .map(|t| casteljau::raster::parse_svg(&t, &f.display().to_string()));
        match parsed {
            Some(Ok(d)) => {
                out.extend(d.segments().cloned());
                read += 1;
            }
            _ => failed += 1,
        }
    }
    Ok((read, failed))
}
