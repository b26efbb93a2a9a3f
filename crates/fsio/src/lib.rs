//! Atomic file writes, the only way wallfollow writes a file: readers (and a crash at
//! any moment) see either the old file or the whole new one, never a part.
//!
//! A file is written to a temporary file in the same directory, named
//! `.<name>.tmp-<pid>-<n>` (`n` a counter of this process, so concurrent writers of
//! the same file, in threads or in processes, never share a temporary file), synced
//! to disk (`fsync`), renamed over the target, and then the directory is synced so
//! that the rename itself survives a power cut (where the platform allows opening a
//! directory; elsewhere that last step is skipped). A writer that fails or is dropped
//! before [`AtomicFile::commit`] removes its temporary file; one killed leaves it,
//! and [`remove_stale_temporaries`] cleans a directory up.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

use std::fs::{self, File};
use std::io::{self, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Marker between a file's name and the writer's id in a temporary name.
const TMP_MARK: &str = ".tmp-";

/// Writes `bytes` to `path` atomically (see the crate docs).
///
/// # Errors
/// Creating, writing, syncing or renaming the temporary file failed (it is removed),
/// or `path` has no file name.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)?;
    f.commit()
}

/// A file being written atomically: a [`Write`] into its temporary file, which
/// [`AtomicFile::commit`] moves into place. Dropped without a commit, it removes the
/// temporary file and leaves the target as it was.
#[derive(Debug)]
pub struct AtomicFile {
    file: Option<File>,
    tmp: PathBuf,
    path: PathBuf,
}

impl AtomicFile {
    /// Creates the temporary file for `path` (the directory must exist).
    ///
    /// # Errors
    /// `path` has no file name, or the temporary file cannot be created.
    pub fn create(path: &Path) -> io::Result<AtomicFile> {
        let tmp = temp_path(path)?;
        let file = File::create(&tmp)?;
        Ok(AtomicFile { file: Some(file), tmp, path: path.to_path_buf() })
    }

    /// The file this writer replaces.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Syncs the temporary file, renames it over the target and syncs the directory.
    ///
    /// # Errors
    /// Syncing or renaming failed; the temporary file is removed and the target is
    /// left as it was.
    pub fn commit(mut self) -> io::Result<()> {
        let file = self.file.take().expect("an uncommitted AtomicFile holds its file");
        file.sync_all()?;
        drop(file);
        fs::rename(&self.tmp, &self.path)?;
        sync_dir(parent(&self.path))
    }

    fn file(&mut self) -> &mut File {
        self.file.as_mut().expect("an uncommitted AtomicFile holds its file")
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file().write(buf)
    }
    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.file().write_all(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.file().flush()
    }
}

/// Seeking moves within the temporary file (writers of formats that patch a length
/// or an offset after the data, such as MCAP's chunk headers, need it).
impl Seek for AtomicFile {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.file().seek(pos)
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        // after a successful commit the temporary name no longer exists; after a
        // failed rename it still does
        drop(self.file.take());
        let _ = fs::remove_file(&self.tmp);
    }
}

/// Syncs a directory, so that renames and new files in it are durable. Platforms on
/// which a directory cannot be opened (Windows) skip it.
///
/// # Errors
/// The directory could be opened but not synced.
pub fn sync_dir(dir: &Path) -> io::Result<()> {
    match File::open(dir) {
        Ok(d) => match d.sync_all() {
            // some file systems refuse fsync on directories; the rename is done anyway
            Err(e) if e.kind() == io::ErrorKind::InvalidInput || e.kind() == io::ErrorKind::Unsupported => {
                Ok(())
            }
            r => r,
        },
        Err(_) => Ok(()),
    }
}

/// Whether `name` (a file name) is one of this crate's temporary files.
pub fn is_temporary(name: &str) -> bool {
    name.starts_with('.') && name.contains(TMP_MARK)
}

/// Removes the temporary files that killed writers left in `dir` (best effort).
/// Call it only when no other writer works in `dir`.
pub fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        if is_temporary(&e.file_name().to_string_lossy()) {
            let _ = fs::remove_file(e.path());
        }
    }
}

