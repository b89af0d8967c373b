//! `casteljau raster`: SVG files or a line of text to anti-aliased PNGs; many files in one
//! process (batch mode) share one device, one set of pipelines and one font database.

use crate::args::{Backend, RasterArgs};
use crate::{atomic, io, progress_bar, require_extension, Outcome};
use casteljau::gpu::GpuContext;
use casteljau::raster::{Drawing, OutputFit, PathRenderer, RasterOptions, SvgLoader};
use casteljau::Error;
use std::path::{Path, PathBuf};

/// The SVG loader of the command line: system fonts plus the fonts the binary embeds (so that
/// `<text>` draws on a machine without fonts).
fn loader() -> SvgLoader {
    let mut loader = SvgLoader::new();
    loader.add_font_data(epaint_default_fonts::UBUNTU_LIGHT.to_vec());
    loader.add_font_data(epaint_default_fonts::HACK_REGULAR.to_vec());
    loader
}

/// Where to draw: the GPU (one context and one renderer for every file) or the CPU.
enum Painter {
    Gpu(Box<(GpuContext, PathRenderer)>),
    Cpu,
}

impl Painter {
    fn new(backend: Backend) -> Result<Self, Error> {
        Ok(match backend {
            Backend::Gpu => {
                let ctx = GpuContext::headless()?;
                let renderer = PathRenderer::new(&ctx.device)?;
                Painter::Gpu(Box::new((ctx, renderer)))
            }
            Backend::Cpu => Painter::Cpu,
        })
    }

    fn paint(
        &self,
        drawing: &Drawing,
        (options, fit): (&RasterOptions, &OutputFit),
    ) -> Result<image::RgbaImage, Error> {
        options.validate()?;
        let fitted = casteljau::raster::fit_to(drawing, fit)?;
        match self {
            Painter::Gpu(gpu) => gpu.1.render(&gpu.0, &fitted, options),
            Painter::Cpu => casteljau::raster::raster_cpu(&fitted, options),
        }
    }
}

/// One SVG file drawn.
struct Drawn {
    image: image::RgbaImage,
    warnings: Vec<String>,
    paths: usize,
    segments: usize,
}

impl Painter {
    /// Parse and draw one SVG file at the settings' size. On the CPU the file is painted as it
    /// is converted (`rasterize_svg_cpu`: the whole drawing never exists at once).
    fn svg(&self, loader: &SvgLoader, svg: &Path, settings: &Settings) -> Result<Drawn, Error> {
        match self {
            Painter::Gpu(_) => {
                let drawing = load(loader, svg)?;
                let (options, fit) = settings.options(&drawing)?;
                let image = self.paint(&drawing, (&options, &fit))?;
                Ok(Drawn {
                    image,
                    paths: drawing.paths.len(),
                    segments: drawing.segments().count(),
                    warnings: drawing.warnings,
                })
            }
            Painter::Cpu => {
                let bytes = io::read_input(svg)?;
                let text = std::str::from_utf8(&bytes)
                    .map_err(|e| io::io_error(svg, format!("not UTF-8 text: {e}")))?;
                let r = casteljau::raster::rasterize_svg_cpu(
                    loader,
                    text,
                    &svg.display().to_string(),
                    |w, h| {
                        let (options, fit) = settings.options_for(w, h)?;
                        options.validate()?;
                        Ok((options, fit))
                    },
                )?;
                Ok(Drawn {
                    image: r.image,
                    warnings: r.warnings,
                    paths: r.paths,
                    segments: r.segments,
                })
            }
        }
    }
}

/// The size and settings shared by every file of a run.
struct Settings {
    width: Option<u32>,
    height: Option<u32>,
    scale: Option<f64>,
    options: RasterOptions,
}

impl Settings {
    /// The options for `drawing` and how it maps onto its output size, from the settings.
    fn options(&self, drawing: &Drawing) -> Result<(RasterOptions, OutputFit), Error> {
        self.options_for(drawing.width, drawing.height)
    }

