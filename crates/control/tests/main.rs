//! The integration tests of `tdectl-control`: every file of `tests/` is a module of this one binary
//! (one link instead of one per file; `autotests = false` in Cargo.toml).
//!
//! The counting allocator is installed for the no-allocation tests (it counts per thread, so
//! tests running beside each other do not disturb each other's counts).

#[global_allocator]
static ALLOC: tdectl_testkit::CountingAllocator = tdectl_testkit::CountingAllocator;

mod himpc_reduced;
mod impc_law;
mod rate_budget;
mod riccati;
mod tasks;
mod tde_inertia;

#[test]
fn every_test_file_is_a_module() {
    tdectl_testkit::assert_every_test_file_is_a_module(env!("CARGO_MANIFEST_DIR"), include_str!("main.rs"));
}
