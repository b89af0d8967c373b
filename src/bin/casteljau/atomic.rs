//! Safe output files. A regular file (new or existing) is replaced atomically: the bytes go to a
//! temporary file created exclusively (`create_new`, so a planted file or symlink is never opened)
//! under an unpredictable name in the target's own folder, are flushed to disk, get the existing
//! file's permissions, and are renamed over the target. A symlinked target is written through: the
//! file it points to is replaced and the link is kept. A target that is not a regular file (a
//! device such as `/dev/null`, a FIFO) is written directly and never replaced; a folder is an error.
//! On any failure the temporary file is removed and the target is untouched; so it is when the
//! process is interrupted (Ctrl-C, SIGTERM, SIGHUP: [`remove_pending`], called by the handler
//! `main` installs). Only a kill that cannot be caught (SIGKILL, power loss) leaves one behind.

use crate::io::io_error;
use casteljau::{Error, Result};
use std::fs::{File, OpenOptions};
use std::hash::{BuildHasher, Hasher};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// How many temporary names to try before giving up (each collision is an existing file).
const NAME_TRIES: usize = 16;

/// The temporary files being written, for [`remove_pending`].
static PENDING: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

fn pending() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    // A panic while the list was held leaves it as it was: still the files to remove.
    PENDING.lock().unwrap_or_else(|e| e.into_inner())
}

/// Remove every temporary file still being written (the interrupt handler's work before the
/// process exits); returns how many there were. Their targets are untouched.
pub(crate) fn remove_pending() -> usize {
    let files = std::mem::take(&mut *pending());
    for f in &files {
        let _ = std::fs::remove_file(f);
    }
    files.len()
}

/// Write `bytes` to `path` as described in the module docs.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes).map_err(|e| io_error(path, e)))
}

/// Stream into `path` as described in the module docs: `produce` writes the content a block at a
/// time into a buffered writer (a temporary file, or the device itself), so that no output is held
/// whole in memory. If `produce` fails, its error is returned and the target is left as it was
/// (a device has received what was written).
pub(crate) fn write_atomic_with(
    path: &Path,
    produce: impl FnOnce(&mut dyn Write) -> Result<()>,
) -> Result<()> {
    let target = resolve(path)?;
    match std::fs::metadata(&target) {
        Ok(m) if m.is_dir() => Err(io_error(path, "is a folder, not a file")),
        Ok(m) if !m.is_file() => write_in_place(path, &target, produce),
        Ok(m) => replace(path, &target, produce, Some(m.permissions())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => replace(path, &target, produce, None),
        Err(e) => Err(io_error(path, e)),
    }
}

/// The file a path names once symlinks are followed (the path itself when it does not exist).
/// A dangling link resolves to where it points, so the new file is created there.
fn resolve(path: &Path) -> Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let link = std::fs::read_link(&p).map_err(|e| io_error(path, e))?;
                p = match p.parent() {
                    Some(dir) if link.is_relative() => dir.join(link),
                    _ => link,
                };
            }
            _ => return Ok(p),
        }
    }
    Err(io_error(path, "too many levels of symbolic links"))
}

/// Devices and FIFOs: write to them as they are.
fn write_in_place(
    path: &Path,
    target: &Path,
    produce: impl FnOnce(&mut dyn Write) -> Result<()>,
) -> Result<()> {
    let f = OpenOptions::new()
        .write(true)
        .open(target)
        .map_err(|e| io_error(path, e))?;
    let mut w = BufWriter::new(f);
    produce(&mut w)?;
    w.flush().map_err(|e| io_error(path, e))
}

/// A name no other process can predict: the process id and 64 random bits (std's per-process
/// random hash keys, mixed with the time).
fn temp_name(file: &str) -> String {
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u128(
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos()),
    );
    format!(".{file}.{}.{:016x}.tmp", std::process::id(), h.finish())
}

