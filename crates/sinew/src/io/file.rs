//! Reading and writing files safely: every loader reads through [`read_file`] and every writer
//! writes through [`write_atomic`].
//!
//! Reading: only regular files are read (after following links), so a link to `/dev/zero`, a
//! FIFO or a device is refused instead of read until memory runs out, and a file larger than a
//! limit ([`DEFAULT_MAX_FILE_SIZE`] unless the load options say otherwise) is refused. At most
//! `limit + 1` bytes are ever read, so a file that grows while it is read stays bounded.
//!
//! Writing: [`check_destination`] says whether a path may be written (it does not exist, or
//! `overwrite` is set and it is a regular file, in a folder that exists); nothing is opened. [`write_atomic`] writes to a new temporary file in the destination's folder, flushes
//! it to disk and only then renames it over the destination, so a failed write leaves the
//! destination as it was and removes the temporary file. An existing destination that is not a
//! regular file (a folder, a device, a FIFO, a socket, a symbolic link) is never replaced nor
//! written through.

use std::fs::{File, Metadata, OpenOptions};
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};

/// The default largest file a loader reads: 256 MB (256 000 000 bytes).
pub const DEFAULT_MAX_FILE_SIZE: u64 = 256_000_000;

/// Why a file could not be read or written. Every message names the file.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FileError {
    /// The system refused to open, read, write or rename.
    #[error("'{}': {message}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was done and the system's message.
        message: String,
    },
    /// The path exists but is not a regular file (a folder, a device, a FIFO, a socket).
    #[error("'{}' is {kind}, not a regular file", .path.display())]
    NotRegular {
        /// The file.
        path: PathBuf,
        /// What it is, with an article: `a folder`, `a character device`, ...
        kind: String,
    },
    /// The file is larger than the limit.
    #[error(
        "'{}' is larger than the file size limit of {}",
        .path.display(), fmt_size(*.limit)
    )]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The limit [bytes].
        limit: u64,
    },
    /// The destination exists and overwriting was not asked for.
    #[error("'{}' already exists", .path.display())]
    Exists {
        /// The file.
        path: PathBuf,
    },
    /// The folder the destination would go into does not exist (folders are not created).
    #[error("the folder '{}' of '{}' does not exist", .folder.display(), .path.display())]
    MissingFolder {
        /// The file.
        path: PathBuf,
        /// Its folder.
        folder: PathBuf,
    },
}

/// `256 MB`, `1.5 MB`, `100 bytes`: sizes in the decimal megabytes the limits are given in.
pub fn fmt_size(bytes: u64) -> String {
    if bytes < 1_000_000 {
        format!("{bytes} bytes")
    } else {
        let mb = bytes as f64 / 1e6;
        if bytes.is_multiple_of(1_000_000) {
            format!("{mb:.0} MB")
        } else {
            format!("{mb} MB")
        }
    }
}

/// What a non-regular file is, with an article.
fn kind_of(meta: &Metadata) -> String {
    let t = meta.file_type();
    if t.is_dir() {
        return "a folder".into();
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_char_device() {
            return "a character device".into();
        }
        if t.is_block_device() {
            return "a block device".into();
        }
        if t.is_fifo() {
            return "a FIFO (named pipe)".into();
        }
        if t.is_socket() {
            return "a socket".into();
        }
    }
    "not a regular file".into()
}

fn io_error(path: &Path, what: &str, e: io::Error) -> FileError {
    FileError::Io {
        path: path.to_path_buf(),
        message: format!("{what}: {e}"),
    }
}

