//! The integration tests of `tdectl`: every file of `tests/` is a module of this one binary
//! (one link instead of one per file; `autotests = false` in Cargo.toml).

mod bench_cli;
mod cli;
mod common;
mod corpus;
mod drive_cli;
mod example_robots_cli;
mod faults_cli;
mod impc_law_cli;
mod lock_cli;
mod reproduce_cli;
mod tde_cli;
mod warnings_cli;

#[test]
fn every_test_file_is_a_module() {
    tdectl_testkit::assert_every_test_file_is_a_module(env!("CARGO_MANIFEST_DIR"), include_str!("main.rs"));
}
