//! `tdectl-files`: how tdectl touches the file system.
//!
//! - [`input`]: an input is read only if it is a regular file no larger than a stated limit
//!   (never `/dev/zero` or a FIFO read for ever);
//! - [`output`]: an output directory replaces only a previous tdectl output of the same kind,
//!   listed file by file in its marker; it is written beside its target and swapped in
//!   atomically, so an interrupted command leaves the previous output whole;
//! - [`temp`]: every temporary is registered, so a panic, an error or a signal removes it.

#![warn(missing_docs)]

pub mod input;
pub mod output;
pub mod temp;

pub use input::{read_to_string, Limit};
pub use output::{check_output_file, OutputDir, OutputError, MARKER};
