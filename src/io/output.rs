//! Writing outputs so that a crash never damages earlier results.
//!
//! - [`write_atomic`]: one file, written beside its place and renamed over
//!   it, so it is complete or absent (the old file stays until the new one
//!   is whole).
//! - [`Staging`]: a run's whole output folder. The run writes into a fresh
//!   hidden folder inside it (`.affcore-partial-<pid>-<n>/`); when every output
//!   is complete, [`Staging::commit`] moves them into place, file by file
//!   (renames within one file system: milliseconds), and removes the files
//!   an earlier run made that this one did not (listed in
//!   `.affcore-outputs.json`). A run that fails or is killed leaves the
//!   earlier results as they were and its partial outputs in the hidden
//!   folder (an interrupted recording there is readable after
//!   `affcore recover`).
//! - Writes refuse anything that is not a regular file (a device node, a
//!   folder, a socket), naming it; a symbolic link is followed to its target.

use crate::error::PathError;
use std::collections::BTreeSet;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Why an output cannot be written. Each message names the file or folder.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// A file or folder cannot be created, written, moved or removed.
    #[error(transparent)]
    Io(#[from] PathError),
    /// Something other than a regular file is where a file goes.
    #[error(
        "{}: exists and is not a regular file ({kind}); outputs are written only to regular \
         files",
        path.display()
    )]
    NotAFile {
        /// The path.
        path: PathBuf,
        /// What is there (`a folder`, `a named pipe`).
        kind: &'static str,
    },
    /// Something other than a folder is where the output folder goes.
    #[error(
        "{}: exists and is not a folder ({kind}); choose another output folder",
        path.display()
    )]
    NotAFolder {
        /// The path.
        path: PathBuf,
        /// What is there.
        kind: &'static str,
    },
    /// A value cannot be written as JSON.
    #[error("{}: cannot write as JSON", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The encoder's error.
        #[source]
        source: serde_json::Error,
    },
}

type Result<T, E = OutputError> = std::result::Result<T, E>;

/// The hidden folder of a run in progress, inside its output folder.
pub const STAGE_PREFIX: &str = ".affcore-partial-";
/// The list of files the last complete run wrote, inside its output folder.
pub const MANIFEST: &str = ".affcore-outputs.json";

/// An error unless `path` is absent or a regular file (following links).
pub(crate) fn check_writable(path: &Path) -> Result<()> {
    match std::fs::metadata(path) {
        Ok(m) if !m.is_file() => Err(OutputError::NotAFile {
            path: path.to_owned(),
            kind: kind_of(&m),
        }),
        _ => Ok(()),
    }
}

fn kind_of(m: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = m.file_type();
    if t.is_dir() {
        "a folder"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else if t.is_fifo() {
        "a named pipe"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a file"
    }
}

/// A fresh temporary file beside `path` for writing it before it is
/// renamed into place (`.NAME.<random>.tmp`): created with `O_EXCL`, so a
/// file or a symbolic link planted under its name is never written
/// through, and removed if it is dropped before
/// [`tempfile::NamedTempFile::persist`]. Its mode is a new file's (0666
/// less the umask), as `File::create` gives.
pub fn temp_beside(path: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    use std::os::unix::fs::PermissionsExt as _;
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .permissions(std::fs::Permissions::from_mode(0o666))
        .tempfile_in(dir)
}

/// Syncs the folder `dir`, so that a rename into it survives a crash.
pub(crate) fn sync_folder(dir: &Path) -> std::io::Result<()> {
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    std::fs::File::open(dir)?.sync_all()
}

/// Where writing `path` lands: `path` itself, or the target of the
/// symbolic link it is.
fn resolve(path: &Path) -> PathBuf {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => path.canonicalize().unwrap_or_else(|_| path.into()),
        _ => path.to_owned(),
    }
}

/// Writes `bytes` to a temporary file beside `path`, syncs it, and renames it
/// over `path`; creates the folder if needed. A crash leaves the old file or
/// none, never a half-written one. Refuses a `path` that is not a regular
/// file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let path = &resolve(path);
    if let Err(e) = check_writable(path) {
        return Err(std::io::Error::other(format!("{e:#}")));
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let mut tmp = temp_beside(path)?;
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    sync_folder(path.parent().unwrap_or(Path::new(".")))
}

