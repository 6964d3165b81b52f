//! Output directories and files that never destroy what tdectl did not write.
//!
//! An output directory is written into a fresh sibling (`.<name>.tdectl-tmp-<pid>-<n>`) and
//! swapped in only when complete, with `renameat2(RENAME_EXCHANGE)` where the file system has
//! it (else: the old one moved aside, the new one renamed in, the old one deleted). Every
//! output carries a marker, [`MARKER`], that names the command that wrote it and lists every
//! file and folder it wrote. An existing target is replaced only if
//! - it is an empty directory, or a directory whose marker names the same kind of output and
//!   lists every entry it holds (a file a user added to an old output keeps it from being
//!   replaced);
//! - and it is not `/`, the home directory, the current directory or an ancestor of either, nor
//!   a directory that holds a file the command reads.
//!
//! A file, a symbolic link, or a folder without the marker is refused (see [`OutputError`]).
//! Temporaries are registered ([`crate::temp`]): an error, a panic or a signal removes them, and a
//! temporary left by a killed process (`kill -9`) is removed by the next command writing beside it.

use crate::input::{self, Limit};
use crate::temp::{self, TempPath};
use std::fmt;
use std::io;
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The marker file in every output directory.
pub const MARKER: &str = ".tdectl-output";

/// The marker's first line (and its format version).
const MARKER_HEADER: &str = "tdectl-output 1";

/// Why an output could not be written.
#[derive(Debug)]
pub enum OutputError {
    /// The target is protected, or is something tdectl did not write; nothing was changed.
    Refused {
        /// The target as given.
        path: PathBuf,
        /// What it is.
        reason: String,
        /// What to do.
        hint: &'static str,
    },
    /// The file system failed.
    Io {
        /// The path that failed.
        path: PathBuf,
        /// The error.
        source: io::Error,
        /// The target could not be created at all (the user's path is unwritable), as opposed to
        /// a failure while writing (a full disk).
        at_start: bool,
    },
}

impl OutputError {
    /// The path refused or failing.
    pub fn path(&self) -> &Path {
        match self {
            OutputError::Refused { path, .. } | OutputError::Io { path, .. } => path,
        }
    }

    /// Whether the user's choice of target caused it (exit code 2) rather than the machine.
    pub fn is_bad_input(&self) -> bool {
        match self {
            OutputError::Refused { .. } => true,
            OutputError::Io { at_start, .. } => *at_start,
        }
    }
}

impl fmt::Display for OutputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OutputError::Refused { path, reason, hint } => {
                write!(f, "{}: refused, {reason}; nothing was written ({hint})", path.display())
            }
            OutputError::Io { path, source, at_start: true } => {
                write!(f, "{}: cannot write an output there: {source}", path.display())
            }
            OutputError::Io { path, source, .. } => write!(f, "{}: {source}", path.display()),
        }
    }
}

impl std::error::Error for OutputError {}

const HINT_NEW: &str = "give a path that does not exist yet, or a previous output of the same command";
const HINT_MOVE: &str = "move your files out of it or give another path";

fn refused(path: &Path, reason: impl Into<String>, hint: &'static str) -> OutputError {
    OutputError::Refused { path: path.to_path_buf(), reason: reason.into(), hint }
}

fn io_err(path: &Path, at_start: bool) -> impl FnOnce(io::Error) -> OutputError + '_ {
    move |source| OutputError::Io { path: path.to_path_buf(), source, at_start }
}