    /// The options for a canvas of `w` × `h` units.
    fn options_for(&self, w: f64, h: f64) -> Result<(RasterOptions, OutputFit), Error> {
        let fit = casteljau::raster::output_fit(w, h, self.width, self.height, self.scale)?;
        let mut options = self.options;
        options.width = fit.width;
        options.height = fit.height;
        Ok((options, fit))
    }
}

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
    if size.is_some() && text.is_none() {
        return Err(Error::InvalidArgument {
            name: "size",
            reason: "is the font size of --text; an SVG's size is --width, --height or --scale"
                .into(),
        });
    }
    let mut options = RasterOptions::default();
    options.tolerance = tolerance;
    options.samples_per_pixel = samples_per_pixel;
    options.background = casteljau::raster::parse_color(&background)?;
    // The size is checked per file; the rest before any work.
    let mut check = options;
    check.width = 1;
    check.height = 1;
    check.validate()?;
    let settings = Settings {
        width,
        height,
        scale,
        options,
    };
    let batch = input.len() > 1
        || input.iter().any(|p| p.is_dir())
        || output.as_os_str().to_string_lossy().ends_with('/')
        || output.is_dir();
    if batch {
        return run_batch(&input, &output, &settings, backend);
    }
    let inputs: Vec<&Path> = input.iter().chain(&font).map(|p| p.as_path()).collect();
    require_extension(&output, "png", "output", &inputs)?;
    let start = std::time::Instant::now();
    let painter = Painter::new(backend)?;
    let drawn = match (input.first(), &font) {
        (Some(svg), _) => painter.svg(&loader(), svg, &settings)?,
        (None, Some(f)) => {
            let data = io::read_input(f)?;
            let drawing = casteljau::raster::text_drawing(
                &data,
                &f.display().to_string(),
                text.as_deref().unwrap_or(""),
                size.unwrap_or(48.0),
            )?;
            let (options, fit) = settings.options(&drawing)?;
            options.validate()?;
            Drawn {
                image: painter.paint(&drawing, (&options, &fit))?,
                paths: drawing.paths.len(),
                segments: drawing.segments().count(),
                warnings: drawing.warnings,
            }
        }
        (None, None) => unreachable!("clap requires an input or --font"),
    };
    for w in &drawn.warnings {
        eprintln!("warning: {w}");
    }
    io::write_atomic(&output, &io::png_bytes(&drawn.image)?)?;
    eprintln!(
        "wrote {} ({}×{}, {} paths, {} segments) in {:.2?}",
        output.display(),
        drawn.image.width(),
        drawn.image.height(),
        drawn.paths,
        drawn.segments,
        start.elapsed()
    );
    Ok(Outcome::Ok)
}

/// Read and parse one SVG file.
fn load(loader: &SvgLoader, svg: &Path) -> Result<Drawing, Error> {
    let bytes = io::read_input(svg)?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| io::io_error(svg, format!("not UTF-8 text: {e}")))?;
    loader.load(text, &svg.display().to_string())
}

/// The `.svg` files under `dir`, sorted, depth first. Symlinked folders are followed, each real
/// folder once (`seen`, by canonical path), so a link back up the tree cannot loop.
pub(crate) fn svg_files(
    dir: &Path,
    seen: &mut std::collections::HashSet<PathBuf>,
    out: &mut Vec<PathBuf>,
) -> Result<(), Error> {
    let real = std::fs::canonicalize(dir).map_err(|e| io::io_error(dir, e))?;
    if !seen.insert(real) {
        return Ok(());
    }
    let entries = std::fs::read_dir(dir).map_err(|e| io::io_error(dir, e))?;
    let mut paths: Vec<PathBuf> = entries
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()
        .map_err(|e| io::io_error(dir, e))?;
    paths.sort();
    for p in paths {
        if p.is_dir() {
            svg_files(&p, seen, out)?;
        } else if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("svg")) {
            out.push(p);
        }
    }
    Ok(())
}

