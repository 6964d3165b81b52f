//! The integration tests of `tdectl-qp`: every file of `tests/` is a module of this one binary
//! (one link instead of one per file; `autotests = false` in Cargo.toml).
//!
//! The no-allocation tests need the counting allocator as the global allocator, and a binary
//! has one: it is installed here for every module. It counts per thread, so tests running
//! beside each other do not disturb each other's counts.

#[global_allocator]
static ALLOC: tdectl_testkit::CountingAllocator = tdectl_testkit::CountingAllocator;

mod bounds;
mod cases;
mod common;
mod random;
mod row_spans;
mod update_hessian;
mod work_limits;

#[test]
fn every_test_file_is_a_module() {
    tdectl_testkit::assert_every_test_file_is_a_module(env!("CARGO_MANIFEST_DIR"), include_str!("main.rs"));
}