/// `path` made absolute without following a final symbolic link: the longest existing prefix
/// canonicalised, the rest appended with `.` and `..` resolved lexically.
pub fn absolute(path: &Path) -> io::Result<PathBuf> {
    let joined = if path.is_absolute() { path.to_path_buf() } else { std::env::current_dir()?.join(path) };
    let mut lexical = PathBuf::new();
    for c in joined.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                // `a/link/..` is not `a` when `link` is a symbolic link: resolve what exists.
                lexical = match lexical.canonicalize() {
                    Ok(p) => p,
                    Err(_) => lexical,
                };
                lexical.pop();
            }
            other => lexical.push(other.as_os_str()),
        }
    }
    // Canonicalise the longest existing ancestor (the target itself is checked for links apart).
    let mut existing = lexical.clone();
    let mut rest = Vec::new();
    while std::fs::symlink_metadata(&existing).is_err() || existing == lexical {
        match (existing.file_name().map(|n| n.to_os_string()), existing.parent()) {
            (Some(name), Some(parent)) => {
                rest.push(name);
                existing = parent.to_path_buf();
            }
            _ => break,
        }
    }
    let mut out = existing.canonicalize().unwrap_or(existing);
    for name in rest.into_iter().rev() {
        out.push(name);
    }
    Ok(out)
}

/// What is at a checked target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Existing {
    Nothing,
    /// An empty directory, or a previous output of the same kind.
    Replaceable,
}

/// Refuse protected directories: `/`, the current and home directories and their ancestors, and
/// any directory that holds an input.
fn check_protected(given: &Path, abs: &Path, inputs: &[PathBuf]) -> Result<(), OutputError> {
    if abs.parent().is_none() {
        return Err(refused(given, "it is the root directory", HINT_NEW));
    }
    if let Ok(cwd) = std::env::current_dir().and_then(|c| c.canonicalize()) {
        if cwd.starts_with(abs) {
            return Err(refused(given, "it is the current directory or one of its ancestors", HINT_NEW));
        }
    }
    if let Some(home) = std::env::var_os("HOME").map(PathBuf::from).and_then(|h| h.canonicalize().ok()) {
        if home.starts_with(abs) {
            return Err(refused(given, "it is the home directory or one of its ancestors", HINT_NEW));
        }
    }
    for i in inputs {
        let i_abs = i.canonicalize().or_else(|_| absolute(i)).unwrap_or_else(|_| i.clone());
        if i_abs.starts_with(abs) {
            return Err(refused(
                given,
                format!("it holds {}, which this command reads", i.display()),
                HINT_NEW,
            ));
        }
    }
    Ok(())
}

/// Every entry below `root` as (relative path, is a directory), sorted; `None` for an entry
/// whose name is not UTF-8 or that is neither a file nor a directory (tdectl writes neither).
fn walk(root: &Path) -> io::Result<Vec<Result<(String, bool), PathBuf>>> {
    let mut out = Vec::new();
    let mut stack = vec![PathBuf::new()];
    while let Some(rel) = stack.pop() {
        for entry in std::fs::read_dir(root.join(&rel))? {
            let entry = entry?;
            let rel_path = rel.join(entry.file_name());
            let t = entry.file_type()?;
            match rel_path.to_str() {
                Some(s) if t.is_dir() => {
                    out.push(Ok((s.to_string(), true)));
                    stack.push(rel_path);
                }
                Some(s) if t.is_file() => out.push(Ok((s.to_string(), false))),
                _ => out.push(Err(rel_path)),
            }
        }
    }
    out.sort_by_key(|e| match e {
        Ok((p, _)) => p.clone(),
        Err(p) => p.display().to_string(),
    });
    Ok(out)
}

/// A parsed marker.
struct Marker {
    kind: String,
    complete: bool,
    entries: Vec<(String, bool)>,
}

fn read_marker(dir: &Path) -> Option<Marker> {
    let path = dir.join(MARKER);
    if !std::fs::symlink_metadata(&path).ok()?.is_file() {
        return None;
    }
    let text = input::read_to_string(&path, Limit::Bytes(64 << 20)).ok()?;
    let mut lines = text.lines();
    if lines.next()? != MARKER_HEADER {
        return None;
    }
    let mut m = Marker { kind: String::new(), complete: false, entries: Vec::new() };
    for line in lines {
        match line.split_once(' ') {
            Some(("kind", k)) => m.kind = k.to_string(),
            Some(("state", s)) => m.complete = s == "complete",
            Some(("file", f)) => m.entries.push((f.to_string(), false)),
            Some(("dir", d)) => m.entries.push((d.to_string(), true)),
            _ => {}
        }
    }
    Some(m)
}

