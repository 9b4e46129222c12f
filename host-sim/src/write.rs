//! Writing output files without ever destroying something else:
//!
//! - a regular file (or a path that does not exist yet) is written into a
//!   temporary file in the same folder, then renamed over the target, so a
//!   failed or interrupted run never leaves a half-written file;
//! - a symbolic link is followed: the file it points to is written (the link
//!   stays a link);
//! - a FIFO, a device or anything else that is not a regular file is opened
//!   and written in place (`--out /dev/stdout` stays a device);
//! - the path `-` means standard output;
//! - a regular file that is read-only is refused, never replaced.
//!
//! Files the user may edit (robot files, resolved scenarios) are written by
//! [`write_generated`], which marks them with a checksum and refuses to
//! replace a file it did not write, or that was edited since, unless
//! `force` is given.

use anyhow::{bail, Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// `true` for the path `-` (standard output).
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Follows symbolic links (also dangling ones) to the path really written.
fn resolve_links(path: &Path) -> PathBuf {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => match std::fs::read_link(&p) {
                Ok(t) => {
                    p = match p.parent() {
                        Some(d) if t.is_relative() => d.join(t),
                        _ => t,
                    };
                }
                Err(_) => break,
            },
            _ => break,
        }
    }
    p
}

/// Writes `bytes` to `path` (see the module documentation), creating the
/// parent folder if needed.
///
/// # Errors
/// Any I/O error, with the path in the message; a read-only target. The
/// target is untouched on error (a regular file) or partly written (a FIFO
/// or device).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if is_stdout(path) {
        let mut out = std::io::stdout().lock();
        return match out.write_all(bytes).and_then(|()| out.flush()) {
            // The reader stopped (`| head`): not an error of ours.
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
            r => r.context("cannot write to standard output"),
        };
    }
    let target = resolve_links(path);
    if let Ok(m) = std::fs::metadata(&target) {
        if !m.is_file() {
            if m.is_dir() {
                bail!("cannot write {}: it is a folder", path.display());
            }
            // FIFO, device, socket: write into it, never replace it.
            let mut f = std::fs::OpenOptions::new()
                .write(true)
                .open(&target)
                .with_context(|| format!("cannot open {}", path.display()))?;
            f.write_all(bytes)
                .with_context(|| format!("cannot write {}", path.display()))?;
            return Ok(());
        }
        if m.permissions().readonly() {
            bail!(
                "{} is read-only: not replacing it (make it writable or choose another output)",
                path.display()
            );
        }
    }
    let tmp = stage(&target, bytes)?;
    commit(&tmp, &target).with_context(|| format!("cannot write {}", path.display()))
}

/// Writes `bytes` into a synced temporary file next to `target`.
fn stage(target: &Path, bytes: &[u8]) -> Result<PathBuf> {
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("cannot create folder {}", dir.display()))?;
    let name = target
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(e).with_context(|| format!("cannot write {}", target.display()));
    }
    Ok(tmp)
}

fn commit(tmp: &Path, target: &Path) -> std::io::Result<()> {
    let r = std::fs::rename(tmp, target);
    if r.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    r
}

/// Writes several files of one output folder all-or-nothing: every file
/// is staged first, and only when all are staged are they renamed into
/// place; then the files of `stale` not written this time are removed (so
/// the folder never mixes two runs). On error nothing of the folder changes.
///
/// # Errors
/// I/O, with the path.
pub fn write_folder(dir: &Path, files: &[(String, Vec<u8>)], stale: &[&str]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut staged: Vec<(PathBuf, PathBuf)> = Vec::new();
    for (name, bytes) in files {
        let target = resolve_links(&dir.join(name));
        let special = std::fs::metadata(&target).is_ok_and(|m| !m.is_file());
        if special {
            // A FIFO or device placed in the folder: written last, in place.
            continue;
        }
        match stage(&target, bytes) {
            Ok(tmp) => staged.push((tmp, target)),
            Err(e) => {
                for (t, _) in &staged {
                    let _ = std::fs::remove_file(t);
                }
                return Err(e);
            }
        }
    }
    for (tmp, target) in &staged {
        commit(tmp, target).with_context(|| format!("cannot write {}", target.display()))?;
    }
    for (name, bytes) in files {
        let target = resolve_links(&dir.join(name));
        if std::fs::metadata(&target).is_ok_and(|m| !m.is_file()) {
            write_atomic(&target, bytes)?;
        }
    }
    for name in stale {
        if !files.iter().any(|(n, _)| n == name) {
            let p = dir.join(name);
            if std::fs::symlink_metadata(&p).is_ok_and(|m| m.is_file()) {
                std::fs::remove_file(&p)
                    .with_context(|| format!("cannot remove the stale {}", p.display()))?;
            }
        }
    }
    Ok(())
}

/// FNV-1a, 64 bits: the checksum of a generated file's body.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The marker's text after the comment sign (`#` in TOML, `//` in Rust).
const MARK: &str = " written by host-sim, checksum ";

/// `body` with its first line, a `#` comment, marking it as written by
/// this tool.
pub fn mark_generated(body: &str) -> String {
    mark_with("#", body)
}

fn mark_with(comment: &str, body: &str) -> String {
    format!(
        "{comment}{MARK}{:016x} (edit freely: host-sim then refuses to overwrite it without --force)\n{body}",
        fnv1a(body.as_bytes())
    )
}

/// `true` if `text` is a file [`mark_generated`] made and nobody edited.
pub fn is_unedited_generated(text: &str) -> bool {
    is_unedited_with("#", text)
}

fn is_unedited_with(comment: &str, text: &str) -> bool {
    let Some((first, body)) = text.split_once('\n') else {
        return false;
    };
    let Some(rest) = first
        .strip_prefix(comment)
        .and_then(|r| r.strip_prefix(MARK))
    else {
        return false;
    };
    rest.get(..16)
        .and_then(|h| u64::from_str_radix(h, 16).ok())
        .is_some_and(|h| h == fnv1a(body.as_bytes()))
}

/// Writes a file the user may edit (a robot file, a resolved scenario):
/// marked by [`mark_generated`]. An existing regular file is replaced only
/// if this tool wrote it and it was not edited since, or with `force`.
///
/// # Errors
/// An existing file that is not ours (the message names `--force`), I/O.
pub fn write_generated(path: &Path, body: &str, force: bool) -> Result<()> {
    write_marked(path, "#", body, force)
}

/// [`write_generated`] for Rust source (`host-sim codegen --out`): the
/// marker is a `//` comment.
///
/// # Errors
/// As [`write_generated`].
pub fn write_generated_rust(path: &Path, body: &str, force: bool) -> Result<()> {
    write_marked(path, "//", body, force)
}

fn write_marked(path: &Path, comment: &str, body: &str, force: bool) -> Result<()> {
    if !force && !is_stdout(path) {
        let target = resolve_links(path);
        if std::fs::metadata(&target).is_ok_and(|m| m.is_file()) {
            let ours =
                std::fs::read_to_string(&target).is_ok_and(|t| is_unedited_with(comment, &t));
            if !ours {
                bail!(
                    "{} exists and was not written by host-sim (or was edited since): not overwriting it; pass --force to replace it",
                    path.display()
                );
            }
        }
    }
    write_atomic(path, mark_with(comment, body).as_bytes())
}