/// Writes `value` as pretty-printed JSON to `path` with [`write_atomic`];
/// the error names the file.
pub(crate) fn write_json<T: serde::Serialize + ?Sized>(path: &Path, value: &T) -> Result<()> {
    let bytes = serde_json::to_vec_pretty(value).map_err(|source| OutputError::Json {
        path: path.to_owned(),
        source,
    })?;
    write_atomic(path, &bytes).map_err(PathError::at(path, "cannot write"))?;
    Ok(())
}

/// A run's output folder while the run writes into a fresh folder inside
/// it (see the module's documentation).
#[derive(Debug)]
pub struct Staging {
    out: PathBuf,
    stage: PathBuf,
    /// Files in the output folder that the commit removes (what this run
    /// makes obsolete, such as a stopped crowd's progress it resumed).
    obsolete: std::sync::Mutex<Vec<PathBuf>>,
}

impl Staging {
    /// Creates `out` if needed and a fresh stage inside it. Earlier
    /// interrupted runs' stages are left alone (they may hold a recording
    /// to recover) and named on standard error.
    pub fn begin(out: &Path) -> Result<Staging> {
        check_writable_dir(out)?;
        std::fs::create_dir_all(out)
            .map_err(PathError::at(out, "cannot create the output folder"))?;
        // The process's id and a fresh number: two runs in one process, or
        // processes with one id in two containers, never share a stage.
        let stage = out.join(format!(
            "{STAGE_PREFIX}{}-{}",
            std::process::id(),
            unique_suffix()
        ));
        for left in interrupted(out) {
            eprintln!(
                "note: {} holds the partial outputs of an interrupted run (a recording there \
                 opens after `affcore recover`); remove it when done",
                left.display()
            );
        }
        // `create_dir` fails on anything already there (a planted link
        // included) rather than write into it.
        std::fs::create_dir(&stage).map_err(PathError::at(&stage, "cannot create"))?;
        Ok(Staging {
            out: out.to_owned(),
            stage,
            obsolete: std::sync::Mutex::new(Vec::new()),
        })
    }

    /// The folder the run writes into.
    pub fn dir(&self) -> &Path {
        &self.stage
    }

    /// The output folder the results go to.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// Where to write a file meant for `path`: inside the stage when
    /// `path` lies in the output folder, else `path` itself.
    pub fn place(&self, path: &Path) -> PathBuf {
        match relative_to(path, &self.out) {
            Some(rel) => self.stage.join(rel),
            None => path.to_owned(),
        }
    }

    /// The path a staged file will have once in place (the inverse of
    /// [`Staging::place`]).
    pub fn shown(&self, path: &Path) -> PathBuf {
        match path.strip_prefix(&self.stage) {
            Ok(rel) => self.out.join(rel),
            Err(_) => path.to_owned(),
        }
    }

    /// Has [`Staging::commit`] remove `path`, a file in the output folder
    /// that the finished run makes obsolete (left alone if the run does not
    /// finish, or if it is not a regular file there by then).
    pub fn remove_on_commit(&self, path: &Path) {
        if let Ok(mut obsolete) = self.obsolete.lock() {
            obsolete.push(path.to_owned());
        }
    }

    /// Moves every staged file into place, removes the files of the earlier
    /// run that this one did not write and those it made obsolete, records
    /// this run's files and removes the stage.
    pub fn commit(self) -> Result<()> {
        let mut files = Vec::new();
        list_files(&self.stage, Path::new(""), &mut files)?;
        for rel in &files {
            let target = self.out.join(rel);
            check_writable(&target)?;
            if let Some(parent) = target.parent() {
                std::fs::create_dir_all(parent)
                    .map_err(PathError::at(parent, "cannot create the folder"))?;
            }
            std::fs::rename(self.stage.join(rel), &target)
                .map_err(PathError::at(&target, "cannot move into place"))?;
        }
        let manifest = self.out.join(MANIFEST);
        let earlier = read_manifest(&manifest);
        let now: BTreeSet<String> = files.iter().map(|p| p.display().to_string()).collect();
        write_json(&manifest, &now)?;
        for stale in earlier.difference(&now) {
            let path = self.out.join(stale);
            // Only files the earlier run listed, and only its own files.
            if own_file(&self.out, &path) {
                let _ = std::fs::remove_file(&path);
                remove_empty_parents(&path, &self.out);
            }
        }
        let obsolete = self.obsolete.lock().map(|o| o.clone()).unwrap_or_default();
        for path in obsolete {
            // Only files of the output folder that this run did not write
            // itself.
            let Some(rel) = relative_to(&path, &self.out) else {
                continue;
            };
            if !now.contains(&rel.display().to_string()) && own_file(&self.out, &path) {
                std::fs::remove_file(&path).map_err(PathError::at(&path, "cannot remove"))?;
            }
        }
        std::fs::remove_dir_all(&self.stage)
            .map_err(PathError::at(&self.stage, "cannot remove"))?;
        // The renames and removals, kept through a crash.
        sync_folder(&self.out).map_err(PathError::at(&self.out, "cannot sync"))?;
        Ok(())
    }
}

