//! Bounded reads of input files.
//!
//! Every file tdectl reads is named by the user, so it may be anything: a directory, a FIFO
//! that never ends, `/dev/zero`, a log of many gigabytes. A file is read only if it is a
//! regular file (after following symbolic links) no larger than the limit of its kind.

use std::fs::File;
use std::io::{self, Read};
use std::path::Path;

/// What a file is, with the largest size tdectl reads of it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Limit {
    /// A scenario file (TOML): 1 MiB.
    Scenario,
    /// A URDF: 32 MiB (meshes are never read).
    Urdf,
    /// A CSV reference trajectory: 512 MiB.
    Csv,
    /// A state file of `inspect` (JSON): 1 MiB.
    State,
    /// A run's `log.csv` read back by `compare`: 4 GiB.
    Log,
    /// Any other limit, bytes.
    Bytes(u64),
}

impl Limit {
    /// The limit in bytes.
    pub fn bytes(self) -> u64 {
        const MIB: u64 = 1 << 20;
        match self {
            Limit::Scenario | Limit::State => MIB,
            Limit::Urdf => 32 * MIB,
            Limit::Csv => 512 * MIB,
            Limit::Log => 4096 * MIB,
            Limit::Bytes(b) => b,
        }
    }
}

/// What a path is, in a message ("a directory", "a FIFO", …).
pub(crate) fn describe(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else if t.is_symlink() {
        "a symbolic link"
    } else {
        "a regular file"
    }
}

/// Read a regular file of at most `limit` bytes as UTF-8. Errors (`InvalidInput` for a file that
/// is not regular or too large) say what the path is and the limit; the caller adds the path.
pub fn read_to_string(path: &Path, limit: Limit) -> io::Result<String> {
    let max = limit.bytes();
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("not a regular file ({}); tdectl reads inputs only from regular files", describe(&meta)),
        ));
    }
    if meta.len() > max {
        return Err(too_large(meta.len(), max));
    }
    // The size may change between the check and the read: read at most one byte past the limit.
    let mut text = String::new();
    File::open(path)?.take(max + 1).read_to_string(&mut text)?;
    if text.len() as u64 > max {
        return Err(too_large(text.len() as u64, max));
    }
    Ok(text)
}

fn too_large(size: u64, max: u64) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidInput,
        format!("{size} bytes, larger than the {max} bytes tdectl reads of such a file"),
    )
}

/// Whether an I/O error is the input's fault (missing, not regular, too large, not UTF-8,
/// unreadable) rather than the machine's.
pub fn is_input_error(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::NotFound
            | io::ErrorKind::InvalidInput
            | io::ErrorKind::InvalidData
            | io::ErrorKind::PermissionDenied
            | io::ErrorKind::IsADirectory
    )
}