fn marker_text(kind: &str, complete: bool, entries: &[(String, bool)]) -> String {
    let mut s = format!(
        "{MARKER_HEADER}\nkind {kind}\nversion {}\nstate {}\n",
        env!("CARGO_PKG_VERSION"),
        if complete { "complete" } else { "partial" }
    );
    for (p, is_dir) in entries {
        s += &format!("{} {p}\n", if *is_dir { "dir" } else { "file" });
    }
    s
}

/// Check that `target` may receive an output of `kind`: it does not exist, or it is an empty
/// directory or a complete previous output of the same kind holding nothing else; and it is not
/// protected. `inputs` are the files the command reads.
pub fn check_output_dir(target: &Path, kind: &str, inputs: &[PathBuf]) -> Result<(), OutputError> {
    check_dir(target, kind, inputs).map(|_| ())
}

fn check_dir(target: &Path, kind: &str, inputs: &[PathBuf]) -> Result<Existing, OutputError> {
    let meta = match std::fs::symlink_metadata(target) {
        Ok(m) => Some(m),
        Err(e) if e.kind() == io::ErrorKind::NotFound => None,
        Err(e) => return Err(io_err(target, true)(e)),
    };
    if let Some(m) = &meta {
        if !m.is_dir() {
            return Err(refused(
                target,
                format!(
                    "it is {} (tdectl writes an output directory only in place of its own)",
                    input::describe(m)
                ),
                HINT_NEW,
            ));
        }
    }
    let abs = absolute(target).map_err(io_err(target, true))?;
    check_protected(target, &abs, inputs)?;
    if meta.is_none() {
        return Ok(Existing::Nothing);
    }
    let entries = walk(target).map_err(io_err(target, true))?;
    if entries.is_empty() {
        return Ok(Existing::Replaceable);
    }
    let Some(marker) = read_marker(target) else {
        return Err(refused(
            target,
            format!("it is a folder tdectl did not write (it has no {MARKER} marker)"),
            HINT_NEW,
        ));
    };
    if !marker.complete || marker.kind != kind {
        return Err(refused(
            target,
            format!(
                "it holds a{} tdectl `{}` output, not a `{kind}` output",
                if marker.complete { "" } else { "n unfinished" },
                marker.kind
            ),
            HINT_NEW,
        ));
    }
    if let Some(p) = foreign_entry(&entries, &marker) {
        return Err(refused(
            target,
            format!("it holds {}, which tdectl did not write", target.join(p).display()),
            HINT_MOVE,
        ));
    }
    Ok(Existing::Replaceable)
}

/// The first of a directory's `entries` ([`walk`]) that its marker does not list, if any.
fn foreign_entry(entries: &[Result<(String, bool), PathBuf>], marker: &Marker) -> Option<PathBuf> {
    entries.iter().find_map(|e| match e {
        Ok((p, _)) if p == MARKER => None,
        Ok(entry) if marker.entries.contains(entry) => None,
        Ok((p, _)) => Some(PathBuf::from(p)),
        Err(p) => Some(p.clone()),
    })
}