/// Whether `path` is a regular file of the output folder `out` that a
/// commit may remove: inside it, reached through real folders only (not a
/// symbolic link to a folder elsewhere), and not a link itself.
fn own_file(out: &Path, path: &Path) -> bool {
    let Some(rel) = relative_to(path, out) else {
        return false;
    };
    let mut at = out.to_owned();
    let parts: Vec<_> = rel.components().collect();
    let folders = parts[..parts.len().saturating_sub(1)].iter().all(|part| {
        at.push(part);
        std::fs::symlink_metadata(&at).is_ok_and(|m| m.is_dir())
    });
    folders && std::fs::symlink_metadata(path).is_ok_and(|m| m.is_file())
}

/// An error if `out` exists and is not a folder.
fn check_writable_dir(out: &Path) -> Result<()> {
    match std::fs::metadata(out) {
        Ok(m) if !m.is_dir() => Err(OutputError::NotAFolder {
            path: out.to_owned(),
            kind: if m.is_file() { "a file" } else { kind_of(&m) },
        }),
        _ => Ok(()),
    }
}

/// A number no other stage made by this process, or (almost surely) by
/// another process with the same id, has: the clock's nanoseconds and a
/// count.
fn unique_suffix() -> String {
    static COUNT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let count = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    format!("{nanos:x}-{count}")
}

/// Interrupted runs' stages in `out`: those whose process is gone (where
/// that can be told), or that have this process's id without being made by
/// it (an earlier process with the same id, as in a restarted container).
fn interrupted(out: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(out) else {
        return Vec::new();
    };
    let mut left: Vec<PathBuf> = entries
        .filter_map(|e| e.ok())
        .filter(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            match name.strip_prefix(STAGE_PREFIX) {
                Some(rest) => {
                    let pid = rest.split('-').next().unwrap_or(rest);
                    pid == std::process::id().to_string() || !Path::new("/proc").join(pid).exists()
                }
                None => false,
            }
        })
        .map(|e| e.path())
        .collect();
    left.sort();
    left
}

/// `path` relative to `base` when it lies inside it (compared as absolute
/// paths, lexically; a path through `..` counts as outside).
fn relative_to(path: &Path, base: &Path) -> Option<PathBuf> {
    let (p, b) = (
        std::path::absolute(path).ok()?,
        std::path::absolute(base).ok()?,
    );
    let rel = p.strip_prefix(&b).ok()?;
    let plain = rel
        .components()
        .all(|c| matches!(c, std::path::Component::Normal(_)));
    (plain && !rel.as_os_str().is_empty()).then(|| rel.to_owned())
}

/// The regular files under `dir/rel`, as paths relative to `dir`, sorted.
fn list_files(dir: &Path, rel: &Path, files: &mut Vec<PathBuf>) -> Result<()> {
    let here = dir.join(rel);
    let mut entries: Vec<_> = std::fs::read_dir(&here)
        .map_err(PathError::at(&here, "cannot read"))?
        .collect::<std::io::Result<_>>()
        .map_err(PathError::at(&here, "cannot read"))?;
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let path = rel.join(e.file_name());
        if e.file_type().is_ok_and(|t| t.is_dir()) {
            list_files(dir, &path, files)?;
        } else {
            files.push(path);
        }
    }
    Ok(())
}

fn read_manifest(path: &Path) -> BTreeSet<String> {
    std::fs::read(path)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or_default()
}

