//! One sweep at a time per output directory: an advisory lock on `DIR/sweep.lock`.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::Path;

use super::{SweepError, io_err};

/// The lock file in a sweep's output directory. It stays after the sweep (holding
/// the pid of the last holder); only the lock on it, which the operating system
/// drops when the holder exits however it ends, says that a sweep is running.
pub const LOCK: &str = "sweep.lock";

/// An exclusive lock on a sweep directory, held until dropped.
#[derive(Debug)]
pub(crate) struct DirLock {
    _file: File,
}

impl DirLock {
    /// Takes the lock of `dir` (which must exist) without waiting, and records this
    /// process's id in the lock file.
    ///
    /// # Errors
    /// [`SweepError::OutDir`] (an input error) if another process holds it, naming
    /// that process's id when it recorded one; else I/O.
    pub(crate) fn acquire(dir: &Path) -> Result<DirLock, SweepError> {
        let path = dir.join(LOCK);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io_err(&path))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder = holder.trim();
                let who = if !holder.is_empty() && holder.bytes().all(|b| b.is_ascii_digit()) {
                    format!("another sweep or merge (pid {holder})")
                } else {
                    "another sweep or merge".to_owned()
                };
                return Err(SweepError::OutDir {
                    dir: dir.to_path_buf(),
                    message: format!(
                        "{who} is writing into this directory ({LOCK} is locked): wait for it to end, \
                         or use another --out"
                    ),
                });
            }
            Err(TryLockError::Error(e)) => return Err(io_err(&path)(e)),
        }
        file.set_len(0).map_err(io_err(&path))?;
        file.rewind().map_err(io_err(&path))?;
        writeln!(file, "{}", std::process::id()).map_err(io_err(&path))?;
        Ok(DirLock { _file: file })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_holder_is_refused_until_the_first_drops() {
        let d = std::env::temp_dir().join(format!("wallfollow-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let first = DirLock::acquire(&d).unwrap();
        // a second open file description conflicts even within one process
        let e = DirLock::acquire(&d).unwrap_err();
        let text = e.to_string();
        assert!(e.is_input(), "{text}");
        assert!(text.contains(&format!("pid {}", std::process::id())) && text.contains(LOCK), "{text}");
        drop(first);
        let again = DirLock::acquire(&d).unwrap();
        drop(again);
        let _ = std::fs::remove_dir_all(&d);
    }
}