/// Create a fresh temporary file beside `target`.
fn create_temp(path: &Path, target: &Path) -> Result<(File, PathBuf)> {
    let dir = target
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let file = target
        .file_name()
        .ok_or_else(|| io_error(path, "not a file name"))?
        .to_string_lossy();
    for _ in 0..NAME_TRIES {
        let tmp = dir.join(temp_name(&file));
        // Created and listed under the list's lock: an interrupt finds every file this process
        // made, and never one it did not.
        let mut list = pending();
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => {
                list.push(tmp.clone());
                return Ok((f, tmp));
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(io_error(
                    path,
                    format!(
                        "cannot create the temporary file for the atomic write in {}: {e}",
                        dir.display()
                    ),
                ));
            }
        }
    }
    Err(io_error(
        path,
        "could not create a temporary file beside it",
    ))
}

/// Take a temporary file off the pending list (renamed or removed).
fn unlist(list: &mut Vec<PathBuf>, tmp: &Path) {
    if let Some(i) = list.iter().position(|p| p == tmp) {
        list.swap_remove(i);
    }
}

/// Regular files: temporary file, permissions of the old file, rename.
fn replace(
    path: &Path,
    target: &Path,
    produce: impl FnOnce(&mut dyn Write) -> Result<()>,
    permissions: Option<std::fs::Permissions>,
) -> Result<()> {
    let (f, tmp) = create_temp(path, target)?;
    let mut w = BufWriter::new(f);
    let result = produce(&mut w).and_then(|()| {
        (|| {
            let f = w.into_inner().map_err(|e| e.into_error())?;
            if let Some(p) = permissions {
                f.set_permissions(p)?;
            }
            f.sync_all()?;
            drop(f);
            // Renamed and taken off the list under its lock (see `create_temp`).
            let mut list = pending();
            std::fs::rename(&tmp, target)?;
            unlist(&mut list, &tmp);
            Ok::<(), std::io::Error>(())
        })()
        .map_err(|e| io_error(path, e))
    });
    if result.is_err() {
        let mut list = pending();
        let _ = std::fs::remove_file(&tmp);
        unlist(&mut list, &tmp);
    }
    result
}

/// Check before any work that `path` can be an output: its folder exists and it is not a folder.
pub(crate) fn check_output(path: &Path) -> Result<()> {
    if path.as_os_str().to_string_lossy().ends_with('/') {
        return Err(io_error(
            path,
            "names a folder (it ends in /): give a file name",
        ));
    }
    let target = resolve(path)?;
    if std::fs::metadata(&target).is_ok_and(|m| m.is_dir()) {
        return Err(io_error(path, "is a folder, not a file"));
    }
    let dir = target
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(io_error(path, format!("{} is not a folder", dir.display()))),
        Err(_) => Err(io_error(
            path,
            format!("the folder {} does not exist", dir.display()),
        )),
    }
}

/// What identifies an existing file: device and inode on Unix, the canonical path elsewhere.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) enum FileId {
    #[cfg(unix)]
    Inode(u64, u64),
    #[cfg(not(unix))]
    Canonical(std::path::PathBuf),
}

/// The identity of an existing file (`None` where it cannot be read).
pub(crate) fn file_id(path: &Path) -> Option<FileId> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        std::fs::metadata(path)
            .ok()
            .map(|m| FileId::Inode(m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        std::fs::canonicalize(path).ok().map(FileId::Canonical)
    }
}

/// Refuse an output that is one of the inputs (it would be replaced before anyone could read it
/// back); `what` names the output option.
pub(crate) fn check_not_input(output: &Path, inputs: &[&Path], what: &'static str) -> Result<()> {
    Inputs::new(inputs).check(output, what)
}

/// The files of a batch's inputs, each looked up once: a batch checks each output against all
/// of them with one look-up (checking each pair took the 485-file svg-suite batch some 470 000
/// `stat` calls, over half its time).
pub(crate) struct Inputs<'a> {
    ids: std::collections::HashMap<FileId, &'a Path>,
}

