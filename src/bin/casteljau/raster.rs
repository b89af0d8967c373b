//! `casteljau raster`: an SVG file or a line of text to an anti-aliased PNG.

use crate::args::{Backend, RasterArgs};
use crate::{io, require_extension, Outcome};
use casteljau::gpu::GpuContext;
use casteljau::Error;

/// `casteljau raster`.
pub(crate) fn run(args: RasterArgs) -> Result<Outcome, Error> {
    let RasterArgs {
        input,
        output,
        width,
        height,
        scale,
        tolerance,
        samples_per_pixel,
        background,
        backend,
        font,
        text,
        size,
    } = args;
    let inputs: Vec<&std::path::Path> = input.iter().chain(&font).map(|p| p.as_path()).collect();
    require_extension(&output, "png", "output", &inputs)?;
    let background = casteljau::raster::parse_color(&background)?;
    let drawing = match (&input, &font) {
        (Some(svg), _) => {
            let bytes = io::read_input(svg)?;
            let text = std::str::from_utf8(&bytes)
                .map_err(|e| io::io_error(svg, format!("not UTF-8 text: {e}")))?;
            casteljau::raster::parse_svg(text, &svg.display().to_string())?
        }
        (None, Some(f)) => {
            let data = io::read_input(f)?;
            casteljau::raster::text_drawing(
                &data,
                &f.display().to_string(),
                text.as_deref().unwrap_or(""),
                size,
            )?
        }
        (None, None) => unreachable!("clap requires an input or --font"),
    };
    for w in &drawing.warnings {
        eprintln!("warning: {w}");
    }
    let (w, h) =
        casteljau::raster::output_size(drawing.width, drawing.height, width, height, scale)?;
    let mut options = casteljau::raster::RasterOptions::default();
    options.width = w;
    options.height = h;
    options.tolerance = tolerance;
    options.samples_per_pixel = samples_per_pixel;
    options.background = background;
    options.validate()?;
    let start = std::time::Instant::now();
    let ctx = match backend {
        Backend::Gpu => Some(GpuContext::headless()?),
        Backend::Cpu => None,
    };
    let img = casteljau::raster::rasterize(ctx.as_ref(), &drawing, &options)?;
    io::write_atomic(&output, &io::png_bytes(&img)?)?;
    eprintln!(
        "wrote {} ({w}×{h}, {} paths, {} segments) in {:.2?}",
        output.display(),
        drawing.paths.len(),
        drawing.segments().count(),
        start.elapsed()
    );
    Ok(Outcome::Ok)
}
