//! `casteljau validate`: every GPU kernel against the f64 reference.

use crate::args::{GenDefaults, InputArgs, ValidateArgs};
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
        // `bound`: each segment's documented error bound instead of a fixed threshold.
        let value: Option<f64> = match value.trim() {
            "bound" => None,
            v => Some(
                v.parse()
                    .map_err(|_| bad("the value is not a number or `bound`".into()))?,
            ),
        };
        let key = kernel.trim().to_lowercase().replace('_', "-");
        let slot = match key.as_str() {
            "de-casteljau" | "decasteljau" => 0,
            "horner" => 1,
            "forward-classic" => 2,
            "forward-chunked" | "forward" => 3,
            "adaptive" => {
                options.adaptive_threshold =
                    value.ok_or_else(|| bad("the adaptive threshold is a number".into()))?;
                continue;
            }
            _ => return Err(bad(
                "unknown kernel; use de-casteljau, horner, forward-classic, forward-chunked or adaptive".into(),
            )),
        };
        options.thresholds[slot] = value;
    }
    options.validate()
}

/// The generator's defaults for validate: every degree, half rational, 2D and 3D.
fn defaults() -> GenDefaults {
    GenDefaults {
        count: 2_000,
        // Chunks of segments are validated at a time; the segments themselves and a few hundred
        // bytes of results per segment are held.
        max_count: (
            1_000_000,
            " (for more, --soak K validates K chunks of --random N in the memory of one)",
        ),
        min_degree: Some(1),
        max_degree: 31,
        rational: 0.5,
        three_d: true,
        offset: 0.0,
        gamma: 0.25,
        intervals: true,
    }
}

/// `--soak K`: K chunks with consecutive seeds, one line each and the worst over all.
fn soak_run(
    mut input: InputArgs,
    chunks: u64,
    options: &ValidateOptions,
) -> Result<Outcome, Error> {
    if chunks == 0 {
        return Err(Error::InvalidArgument {
            name: "soak",
            reason: "need at least 1 chunk".into(),
        });
    }
    let ctx = GpuContext::headless()?;
    let first = input.seed;
    let mut worst: Vec<(&'static str, f64)> = Vec::new();
    let mut worst_adaptive = 0.0f64;
    let (mut failed, mut segments_total) = (0u64, 0usize);
    for k in 0..chunks {
        input.seed = first.wrapping_add(k);
        let (segments, source) = input.load(defaults())?;
        let r = validate::run(&ctx, &segments, source, options, &|_, _, _| {})?;
        segments_total += segments.len();
        let mut line = format!(
            "chunk {}/{chunks} (seed {}, {} segments, {:.1} s): {}",
            k + 1,
            input.seed,
            segments.len(),
            r.seconds,
            if r.pass { "PASS" } else { "FAIL" }
        );
        for kr in &r.kernels {
            line.push_str(&format!("; {} {:.2e}", kr.kernel, kr.overall.max_rel));
            match worst.iter_mut().find(|(name, _)| *name == kr.kernel) {
                Some(w) => w.1 = w.1.max(kr.overall.max_rel),
                None => worst.push((kr.kernel, kr.overall.max_rel)),
            }
        }
        let dev = r.adaptive.overall.max_deviation_over_tolerance;
        worst_adaptive = worst_adaptive.max(dev);
        line.push_str(&format!("; adaptive deviation/tolerance {dev:.3}"));
        println!("{line}");
        for f in &r.failures {
            println!("  {f}");
        }
        failed += u64::from(!r.pass);
    }
    let kernels: Vec<String> = worst.iter().map(|(k, v)| format!("{k} {v:.2e}")).collect();
    println!(
        "soak: {chunks} chunks, {segments_total} segments, {failed} failed; worst relative error {}; adaptive deviation/tolerance {worst_adaptive:.3}",
        kernels.join(", ")
    );
    Ok(if failed == 0 {
        Outcome::Ok
    } else {
        Outcome::Failed
    })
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
        soak,
    } = args;
    let mut options = ValidateOptions::default();
    options.samples = samples;
    options.chunk = chunk.unwrap_or(casteljau::eval::AUTO_CHUNK);
    options.tolerance = tolerance;
    apply_thresholds(&threshold, &mut options)?;
    let inputs: Vec<&std::path::Path> = input.file.iter().map(|p| p.as_path()).collect();
    if let Some(p) = &report {
        require_extension(p, "json", "report", &inputs)?;
    }
    if let Some(p) = &plot {
        require_extension(p, "png", "plot", &inputs)?;
    }
    if let Some(chunks) = soak {
        return soak_run(input, chunks, &options);
    }
    let (segments, source) = input.load(defaults())?;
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
