//! Every temporary file and directory tdectl creates is registered here while it exists, so
//! that an error or a panic (through [`TempPath`]'s `Drop`) and a signal (through
//! [`remove_on_signals`]) remove it. Swaps of outputs hold the registry's lock, so a signal
//! never lands between the two halves of one.

use std::io;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

static REGISTRY: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The registry, locked (a panic elsewhere does not make it unusable).
pub(crate) fn lock() -> MutexGuard<'static, Vec<PathBuf>> {
    REGISTRY.lock().unwrap_or_else(|e| e.into_inner())
}

/// Remove a file, or a directory with everything in it; a missing path is not an error.
pub(crate) fn remove(path: &Path) -> io::Result<()> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.is_dir() => std::fs::remove_dir_all(path),
        Ok(_) => std::fs::remove_file(path),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e),
    }
}

/// A temporary path: registered from creation, removed when dropped unless [`keep`](Self::keep)
/// was called (after it was renamed into place).
#[derive(Debug)]
pub struct TempPath(Option<PathBuf>);

impl TempPath {
    /// Register `path` (already created by the caller, or about to be).
    pub fn register(path: PathBuf) -> Self {
        lock().push(path.clone());
        Self(Some(path))
    }

    /// The path.
    pub fn path(&self) -> &Path {
        self.0.as_deref().unwrap_or(Path::new(""))
    }

    /// It was moved into place: forget it without removing anything.
    pub fn keep(mut self) {
        if let Some(p) = self.0.take() {
            lock().retain(|q| *q != p);
        }
    }
}

impl Drop for TempPath {
    fn drop(&mut self) {
        if let Some(p) = self.0.take() {
            let mut registry = lock();
            registry.retain(|q| *q != p);
            let _ = remove(&p);
        }
    }
}

/// Remove every registered temporary (a signal is ending the process).
pub fn remove_all() {
    let mut registry = lock();
    for p in registry.drain(..) {
        let _ = remove(&p);
    }
}

/// On SIGINT, SIGTERM, SIGHUP or SIGQUIT: remove every temporary, then exit with 128 + the signal's
/// number, as a shell reports a process the signal killed.
///
/// Call it first thing in `main`, before any thread starts: it blocks these signals in the calling
/// thread, every thread started later inherits the mask, and one thread of its own waits for them.
pub fn remove_on_signals() -> io::Result<()> {
    // SAFETY: sigset_t is plain data, initialised by sigemptyset before any other use; the calls
    // only read and write the set and this thread's mask.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        for s in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP, libc::SIGQUIT] {
            libc::sigaddset(&mut set, s);
        }
        let rc = libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
        if rc != 0 {
            return Err(io::Error::from_raw_os_error(rc));
        }
        let set = SigSet(set);
        std::thread::Builder::new().name("tdectl-signals".into()).spawn(move || {
            let set = set;
            let mut sig: libc::c_int = 0;
            loop {
                // SAFETY: `set` is the initialised set above; `sig` is a valid out-pointer.
                if libc::sigwait(&set.0, &mut sig) == 0 {
                    break;
                }
            }
            remove_all();
            std::process::exit(128 + sig);
        })?;
    }
    Ok(())
}

/// A signal set moved into the waiting thread.
struct SigSet(libc::sigset_t);
// SAFETY: a sigset_t is plain data with no thread affinity.
unsafe impl Send for SigSet {}