/// A reading error: the system's message as it is.
fn read_error(path: &Path, e: io::Error) -> FileError {
    FileError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Reads the whole regular file at `path` (links followed), refusing anything else and files of
/// more than `max_bytes` bytes. At most `max_bytes + 1` bytes are read.
pub fn read_file(path: &Path, max_bytes: u64) -> Result<Vec<u8>, FileError> {
    // Look before opening: opening a FIFO blocks until a writer comes.
    let meta = std::fs::metadata(path).map_err(|e| read_error(path, e))?;
    if !meta.is_file() {
        return Err(FileError::NotRegular {
            path: path.to_path_buf(),
            kind: kind_of(&meta),
        });
    }
    let too_large = || FileError::TooLarge {
        path: path.to_path_buf(),
        limit: max_bytes,
    };
    if meta.len() > max_bytes {
        return Err(too_large());
    }
    let file = File::open(path).map_err(|e| read_error(path, e))?;
    // The path may have been swapped between the look and the open: check what was opened.
    let meta = file.metadata().map_err(|e| read_error(path, e))?;
    if !meta.is_file() {
        return Err(FileError::NotRegular {
            path: path.to_path_buf(),
            kind: kind_of(&meta),
        });
    }
    let mut bytes = Vec::with_capacity(meta.len().min(max_bytes) as usize);
    file.take(max_bytes.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| read_error(path, e))?;
    if bytes.len() as u64 > max_bytes {
        return Err(too_large());
    }
    Ok(bytes)
}

/// [`read_file`] as text: invalid UTF-8 sequences become U+FFFD.
pub fn read_text(path: &Path, max_bytes: u64) -> Result<String, FileError> {
    let bytes = read_file(path, max_bytes)?;
    Ok(match String::from_utf8(bytes) {
        Ok(s) => s,
        Err(e) => String::from_utf8_lossy(e.as_bytes()).into_owned(),
    })
}

/// The folder a file path goes into (`.` for a bare name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Says whether `path` may be written by [`write_atomic`], without opening anything: its folder
/// must exist, and the path must not exist unless `overwrite` is set, and then be a regular file:
/// never a folder, device, FIFO, socket or symbolic link (whatever it points to).
pub fn check_destination(path: &Path, overwrite: bool) -> Result<(), FileError> {
    if path.as_os_str().is_empty() {
        return Err(FileError::Io {
            path: path.to_path_buf(),
            message: "the file name is empty".into(),
        });
    }
    match std::fs::symlink_metadata(path) {
        Ok(meta) => {
            if meta.file_type().is_symlink() {
                // Neither written through (it may lead to a system file) nor replaced.
                return Err(FileError::NotRegular {
                    path: path.to_path_buf(),
                    kind: "a symbolic link".into(),
                });
            }
            if !meta.is_file() {
                return Err(FileError::NotRegular {
                    path: path.to_path_buf(),
                    kind: kind_of(&meta),
                });
            }
            if !overwrite {
                return Err(FileError::Exists {
                    path: path.to_path_buf(),
                });
            }
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => {}
        Err(e) => return Err(io_error(path, "cannot look at the file", e)),
    }
    let folder = folder_of(path);
    match std::fs::metadata(folder) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(m) => Err(FileError::NotRegular {
            path: folder.to_path_buf(),
            kind: format!("{} (the folder of '{}')", kind_of(&m), path.display()).replacen(
                "not a regular file",
                "not a folder",
                1,
            ),
        }),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Err(FileError::MissingFolder {
            path: path.to_path_buf(),
            folder: folder.to_path_buf(),
        }),
        Err(e) => Err(io_error(folder, "cannot look at the folder", e)),
    }
}

/// Checks that a file can be created in the folder of `path` (by creating and removing an empty
/// temporary file there), after [`check_destination`]. For a check before long work, so that a
/// read-only folder is found before the work rather than after it.
pub fn probe_destination(path: &Path, overwrite: bool) -> Result<(), FileError> {
    check_destination(path, overwrite)?;
    let (tmp, file) = create_temp(path)?;
    drop(file);
    let _ = std::fs::remove_file(&tmp);
    Ok(())
}

/// Creates a new temporary file next to `path` (same folder, so the rename stays on one file
/// system): `.NAME.tmp-PID-N`.
fn create_temp(path: &Path) -> Result<(PathBuf, File), FileError> {
    let folder = folder_of(path);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let mut last = None;
    for k in 0..100u32 {
        let tmp = folder.join(format!(".{name}.tmp-{}-{k}", std::process::id()));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(io_error(path, "cannot create a file in its folder", e)),
        }
    }
    Err(io_error(
        path,
        "cannot find a free temporary file name in its folder",
        last.unwrap_or_else(|| io::Error::other("every name taken")),
    ))
}

