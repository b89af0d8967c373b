//! The `casteljau` command-line tool: `eval`, `tessellate`, `validate`, `bench`, `raster` and
//! `demo`, one file per command over the library's public API.

mod args;
mod atomic;
mod bench;
mod demo;
mod io;
mod raster;
mod stream;
mod tessellate;
mod validate;

use args::{Cli, Command};
use casteljau::Error;
use clap::Parser;
use std::path::Path;
use std::process::ExitCode;

/// Outcome of a command: success, or checks that failed (exit 1).
pub(crate) enum Outcome {
    Ok,
    Failed,
}

/// Exit status after an interrupt (128 + SIGINT, as shells report it).
const INTERRUPTED: i32 = 130;

fn main() -> ExitCode {
    // Ctrl-C, SIGTERM or SIGHUP part-way through an output: its temporary file goes, the target
    // stays as it was (module `atomic`). Installing fails only where a handler is already set.
    let _ = ctrlc::set_handler(|| {
        let n = atomic::remove_pending();
        eprintln!("interrupted: {n} unfinished output file(s) removed, targets left as they were");
        std::process::exit(INTERRUPTED);
    });
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Eval(a) => tessellate::eval(a),
        Command::Tessellate(a) => tessellate::run(a),
        Command::Validate(a) => validate::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Raster(a) => raster::run(a),
        Command::Demo(a) => demo::run(a),
    };
    match result {
        Ok(Outcome::Ok) => ExitCode::SUCCESS,
        Ok(Outcome::Failed) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {}{}", e.report(), hint(&e));
            ExitCode::from(2)
        }
    }
}

/// What the command line adds to a library error: how to act on it here.
fn hint(e: &Error) -> &'static str {
    match e {
        Error::NoAdapter { .. } => {
            ". Install a Vulkan driver: on Debian/Ubuntu `apt-get install -y mesa-vulkan-drivers` \
             gives the lavapipe software driver; or use `--backend cpu`"
        }
        Error::Wgpu(w) if matches!(w.as_ref(), casteljau::wgpu::Error::OutOfMemory { .. }) => {
            " (the GPU ran out of memory: try a smaller size, --samples-per-pixel 1, or --backend cpu)"
        }
        Error::Segment { source, .. } => match source.as_ref() {
            Error::InvalidArgument { name: "cap", .. } => {
                " (raise --max-vertices, or pass --allow-capped)"
            }
            Error::OutsideF32 { .. } => " (--backend cpu computes in f64)",
            Error::NonFiniteResult { .. } => {
                " (--method decasteljau keeps intermediate values smaller; --backend cpu computes in f64)"
            }
            _ => "",
        },
        _ => "",
    }
}

/// A progress bar on stderr; indicatif draws nothing when stderr is not a terminal.
pub(crate) fn progress_bar() -> indicatif::ProgressBar {
    let bar =
        indicatif::ProgressBar::with_draw_target(Some(0), indicatif::ProgressDrawTarget::stderr());
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{spinner} [{elapsed_precise}] [{bar:30}] {pos}/{len} {msg}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    bar
}

/// Check an output path before any work: its extension, its folder, and that it is no input.
pub(crate) fn require_extension(
    path: &Path,
    ext: &str,
    name: &'static str,
    inputs: &[&Path],
) -> Result<(), Error> {
    let ok = path
        .extension()
        .is_some_and(|e| e.to_string_lossy().eq_ignore_ascii_case(ext));
    if !ok {
        return Err(Error::InvalidArgument {
            name,
            reason: format!("{}: expected a .{ext} file", path.display()),
        });
    }
    atomic::check_output(path)?;
    atomic::check_not_input(path, inputs, name)
}

/// Write `bytes` to `output` atomically, or to standard output.
pub(crate) fn emit(output: Option<&Path>, bytes: &[u8]) -> Result<(), Error> {
    match output {
        Some(p) => io::write_atomic(p, bytes),
        None => atomic::write_stdout(bytes),
    }
}

/// Stream into `output` atomically, or into standard output: `produce` gets the writer and the
/// name its I/O errors should carry.
pub(crate) fn emit_with(
    output: Option<&Path>,
    produce: impl FnOnce(&mut dyn std::io::Write, &str) -> Result<(), Error>,
) -> Result<(), Error> {
    match output {
        Some(p) => {
            let name = p.display().to_string();
            atomic::write_atomic_with(p, |w| produce(w, &name))
        }
        None => atomic::write_stdout_with(|w| produce(w, "<stdout>")),
    }
}