/// Removes the empty folders between `path` and `out`.
fn remove_empty_parents(path: &Path, out: &Path) {
    let mut dir = path.parent();
    while let Some(d) = dir {
        if d == out || std::fs::remove_dir(d).is_err() {
            break;
        }
        dir = d.parent();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fresh(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("affcore-output-{tag}-{}", unique_suffix()));
        std::fs::create_dir_all(&dir).expect("a folder");
        dir
    }

    #[test]
    fn two_runs_in_one_process_get_stages_of_their_own() {
        let out = fresh("stages");
        let a = Staging::begin(&out).expect("a");
        let b = Staging::begin(&out).expect("b");
        assert_ne!(a.dir(), b.dir());
        std::fs::write(a.dir().join("a.txt"), "a").expect("writes");
        std::fs::write(b.dir().join("b.txt"), "b").expect("writes");
        // The second commit keeps the first's file in place: they are
        // different runs' stages, not one.
        a.commit().expect("a commits");
        assert!(out.join("a.txt").exists());
        b.commit().expect("b commits");
        assert!(out.join("b.txt").exists());
        let _ = std::fs::remove_dir_all(&out);
    }

    #[test]
    fn an_atomic_write_leaves_no_temporary_file_and_the_mode_of_a_new_file() {
        use std::os::unix::fs::PermissionsExt as _;
        let dir = fresh("atomic");
        let path = dir.join("out.json");
        write_atomic(&path, b"one").expect("writes");
        write_atomic(&path, b"two").expect("writes again");
        assert_eq!(std::fs::read(&path).expect("reads"), b"two");
        let names: Vec<String> = std::fs::read_dir(&dir)
            .expect("lists")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["out.json"]);
        std::fs::File::create(dir.join("plain")).expect("creates");
        let mode = |p: &Path| std::fs::metadata(p).expect("metadata").permissions().mode() & 0o777;
        assert_eq!(mode(&path), mode(&dir.join("plain")));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn stale_files_are_not_removed_through_a_linked_folder() {
        let out = fresh("linked");
        let elsewhere = fresh("linked-target");
        std::fs::write(elsewhere.join("file.txt"), "not the run's").expect("writes");
        // An earlier run wrote sub/file.txt; sub is now a link elsewhere.
        let first = Staging::begin(&out).expect("begins");
        std::fs::create_dir(first.dir().join("sub")).expect("a folder");
        std::fs::write(first.dir().join("sub/file.txt"), "run").expect("writes");
        first.commit().expect("commits");
        std::fs::remove_dir_all(out.join("sub")).expect("removes");
        std::os::unix::fs::symlink(&elsewhere, out.join("sub")).expect("links");
        let second = Staging::begin(&out).expect("begins");
        std::fs::write(second.dir().join("other.txt"), "run").expect("writes");
        second.commit().expect("commits");
        assert_eq!(
            std::fs::read_to_string(elsewhere.join("file.txt")).expect("kept"),
            "not the run's"
        );
        let _ = std::fs::remove_dir_all(&out);
        let _ = std::fs::remove_dir_all(&elsewhere);
    }

    #[test]
    fn the_commit_removes_what_the_run_made_obsolete_and_nothing_else() {
        let out = fresh("obsolete");
        std::fs::write(out.join("progress.json"), "old").expect("writes");
        std::fs::write(out.join("kept.json"), "kept").expect("writes");
        let elsewhere = fresh("elsewhere").join("target.json");
        std::fs::write(&elsewhere, "outside").expect("writes");
        std::os::unix::fs::symlink(&elsewhere, out.join("link.json")).expect("links");
        let stage = Staging::begin(&out).expect("begins");
        std::fs::write(stage.dir().join("written.json"), "new").expect("writes");
        for name in ["progress.json", "written.json", "link.json"] {
            stage.remove_on_commit(&out.join(name));
        }
        stage.remove_on_commit(&elsewhere);
        // Left alone until the commit.
        assert!(out.join("progress.json").exists());
        stage.commit().expect("commits");
        assert!(!out.join("progress.json").exists());
        assert_eq!(
            std::fs::read_to_string(out.join("written.json")).expect("reads"),
            "new"
        );
        assert!(out.join("kept.json").exists());
        // A link is not followed, and nothing outside the folder goes.
        assert!(std::fs::symlink_metadata(out.join("link.json")).is_ok());
        assert_eq!(
            std::fs::read_to_string(&elsewhere).expect("reads"),
            "outside"
        );
        let _ = std::fs::remove_dir_all(&out);
    }
}