/// Whether process `pid` is alive (a temporary of a live process is never touched).
fn alive(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else { return true };
    // SAFETY: kill with signal 0 only checks that the process exists and may be signalled.
    let rc = unsafe { libc::kill(pid, 0) };
    rc == 0 || io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

/// Remove temporaries of `name` in `parent` left by processes that no longer exist (`kill -9`,
/// a power cut): a directory named by [`temp_name`] with a dead pid and a marker — `partial` (a
/// temporary being written, whose marker [`OutputDir::create`] wrote first) or complete and listing
/// every entry it holds (a previous output moved aside) — so certainly tdectl's.
fn remove_stale(parent: &Path, name: &str) {
    let prefix = format!(".{name}.tdectl-");
    let Ok(dir) = std::fs::read_dir(parent) else { return };
    for entry in dir.flatten() {
        let file_name = entry.file_name();
        let Some(rest) = file_name.to_str().and_then(|f| f.strip_prefix(&prefix)) else { continue };
        let pid = rest
            .strip_prefix("tmp-")
            .or_else(|| rest.strip_prefix("old-"))
            .and_then(|r| r.split('-').next())
            .and_then(|p| p.parse::<u32>().ok());
        let path = entry.path();
        let is_dir = entry.file_type().is_ok_and(|t| t.is_dir());
        if !pid.is_some_and(|p| is_dir && !alive(p)) {
            continue;
        }
        let ours = read_marker(&path).is_some_and(|m| {
            !m.complete || walk(&path).is_ok_and(|entries| foreign_entry(&entries, &m).is_none())
        });
        if ours {
            let _ = std::fs::remove_dir_all(&path);
        }
    }
}

fn temp_name(name: &str, what: &str) -> String {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    format!(".{name}.tdectl-{what}-{}-{}", std::process::id(), COUNTER.fetch_add(1, Ordering::Relaxed))
}

/// An output directory being written: write into [`path`](Self::path), then
/// [`commit`](Self::commit). Dropped without a commit (an error, a panic), it leaves the target
/// as it was and removes its temporary.
#[derive(Debug)]
pub struct OutputDir {
    target: PathBuf,
    target_abs: PathBuf,
    kind: String,
    inputs: Vec<PathBuf>,
    tmp: TempPath,
}

impl OutputDir {
    /// Check `target` ([`check_output_dir`]) and create the temporary beside it (and the
    /// target's missing parents).
    pub fn create(target: &Path, kind: &str, inputs: &[PathBuf]) -> Result<Self, OutputError> {
        check_dir(target, kind, inputs)?;
        let abs = absolute(target).map_err(io_err(target, true))?;
        let (Some(parent), Some(name)) = (abs.parent(), abs.file_name().and_then(|n| n.to_str())) else {
            return Err(refused(target, "it names no directory", HINT_NEW));
        };
        std::fs::create_dir_all(parent).map_err(io_err(parent, true))?;
        remove_stale(parent, name);
        let tmp_path = parent.join(temp_name(name, "tmp"));
        std::fs::create_dir(&tmp_path).map_err(io_err(parent, true))?;
        let tmp = TempPath::register(tmp_path);
        std::fs::write(tmp.path().join(MARKER), marker_text(kind, false, &[]))
            .map_err(io_err(tmp.path(), true))?;
        Ok(Self {
            target: target.to_path_buf(),
            target_abs: abs.clone(),
            kind: kind.to_string(),
            inputs: inputs.to_vec(),
            tmp,
        })
    }

    /// Where to write (the temporary directory).
    pub fn path(&self) -> &Path {
        self.tmp.path()
    }

    /// The target, as given.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// The target as an absolute path (its parent canonicalised).
    pub fn target_absolute(&self) -> &Path {
        &self.target_abs
    }

    /// `p` (inside [`path`](Self::path)) as it will be named after the commit.
    pub fn final_path(&self, p: &Path) -> PathBuf {
        p.strip_prefix(self.tmp.path()).map_or_else(|_| p.to_path_buf(), |rel| self.target.join(rel))
    }

    /// Write the marker listing everything written, and swap the output into place. The target is
    /// checked again (a user may have put a file into it meanwhile).
    pub fn commit(self) -> Result<(), OutputError> {
        let Self { target, kind, inputs, tmp, .. } = self;
        let entries: Vec<(String, bool)> = walk(tmp.path())
            .map_err(io_err(tmp.path(), false))?
            .into_iter()
            .filter_map(Result::ok)
            .filter(|(p, _)| p != MARKER)
            .collect();
        let marker = tmp.path().join(MARKER);
        std::fs::write(&marker, marker_text(&kind, true, &entries)).map_err(io_err(&marker, false))?;
        let existing = check_dir(&target, &kind, &inputs)?;
        let abs = absolute(&target).map_err(io_err(&target, false))?;
        let mut registry = temp::lock();
        if existing == Existing::Nothing {
            std::fs::rename(tmp.path(), &abs).map_err(io_err(&target, false))?;
            registry.retain(|p| p != tmp.path());
            drop(registry);
            tmp.keep();
            return Ok(());
        }
        match exchange(tmp.path(), &abs) {
            // The temporary's name now holds the old output: dropping it removes it.
            Ok(()) => {
                drop(registry);
                drop(tmp);
                Ok(())
            }
            Err(e) if exchange_unsupported(&e) => {
                let parent = abs.parent().unwrap_or(Path::new("/"));
                let name = abs.file_name().and_then(|n| n.to_str()).unwrap_or("out");
                let aside_path = parent.join(temp_name(name, "old"));
                std::fs::rename(&abs, &aside_path).map_err(io_err(&target, false))?;
                registry.push(aside_path.clone());
                if let Err(e) = std::fs::rename(tmp.path(), &abs) {
                    let _ = std::fs::rename(&aside_path, &abs);
                    registry.retain(|p| *p != aside_path);
                    return Err(io_err(&target, false)(e));
                }
                registry.retain(|p| p != tmp.path());
                drop(registry);
                tmp.keep();
                let _ = temp::remove(&aside_path);
                temp::lock().retain(|p| *p != aside_path);
                Ok(())
            }
            Err(e) => Err(io_err(&target, false)(e)),
        }
    }
}

/// Exchange two paths atomically (`renameat2(RENAME_EXCHANGE)`).
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> io::Result<()> {
    use std::os::unix::ffi::OsStrExt;
    let c = |p: &Path| {
        std::ffi::CString::new(p.as_os_str().as_bytes())
            .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "a path with a NUL byte"))
    };
    let (a, b) = (c(a)?, c(b)?);
    // SAFETY: both are valid NUL-terminated paths; AT_FDCWD resolves them as given.
    let rc = unsafe {
        libc::syscall(
            libc::SYS_renameat2,
            libc::AT_FDCWD,
            a.as_ptr(),
            libc::AT_FDCWD,
            b.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(_a: &Path, _b: &Path) -> io::Result<()> {
    Err(io::Error::from(io::ErrorKind::Unsupported))
}

/// The file system or kernel has no atomic exchange: fall back to move aside, rename, delete.
fn exchange_unsupported(e: &io::Error) -> bool {
    e.kind() == io::ErrorKind::Unsupported
        || matches!(e.raw_os_error(), Some(libc::EINVAL) | Some(libc::ENOSYS) | Some(libc::EOPNOTSUPP))
}

/// Check that a single output file (a figure, a QP dump) may be written at `path`: it does not
/// exist, or it is a regular file whose first 4 KiB `is_ours` recognises as tdectl's, and it is
/// none of `inputs`. Write it with an atomic write beside it afterwards.
pub fn check_output_file(
    path: &Path,
    is_ours: fn(&[u8]) -> bool,
    inputs: &[PathBuf],
) -> Result<(), OutputError> {
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(io_err(path, true)(e)),
    };
    if !meta.is_file() {
        return Err(refused(path, format!("it is {}", input::describe(&meta)), HINT_NEW));
    }
    let canonical = path.canonicalize().map_err(io_err(path, true))?;
    if inputs.iter().any(|i| i.canonicalize().is_ok_and(|c| c == canonical)) {
        return Err(refused(path, "this command reads it", HINT_NEW));
    }
    let mut head = Vec::with_capacity(4096);
    {
        use std::io::Read;
        std::fs::File::open(path)
            .and_then(|f| f.take(4096).read_to_end(&mut head))
            .map_err(io_err(path, true))?;
    }
    if !is_ours(&head) {
        return Err(refused(path, "it is a file tdectl did not write", HINT_NEW));
    }
    Ok(())
}