impl<'a> Inputs<'a> {
    pub(crate) fn new(inputs: &[&'a Path]) -> Inputs<'a> {
        Inputs {
            ids: inputs
                .iter()
                .filter_map(|&i| file_id(i).map(|id| (id, i)))
                .collect(),
        }
    }

    /// [`check_not_input`] against these inputs.
    pub(crate) fn check(&self, output: &Path, what: &'static str) -> Result<()> {
        match file_id(output).and_then(|id| self.ids.get(&id)) {
            Some(i) => Err(Error::InvalidArgument {
                name: what,
                reason: format!(
                    "{} is the input file {}; write the output elsewhere",
                    output.display(),
                    i.display()
                ),
            }),
            None => Ok(()),
        }
    }
}

/// Write to standard output and flush, so that a full disk or a closed pipe is an error naming
/// `<stdout>`. (A descriptor closed before start-up cannot be told from `/dev/null`: Rust's
/// runtime reopens closed standard descriptors on `/dev/null`.)
pub(crate) fn write_stdout(bytes: &[u8]) -> Result<()> {
    write_stdout_with(|w| {
        w.write_all(bytes)
            .map_err(|e| io_error(Path::new("<stdout>"), e))
    })
}

/// Output to standard output held back before any of it is written: a result that fails within
/// this many bytes leaves standard output empty.
const STDOUT_SPOOL: usize = 64 << 20;

/// [`write_stdout`] for content produced a block at a time (see [`write_atomic_with`]). The first
/// [`STDOUT_SPOOL`] bytes are held, so that an output of up to that size is all or nothing, as
/// with `-o`; beyond it the blocks go out as they come, and an error part-way leaves what was
/// written (standard output cannot be taken back).
pub(crate) fn write_stdout_with(produce: impl FnOnce(&mut dyn Write) -> Result<()>) -> Result<()> {
    let mut spool = Spool {
        held: Vec::new(),
        out: None,
    };
    produce(&mut spool)?;
    spool
        .flush()
        .map_err(|e| io_error(Path::new("<stdout>"), e))
}

/// Holds output until it passes [`STDOUT_SPOOL`] bytes, then writes through.
struct Spool {
    held: Vec<u8>,
    out: Option<BufWriter<std::io::StdoutLock<'static>>>,
}

impl Write for Spool {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if let Some(out) = &mut self.out {
            return out.write(buf);
        }
        self.held.extend_from_slice(buf);
        if self.held.len() > STDOUT_SPOOL {
            let mut out = BufWriter::new(std::io::stdout().lock());
            out.write_all(&std::mem::take(&mut self.held))?;
            self.out = Some(out);
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        let out = self
            .out
            .get_or_insert_with(|| BufWriter::new(std::io::stdout().lock()));
        out.write_all(&std::mem::take(&mut self.held))?;
        out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scratch folder of its own for one test, removed when it goes out of scope.
    struct Scratch(tempfile::TempDir);

    impl std::ops::Deref for Scratch {
        type Target = Path;
        fn deref(&self) -> &Path {
            self.0.path()
        }
    }

    fn dir(name: &str) -> Scratch {
        let prefix = format!("casteljau-atomic-{name}-");
        Scratch(tempfile::Builder::new().prefix(&prefix).tempdir().unwrap())
    }

    fn leftovers(d: &Path) -> Vec<String> {
        std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".tmp"))
            .collect()
    }

    #[test]
    fn new_and_existing_files_keep_their_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let d = dir("perm");
        let p = d.join("out.json");
        write_atomic(&p, b"one").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"one");
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o600, "a 0600 file stays 0600");
        assert!(leftovers(&d).is_empty());
    }

    #[test]
    fn symlinked_target_is_written_through_and_the_link_kept() {
        let d = dir("link");
        let real = d.join("real.json");
        std::fs::write(&real, b"old").unwrap();
        let link = d.join("link.json");
        std::os::unix::fs::symlink("real.json", &link).unwrap();
        write_atomic(&link, b"new").unwrap();
        assert!(std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(std::fs::read(&real).unwrap(), b"new");
        // A dangling link creates the file it points to.
        let dangling = d.join("dangling.json");
        std::os::unix::fs::symlink("made.json", &dangling).unwrap();
        write_atomic(&dangling, b"made").unwrap();
        assert_eq!(std::fs::read(d.join("made.json")).unwrap(), b"made");
        assert!(std::fs::symlink_metadata(&dangling)
            .unwrap()
            .file_type()
            .is_symlink());
    }

    #[test]
    fn planted_symlinks_at_predictable_names_are_never_followed() {
        // The old temporary name was `.NAME.PID.tmp`: plant symlinks there (and at the names of
        // the next process ids) pointing at a victim file; the write must leave the victim alone.
        let d = dir("race");
        let victim = d.join("victim");
        std::fs::write(&victim, b"precious").unwrap();
        let pid = std::process::id();
        for p in pid..pid + 64 {
            let _ = std::os::unix::fs::symlink(&victim, d.join(format!(".out.json.{p}.tmp")));
        }
        let out = d.join("out.json");
        write_atomic(&out, b"result").unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
        assert_eq!(std::fs::read(&out).unwrap(), b"result");
        // And the exclusive create refuses a planted name outright.
        let planted = d.join("planted");
        std::os::unix::fs::symlink(&victim, &planted).unwrap();
        let e = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&planted);
        assert_eq!(e.unwrap_err().kind(), std::io::ErrorKind::AlreadyExists);
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
    }

    #[test]
    fn devices_are_written_not_replaced_and_folders_refused() {
        write_atomic(Path::new("/dev/null"), b"discarded").unwrap();
        let m = std::fs::metadata("/dev/null").unwrap();
        use std::os::unix::fs::FileTypeExt;
        assert!(
            m.file_type().is_char_device(),
            "/dev/null is still a device"
        );
        let d = dir("folder");
        let e = write_atomic(&d, b"x").unwrap_err();
        assert!(e.to_string().contains("is a folder"), "{e}");
        assert!(leftovers(&d).is_empty());
    }

    #[test]
    fn failure_leaves_no_file_and_the_target_untouched() {
        let d = dir("fail");
        let e = write_atomic(&d.join("missing/sub/out.json"), b"x").unwrap_err();
        assert!(e.to_string().contains("out.json"), "{e}");
        assert!(leftovers(&d).is_empty());
    }

    #[test]
    fn a_stream_that_fails_part_way_leaves_the_old_file() {
        let d = dir("stream");
        let p = d.join("out.json");
        std::fs::write(&p, b"old").unwrap();
        // Ten megabytes written through the buffer, then the producer fails.
        let e = write_atomic_with(&p, |w| {
            for _ in 0..10 {
                w.write_all(&[b'x'; 1 << 20]).map_err(|e| io_error(&p, e))?;
            }
            Err(Error::Gpu("device lost part-way".into()))
        })
        .unwrap_err();
        assert!(e.to_string().contains("device lost part-way"), "{e}");
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert!(leftovers(&d).is_empty(), "the temporary file is removed");
        // The same stream, finishing, replaces the file whole.
        write_atomic_with(&p, |w| w.write_all(b"new").map_err(|e| io_error(&p, e))).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
    }

    #[test]
    fn outputs_are_checked_before_any_work() {
        let d = dir("check");
        assert!(check_output(&d.join("fine.json")).is_ok());
        let e = check_output(&d.join("nope/out.json")).unwrap_err();
        assert!(e.to_string().contains("does not exist"), "{e}");
        let e = check_output(&d).unwrap_err();
        assert!(e.to_string().contains("is a folder"), "{e}");
        let slash = PathBuf::from(format!("{}/", d.join("fine.json").display()));
        let e = check_output(&slash).unwrap_err();
        assert!(e.to_string().contains("ends in /"), "{e}");
        let file = d.join("file");
        std::fs::write(&file, b"").unwrap();
        let e = check_output(&file.join("out.json")).unwrap_err();
        assert!(e.to_string().contains("is not a folder"), "{e}");
    }

    #[test]
    fn output_equal_to_an_input_is_refused() {
        let d = dir("same");
        let input = d.join("in.json");
        std::fs::write(&input, b"{}").unwrap();
        let alias = d.join("alias.json");
        std::os::unix::fs::symlink("in.json", &alias).unwrap();
        for out in [&input, &alias, &d.join("./in.json")] {
            let e = check_not_input(out, &[&input], "output").unwrap_err();
            assert!(e.to_string().contains("is the input file"), "{e}");
        }
        assert!(check_not_input(&d.join("other.json"), &[&input], "output").is_ok());
    }
}
