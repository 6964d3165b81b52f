//! Shared by the CLI test modules: the repository root, running the binary, and the bad-input
//! check (exit 2, a message naming what was wrong, nothing on stdout, no panic).
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn tdectl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tdectl")).args(args).output().expect("run tdectl")
}

pub fn assert_bad_input(args: &[&str], must_mention: &[&str]) {
    let out = tdectl(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "args {args:?}: stderr {err}");
    assert!(out.stdout.is_empty(), "args {args:?}: wrote to stdout");
    assert!(!err.contains("panicked"), "args {args:?}: {err}");
    for m in must_mention {
        assert!(err.contains(m), "args {args:?}: '{m}' not in: {err}");
    }
}
