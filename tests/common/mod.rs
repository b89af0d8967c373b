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

thread_local! {
    /// The running test's scratch folder: libtest runs each test on its own thread, so the
    /// folder is the test's alone and is removed when the test ends (pass or fail).
    static SCRATCH: tempfile::TempDir = tempfile::Builder::new()
        .prefix("casteljau-test-")
        .tempdir()
        .expect("a scratch folder in the system's temporary folder");
}

/// A path in the running test's own scratch folder (the same path for the same name within a
/// test; removed with the folder when the test ends).
pub fn tmp(name: &str) -> std::path::PathBuf {
    SCRATCH.with(|d| d.path().join(name))
}

/// Run the binary; return its status, stderr and peak resident memory in bytes: the kernel's
/// high-water mark (`VmHWM` in `/proc/PID/status`, which only grows), read every 2 ms until the
/// process exits. Standard output is discarded; stderr is read on a thread so it never blocks.
pub fn casteljau_peak_rss(args: &[&str]) -> (std::process::ExitStatus, Vec<u8>, u64) {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_casteljau"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("runs");
    let mut stderr = child.stderr.take().expect("piped");
    let reader = std::thread::spawn(move || {
        let mut err = Vec::new();
        let _ = std::io::Read::read_to_end(&mut stderr, &mut err);
        err
    });
    let status_file = format!("/proc/{}/status", child.id());
    let mut peak = 0u64;
    let status = loop {
        if let Ok(text) = std::fs::read_to_string(&status_file) {
            if let Some(kb) = text
                .lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
            {
                peak = peak.max(kb * 1024);
            }
        }
        if let Some(status) = child.try_wait().expect("waits") {
            break status;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    };
    let err = reader.join().expect("stderr reader");
    (status, err, peak)
}
