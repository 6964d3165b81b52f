//! Inputs are read only from bounded regular files; outputs replace only tdectl's own.

use std::fs;
use std::path::{Path, PathBuf};
use tdectl_files::output::check_output_dir;
use tdectl_files::{check_output_file, read_to_string, Limit, OutputDir, OutputError, MARKER};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tdectl-files-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

/// Every file below `dir` with its bytes.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let m = fs::symlink_metadata(&p).unwrap();
            if m.is_dir() {
                stack.push(p);
            } else if m.is_file() {
                out.push((p.clone(), fs::read(&p).unwrap()));
            } else {
                out.push((p.clone(), fs::read_link(&p).unwrap().into_os_string().into_encoded_bytes()));
            }
        }
    }
    out.sort();
    out
}

fn write_output(target: &Path, kind: &str, files: &[(&str, &str)]) -> Result<(), OutputError> {
    let out = OutputDir::create(target, kind, &[])?;
    for (name, text) in files {
        let p = out.path().join(name);
        fs::create_dir_all(p.parent().unwrap()).unwrap();
        fs::write(p, text).unwrap();
    }
    out.commit()
}

fn refused(r: Result<(), OutputError>, mention: &str) {
    match r {
        Err(e @ OutputError::Refused { .. }) => {
            assert!(e.is_bad_input());
            assert!(e.to_string().contains(mention), "'{mention}' not in: {e}");
        }
        other => panic!("expected a refusal mentioning '{mention}', got {other:?}"),
    }
}

/// No `.name.tdectl-*` temporaries beside anything in `dir`.
fn no_temporaries(dir: &Path) {
    for e in fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.contains(".tdectl-tmp-") && !name.contains(".tdectl-old-"), "left behind: {name}");
    }
}

#[test]
fn inputs_must_be_bounded_regular_files() {
    let d = scratch("inputs");
    let f = d.join("a.toml");
    fs::write(&f, "x = 1\n").unwrap();
    assert_eq!(read_to_string(&f, Limit::Scenario).unwrap(), "x = 1\n");
    for (path, mention) in [(d.clone(), "a directory"), (PathBuf::from("/dev/zero"), "a character device")] {
        let e = read_to_string(&path, Limit::Scenario).unwrap_err();
        assert!(e.to_string().contains(mention), "{e}");
    }
    let fifo = d.join("fifo");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let e = read_to_string(&fifo, Limit::Scenario).unwrap_err();
    assert!(e.to_string().contains("a FIFO"), "{e}");
    let e = read_to_string(&f, Limit::Bytes(3)).unwrap_err();
    assert!(e.to_string().contains("larger than the 3 bytes"), "{e}");
    assert_eq!(
        read_to_string(&d.join("missing"), Limit::Scenario).unwrap_err().kind(),
        std::io::ErrorKind::NotFound
    );
}

#[test]
fn an_output_replaces_only_its_own_previous_output() {
    let d = scratch("replace");
    let out = d.join("run");
    write_output(&out, "run", &[("summary.json", "1"), ("img/q.png", "a")]).unwrap();
    let marker = fs::read_to_string(out.join(MARKER)).unwrap();
    assert!(marker.contains("kind run") && marker.contains("file img/q.png") && marker.contains("dir img"));
    write_output(&out, "run", &[("summary.json", "2")]).unwrap();
    assert_eq!(fs::read_to_string(out.join("summary.json")).unwrap(), "2");
    assert!(!out.join("img").exists(), "the old output is gone whole");
    no_temporaries(&d);

    // A file the user put into an old output keeps it from being replaced.
    fs::write(out.join("notes.txt"), "mine").unwrap();
    let before = snapshot(&d);
    refused(write_output(&out, "run", &[("summary.json", "3")]), "notes.txt, which tdectl did not write");
    assert_eq!(snapshot(&d), before);
    fs::remove_file(out.join("notes.txt")).unwrap();

    // Another command's output is not this one's.
    refused(write_output(&out, "sweep", &[("sweep.csv", "x")]), "not a `sweep` output");
    no_temporaries(&d);
}

#[test]
fn foreign_files_folders_and_links_are_refused_and_survive() {
    let d = scratch("foreign");
    let thesis = d.join("thesis");
    fs::create_dir_all(thesis.join("data")).unwrap();
    fs::write(thesis.join("thesis.tex"), "\\documentclass{book}").unwrap();
    fs::write(thesis.join("data/q.csv"), "1,2\n").unwrap();
    let file = d.join("notes.txt");
    fs::write(&file, "notes").unwrap();
    std::os::unix::fs::symlink(&thesis, d.join("link-dir")).unwrap();
    std::os::unix::fs::symlink(&file, d.join("link-file")).unwrap();
    std::os::unix::fs::symlink(d.join("nowhere"), d.join("link-dangling")).unwrap();
    let before = snapshot(&d);
    refused(write_output(&thesis, "run", &[("a", "b")]), "no .tdectl-output marker");
    refused(write_output(&file, "run", &[("a", "b")]), "a regular file");
    for l in ["link-dir", "link-file", "link-dangling"] {
        refused(write_output(&d.join(l), "run", &[("a", "b")]), "a symbolic link");
    }
    refused(write_output(&thesis.join("data/.."), "run", &[("a", "b")]), "no .tdectl-output marker");
    // A marker written by hand into a user's folder does not list the user's files.
    fs::write(thesis.join(MARKER), "tdectl-output 1\nkind run\nstate complete\n").unwrap();
    refused(write_output(&thesis, "run", &[("a", "b")]), "which tdectl did not write");
    fs::remove_file(thesis.join(MARKER)).unwrap();
    assert_eq!(snapshot(&d), before);
    no_temporaries(&d);
    // An empty folder may receive an output.
    let empty = d.join("empty");
    fs::create_dir(&empty).unwrap();
    write_output(&empty, "run", &[("summary.json", "1")]).unwrap();
    assert!(empty.join("summary.json").is_file());
}

