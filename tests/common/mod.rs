//! Shared helpers of the GPU tests.
#![allow(dead_code)]

use casteljau::gpu::GpuContext;

/// A headless GPU context, or `None` after printing "skipped: no adapter" — unless
/// `CASTELJAU_REQUIRE_GPU=1`, when a missing adapter fails the test.
pub fn gpu(test: &str) -> Option<GpuContext> {
    match GpuContext::headless() {
        Ok(ctx) => {
            eprintln!("{test}: adapter {}", ctx.describe());
            Some(ctx)
        }
        Err(e) => {
            if std::env::var("CASTELJAU_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("{test}: CASTELJAU_REQUIRE_GPU=1 but {e}");
            }
            eprintln!("{test}: skipped: no adapter ({e})");
            None
        }
    }
}