/// Writes a file atomically: checks `path` as [`check_destination`] does, calls `write` on a new
/// temporary file in the same folder, flushes it to disk and renames it to `path` (without
/// `overwrite`, it is linked into place only if `path` still does not exist). On any failure the
/// temporary file is removed and `path` is as it was. A replaced file keeps its permissions.
pub fn write_atomic(
    path: &Path,
    overwrite: bool,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<(), FileError> {
    check_destination(path, overwrite)?;
    let (tmp, file) = create_temp(path)?;
    let result = (|| {
        let mut w = io::BufWriter::new(file);
        write(&mut w).map_err(|e| io_error(path, "cannot write", e))?;
        let file = w
            .into_inner()
            .map_err(|e| io_error(path, "cannot write", e.into_error()))?;
        file.sync_all()
            .map_err(|e| io_error(path, "cannot write", e))?;
        drop(file);
        place(&tmp, path, overwrite)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Moves the finished temporary file `tmp` to `path`.
fn place(tmp: &Path, path: &Path, overwrite: bool) -> Result<(), FileError> {
    if overwrite {
        // Checked again just before the rename (the path may have changed during the write).
        check_destination(path, true)?;
        if let Ok(meta) = std::fs::metadata(path) {
            let _ = std::fs::set_permissions(tmp, meta.permissions());
        }
        std::fs::rename(tmp, path).map_err(|e| io_error(path, "cannot replace", e))?;
    } else {
        // A hard link fails when the name exists, so nothing created meanwhile is replaced.
        match std::fs::hard_link(tmp, path) {
            Ok(()) => {
                let _ = std::fs::remove_file(tmp);
            }
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {
                return Err(FileError::Exists {
                    path: path.to_path_buf(),
                });
            }
            Err(_) => {
                // A file system without hard links.
                check_destination(path, false)?;
                std::fs::rename(tmp, path).map_err(|e| io_error(path, "cannot create", e))?;
            }
        }
    }
    sync_folder(folder_of(path));
    Ok(())
}

/// Flushes a folder's entries to disk, where the system allows it (best effort).
fn sync_folder(folder: &Path) {
    #[cfg(unix)]
    if let Ok(d) = File::open(folder) {
        let _ = d.sync_all();
    }
    #[cfg(not(unix))]
    let _ = folder;
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("sinew-file-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_write_that_fails_midway_leaves_the_destination_and_no_temporary_file() {
        let dir = scratch("fail");
        let dest = dir.join("keep.txt");
        std::fs::write(&dest, "the original").unwrap();
        let err = write_atomic(&dest, true, |w| {
            w.write_all(b"half of the new")?;
            Err(io::Error::other("disk full"))
        })
        .unwrap_err();
        assert!(err.to_string().contains("disk full"), "{err}");
        assert_eq!(std::fs::read_to_string(&dest).unwrap(), "the original");
        assert_eq!(names(&dir), ["keep.txt"]);
        // A write that completes replaces it, and keeps no temporary file either.
        write_atomic(&dest, true, |w| w.write_all(b"new")).unwrap();
        assert_eq!(std::fs::read_to_string(&dest).unwrap(), "new");
        assert_eq!(names(&dir), ["keep.txt"]);
        // Without overwrite, an existing file is refused before anything is created.
        let err = write_atomic(&dest, false, |w| w.write_all(b"x")).unwrap_err();
        assert!(matches!(err, FileError::Exists { .. }), "{err:?}");
        assert_eq!(names(&dir), ["keep.txt"]);
    }

    #[test]
    fn destinations_that_are_not_regular_files_are_never_replaced() {
        let dir = scratch("special");
        let link = dir.join("link");
        std::os::unix::fs::symlink("/dev/null", &link).unwrap();
        let sub = dir.join("sub");
        std::fs::create_dir(&sub).unwrap();
        for p in [&link, &sub] {
            let err = write_atomic(p, true, |w| w.write_all(b"x")).unwrap_err();
            assert!(matches!(err, FileError::NotRegular { .. }), "{err:?}");
        }
        assert!(std::fs::symlink_metadata(&link).unwrap().is_symlink());
        assert!(sub.is_dir());
        let err = check_destination(&dir.join("no/file"), true).unwrap_err();
        assert!(matches!(err, FileError::MissingFolder { .. }), "{err:?}");
    }

    #[test]
    fn reads_are_bounded_and_only_of_regular_files() {
        let dir = scratch("read");
        let f = dir.join("ten");
        std::fs::write(&f, b"0123456789").unwrap();
        assert_eq!(read_file(&f, 10).unwrap(), b"0123456789");
        let err = read_file(&f, 9).unwrap_err();
        assert_eq!(
            err,
            FileError::TooLarge {
                path: f.clone(),
                limit: 9
            }
        );
        assert!(err.to_string().contains("9 bytes"), "{err}");
        let zero = dir.join("zero");
        std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
        let err = read_file(&zero, 1 << 20).unwrap_err();
        assert!(matches!(err, FileError::NotRegular { .. }), "{err:?}");
        assert!(matches!(
            read_file(&dir, 100).unwrap_err(),
            FileError::NotRegular { .. }
        ));
        assert_eq!(fmt_size(256_000_000), "256 MB");
    }
}
