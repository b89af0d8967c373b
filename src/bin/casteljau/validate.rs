//! `casteljau validate`: every GPU kernel against the f64 reference.

use crate::args::{GenDefaults, ValidateArgs};
use crate::{io, progress_bar, require_extension, Outcome};
use casteljau::gpu::GpuContext;
use casteljau::validate::{self, ValidateOptions};
use casteljau::Error;

/// Parse `KERNEL=VALUE` thresholds into the options.
fn apply_thresholds(list: &[String], options: &mut ValidateOptions) -> Result<(), Error> {
    for item in list {
        let bad = |reason: String| Error::InvalidArgument {
            name: "threshold",
            reason: format!("{item:?}: {reason}"),
        };
        let (kernel, value) = item
            .split_once('=')
            .ok_or_else(|| bad("expected KERNEL=VALUE".into()))?;
        let value: f64 = value
            .trim()
            .parse()
            .map_err(|_| bad("the value is not a number".into()))?;
        let key = kernel.trim().to_lowercase().replace('_', "-");
        let slot = match key.as_str() {
            "de-casteljau" | "decasteljau" => 0,
            "horner" => 1,
            "forward-classic" => 2,
            "forward-chunked" | "forward" => 3,
            "adaptive" => {
                options.adaptive_threshold = value;
                continue;
            }
            _ => return Err(bad(
                "unknown kernel; use de-casteljau, horner, forward-classic, forward-chunked or adaptive".into(),
            )),
        };
        options.thresholds[slot] = Some(value);
    }
    options.validate()
}

/// `casteljau validate`.
pub(crate) fn run(args: ValidateArgs) -> Result<Outcome, Error> {
    let ValidateArgs {
        input,
        samples,
        chunk,
        tolerance,
        threshold,
        report,
        plot,
    } = args;
    let mut options = ValidateOptions::default();
    options.samples = samples;
    options.chunk = chunk;
    options.tolerance = tolerance;
    apply_thresholds(&threshold, &mut options)?;
    let inputs: Vec<&std::path::Path> = input.file.iter().map(|p| p.as_path()).collect();
    if let Some(p) = &report {
        require_extension(p, "json", "report", &inputs)?;
    }
    if let Some(p) = &plot {
        require_extension(p, "png", "plot", &inputs)?;
    }
    let (segments, source) = input.load(GenDefaults {
        count: 2_000,
        min_degree: Some(1),
        max_degree: 31,
        rational: 0.5,
        three_d: true,
        offset: 0.0,
        gamma: 0.25,
        intervals: true,
    })?;
    let ctx = GpuContext::headless()?;
    let bar = progress_bar();
    let result = validate::run(&ctx, &segments, source, &options, &|what, done, total| {
        bar.set_length(total);
        bar.set_position(done);
        bar.set_message(what.to_string());
    });
    bar.finish_and_clear();
    let result = result?;
    print!("{}", result.table());
    if let Some(p) = &report {
        let json = serde_json::to_string_pretty(&result).map_err(|e| io::io_error(p, e))?;
        io::write_atomic(p, json.as_bytes())?;
        eprintln!("wrote {}", p.display());
    }
    if let Some(p) = &plot {
        io::write_atomic(p, &casteljau::validate::plot::validation_png(&result)?)?;
        eprintln!("wrote {}", p.display());
    }
    Ok(if result.pass {
        Outcome::Ok
    } else {
        Outcome::Failed
    })
}