/// Batch mode: every input SVG (folders searched for `.svg` files) to `out_dir`, as the file's
/// name (or its path under the folder given) with `.png`. A file that fails is reported and the
/// batch goes on; the summary counts them, and any failure makes the exit status 1.
fn run_batch(
    inputs: &[PathBuf],
    out_dir: &Path,
    settings: &Settings,
    backend: Backend,
) -> Result<Outcome, Error> {
    // (input, output) pairs, checked before any work.
    let mut jobs: Vec<(PathBuf, PathBuf)> = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let mut files = Vec::new();
            svg_files(input, &mut Default::default(), &mut files)?;
            for f in files {
                let rel = f.strip_prefix(input).unwrap_or(&f).with_extension("png");
                jobs.push((f.clone(), out_dir.join(rel)));
            }
        } else {
            let name = input
                .file_name()
                .map(|n| Path::new(n).with_extension("png"))
                .ok_or_else(|| io::io_error(input, "not a file name"))?;
            jobs.push((input.clone(), out_dir.join(name)));
        }
    }
    if jobs.is_empty() {
        return Err(Error::InvalidArgument {
            name: "input",
            reason: "no SVG files to render".into(),
        });
    }
    for (i, (a, out)) in jobs.iter().enumerate() {
        if let Some((b, _)) = jobs[..i].iter().find(|(_, o)| o == out) {
            return Err(Error::InvalidArgument {
                name: "output",
                reason: format!(
                    "{} and {} would both be written to {}",
                    b.display(),
                    a.display(),
                    out.display()
                ),
            });
        }
    }
    std::fs::create_dir_all(out_dir).map_err(|e| io::io_error(out_dir, e))?;
    let all_inputs: Vec<&Path> = jobs.iter().map(|(i, _)| i.as_path()).collect();
    let inputs = atomic::Inputs::new(&all_inputs);
    let start = std::time::Instant::now();
    let painter = Painter::new(backend)?;
    let loader = loader();
    let bar = progress_bar();
    bar.set_length(jobs.len() as u64);
    let failures = std::sync::Mutex::new(Vec::new());
    let warned = std::sync::atomic::AtomicUsize::new(0);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let job = |input: &PathBuf, out: &PathBuf| -> Result<usize, Error> {
        inputs.check(out, "output")?;
        let drawn = painter.svg(&loader, input, settings)?;
        for w in &drawn.warnings {
            bar.suspend(|| eprintln!("warning: {w}"));
        }
        let png = io::png_bytes(&drawn.image)?;
        // The output's subfolder only once there is something to put in it: a file that
        // fails leaves no empty folder behind.
        if let Some(dir) = out.parent() {
            std::fs::create_dir_all(dir).map_err(|e| io::io_error(dir, e))?;
        }
        atomic::check_output(out)?;
        io::write_atomic(out, &png)?;
        Ok(drawn.warnings.len())
    };
    let work = || loop {
        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let Some((input, out)) = jobs.get(i) else {
            break;
        };
        bar.set_message(input.display().to_string());
        match job(input, out) {
            Ok(w) => {
                warned.fetch_add(usize::from(w > 0), std::sync::atomic::Ordering::Relaxed);
            }
            Err(e) => {
                // Every line names its file (a size or GPU error does not by itself).
                let (name, report) = (input.display().to_string(), e.report());
                let line = if report.starts_with(&name) {
                    report
                } else {
                    format!("{name}: {report}")
                };
                bar.suspend(|| eprintln!("error: {line}"));
                failures
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .push(input.clone());
            }
        }
        bar.inc(1);
    };
    // The CPU backend draws files on every core (each file on one); the GPU backend's one
    // device takes them in turn.
    let threads = match painter {
        Painter::Cpu => std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(jobs.len()),
        Painter::Gpu(_) => 1,
    };
    std::thread::scope(|s| {
        for _ in 1..threads {
            s.spawn(work);
        }
        work();
    });
    let failures = failures.into_inner().unwrap_or_else(|e| e.into_inner());
    let warned = warned.into_inner();
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    let done = jobs.len() - failures.len();
    eprintln!(
        "rendered {done} of {} files into {} ({} failed, {warned} with warnings) in {seconds:.2} s: {:.1} files/s",
        jobs.len(),
        out_dir.display(),
        failures.len(),
        jobs.len() as f64 / seconds.max(1e-9)
    );
    Ok(if failures.is_empty() {
        Outcome::Ok
    } else {
        Outcome::Failed
    })
}
