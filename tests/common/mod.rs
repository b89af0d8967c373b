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

/// Run the `casteljau` binary.
pub fn casteljau(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_casteljau"))
        .args(args)
        .output()
        .expect("runs")
}

/// A path in this test binary's own scratch folder.
pub fn tmp(name: &str) -> std::path::PathBuf {
    let crate_name = module_path!().split("::").next().unwrap_or("tests");
    let dir = std::env::temp_dir().join(format!("casteljau-{crate_name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}
