//! Printing that never panics: a closed stdout or stderr (`tdectl sweep … | head -1`) ends what
//! is printed, not the command, which still writes its outputs and exits with its own code.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

static STDOUT_CLOSED: AtomicBool = AtomicBool::new(false);
static STDERR_CLOSED: AtomicBool = AtomicBool::new(false);

fn write(closed: &AtomicBool, w: &mut dyn Write, text: &str) {
    if closed.load(Ordering::Relaxed) {
        return;
    }
    if w.write_all(text.as_bytes()).and_then(|()| w.flush()).is_err() {
        closed.store(true, Ordering::Relaxed);
    }
}

/// Write to stdout; after the first failure (a closed pipe) nothing more is written.
pub fn out(text: &str) {
    write(&STDOUT_CLOSED, &mut std::io::stdout().lock(), text);
}

/// Write to stderr, likewise.
pub fn err(text: &str) {
    write(&STDERR_CLOSED, &mut std::io::stderr().lock(), text);
}

/// `println!` to [`out`].
#[macro_export]
macro_rules! outln {
    () => { $crate::term::out("\n") };
    ($($t:tt)*) => { $crate::term::out(&format!("{}\n", format_args!($($t)*))) };
}

/// `print!` to [`out`].
#[macro_export]
macro_rules! out {
    ($($t:tt)*) => { $crate::term::out(&format!($($t)*)) };
}

/// `eprintln!` to [`err`].
#[macro_export]
macro_rules! errln {
    ($($t:tt)*) => { $crate::term::err(&format!("{}\n", format_args!($($t)*))) };
}
