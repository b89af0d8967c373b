//! `casteljau bench`: throughput of every kernel against the CPU reference and the peers.

use crate::args::{BenchArgs, GenDefaults};
use crate::{emit, io, progress_bar, Outcome};
use casteljau::gpu::GpuContext;
use casteljau::validate::bench::BenchOptions;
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
    } = args;
    let mut options = BenchOptions::default();
    options.samples = samples;
    options.tolerance = tolerance;
    options.repeats = repeats;
    options.gpu = !no_gpu;
    options.validate()?;
    let (segments, source) = input.load(GenDefaults {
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
    })?;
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