#[test]
fn protected_directories_are_refused() {
    let d = scratch("protected");
    refused(check_output_dir(Path::new("/"), "run", &[]), "the root directory");
    refused(check_output_dir(Path::new("."), "run", &[]), "the current directory");
    refused(check_output_dir(Path::new(".."), "run", &[]), "the current directory");
    let cwd = std::env::current_dir().unwrap();
    refused(check_output_dir(cwd.parent().unwrap(), "run", &[]), "the current directory");
    if let Some(home) = std::env::var_os("HOME").filter(|h| Path::new(h).is_dir()) {
        refused(check_output_dir(Path::new(&home), "run", &[]), "the home directory");
    }
    // A previous output that holds the scenario being read.
    let out = d.join("run");
    write_output(&out, "run", &[("s.toml", "x")]).unwrap();
    refused(check_output_dir(&out, "run", &[out.join("s.toml")]), "s.toml, which this command reads");
    refused(check_output_dir(&d, "run", &[out.join("s.toml")]), "which this command reads");
}

#[test]
fn an_unfinished_output_leaves_the_previous_one_and_no_temporary() {
    let d = scratch("unfinished");
    let out = d.join("run");
    write_output(&out, "run", &[("summary.json", "old")]).unwrap();
    let before = snapshot(&d);
    {
        let w = OutputDir::create(&out, "run", &[]).unwrap();
        fs::write(w.path().join("summary.json"), "new").unwrap();
        // Dropped without commit: an error or a panic.
    }
    assert_eq!(snapshot(&d), before);
    let r = std::panic::catch_unwind(|| {
        let w = OutputDir::create(&out, "run", &[]).unwrap();
        fs::write(w.path().join("summary.json"), "new").unwrap();
        panic!("in the middle of a run");
    });
    assert!(r.is_err());
    assert_eq!(snapshot(&d), before);
    no_temporaries(&d);
}

#[test]
fn a_killed_process_temporary_is_removed_by_the_next_writer() {
    let d = scratch("stale");
    // pid 2^22 + 7 is above Linux's largest pid: no such process.
    let stale = d.join(".run.tdectl-tmp-4194311-0");
    fs::create_dir(&stale).unwrap();
    fs::write(stale.join(MARKER), "tdectl-output 1\nkind run\nstate partial\n").unwrap();
    // A look-alike without a marker is not tdectl's: it stays.
    let lookalike = d.join(".run.tdectl-tmp-4194312-0");
    fs::create_dir(&lookalike).unwrap();
    // A moved-aside previous output of a dead process: complete, every entry listed, removed;
    // the same with a file its marker does not list stays.
    let aside = d.join(".run.tdectl-old-4194313-0");
    fs::create_dir(&aside).unwrap();
    fs::write(aside.join("summary.json"), "1").unwrap();
    fs::write(aside.join(MARKER), "tdectl-output 1\nkind run\nstate complete\nfile summary.json\n").unwrap();
    let foreign = d.join(".run.tdectl-old-4194314-0");
    fs::create_dir(&foreign).unwrap();
    fs::write(foreign.join("notes.txt"), "mine").unwrap();
    fs::write(foreign.join(MARKER), "tdectl-output 1\nkind run\nstate complete\n").unwrap();
    write_output(&d.join("run"), "run", &[("summary.json", "1")]).unwrap();
    assert!(!stale.exists() && !aside.exists());
    assert!(lookalike.exists() && foreign.join("notes.txt").exists());
}

#[test]
fn single_files_are_replaced_only_when_recognised() {
    let d = scratch("single");
    let png = d.join("fig.png");
    let ours: fn(&[u8]) -> bool = |head| head.starts_with(b"OURS");
    check_output_file(&png, ours, &[]).unwrap();
    fs::write(&png, "OURS data").unwrap();
    check_output_file(&png, ours, &[]).unwrap();
    fs::write(&png, "a user's figure").unwrap();
    refused(check_output_file(&png, ours, &[]), "a file tdectl did not write");
    refused(check_output_file(&d, ours, &[]), "a directory");
    fs::write(&png, "OURS").unwrap();
    refused(check_output_file(&png, ours, std::slice::from_ref(&png)), "this command reads it");
}