/// The directory of `path` (`.` for a bare file name).
fn parent(path: &Path) -> &Path {
    path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// A fresh temporary path next to `path`: `.<name>.tmp-<pid>-<n>`.
fn temp_path(path: &Path) -> io::Result<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let Some(name) = path.file_name() else {
        return Err(io::Error::new(io::ErrorKind::InvalidInput, "not a file name"));
    };
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = name.to_string_lossy();
    Ok(parent(path).join(format!(".{name}{TMP_MARK}{}-{n}", std::process::id())))
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Dir(PathBuf);

    impl Dir {
        fn new(tag: &str) -> Dir {
            let d = std::env::temp_dir().join(format!("wallfollow-fsio-{}-{tag}", std::process::id()));
            let _ = fs::remove_dir_all(&d);
            fs::create_dir_all(&d).unwrap();
            Dir(d)
        }
        fn names(&self) -> Vec<String> {
            let mut v: Vec<String> = fs::read_dir(&self.0)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into())
                .collect();
            v.sort();
            v
        }
    }

    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = fs::remove_dir_all(&self.0);
        }
    }

    #[test]
    fn writes_and_replaces_leaving_no_temporary() {
        let d = Dir::new("replace");
        let p = d.0.join("f.csv");
        write_atomic(&p, b"one\n").unwrap();
        write_atomic(&p, b"two\n").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two\n");
        assert_eq!(d.names(), ["f.csv"]);
    }

    #[test]
    fn an_uncommitted_writer_leaves_the_old_file() {
        let d = Dir::new("drop");
        let p = d.0.join("f.txt");
        write_atomic(&p, b"old").unwrap();
        {
            let mut f = AtomicFile::create(&p).unwrap();
            f.write_all(b"new, half").unwrap();
            assert_eq!(d.names().len(), 2, "the temporary file sits next to the target");
            assert!(d.names().iter().any(|n| is_temporary(n)));
        }
        assert_eq!(fs::read(&p).unwrap(), b"old");
        assert_eq!(d.names(), ["f.txt"]);
    }

    #[test]
    fn seeking_patches_the_temporary_file() {
        let d = Dir::new("seek");
        let p = d.0.join("f.bin");
        let mut f = AtomicFile::create(&p).unwrap();
        f.write_all(b"0000tail").unwrap();
        assert_eq!(f.seek(SeekFrom::Start(0)).unwrap(), 0);
        f.write_all(b"head").unwrap();
        assert_eq!(f.seek(SeekFrom::End(0)).unwrap(), 8);
        f.commit().unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"headtail");
    }

    #[test]
    fn concurrent_writers_use_distinct_temporaries() {
        let d = Dir::new("concurrent");
        let p = d.0.join("f");
        let mut a = AtomicFile::create(&p).unwrap();
        let mut b = AtomicFile::create(&p).unwrap();
        assert_ne!(a.tmp, b.tmp);
        a.write_all(b"a").unwrap();
        b.write_all(b"b").unwrap();
        a.commit().unwrap();
        b.commit().unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"b");
        assert_eq!(d.names(), ["f"]);
        std::thread::scope(|s| {
            for i in 0..8 {
                let p = &p;
                s.spawn(move || write_atomic(p, format!("{i}").as_bytes()).unwrap());
            }
        });
        assert_eq!(d.names(), ["f"]);
        assert_eq!(fs::read_to_string(&p).unwrap().len(), 1);
    }

    #[test]
    fn errors_leave_nothing_behind() {
        let d = Dir::new("errors");
        assert!(write_atomic(&d.0.join("no/such/dir/f"), b"x").is_err());
        assert!(write_atomic(Path::new("/"), b"x").is_err());
        // renaming onto a directory fails after the temporary file was written
        fs::create_dir(d.0.join("sub")).unwrap();
        fs::write(d.0.join("sub/x"), b"keep").unwrap();
        assert!(write_atomic(&d.0.join("sub"), b"x").is_err());
        assert_eq!(d.names(), ["sub"]);
    }

    #[test]
    fn stale_temporaries_are_removed_and_others_kept() {
        let d = Dir::new("stale");
        fs::write(d.0.join(".f.csv.tmp-1-1"), b"stale").unwrap();
        fs::write(d.0.join("f.csv"), b"keep").unwrap();
        fs::write(d.0.join(".hidden"), b"keep").unwrap();
        remove_stale_temporaries(&d.0);
        assert_eq!(d.names(), [".hidden", "f.csv"]);
        assert!(!is_temporary("f.tmp-1-1") && is_temporary(".f.tmp-1-1"));
    }
}
