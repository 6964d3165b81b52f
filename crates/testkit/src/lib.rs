//! Test support for the tdectl crates.
//!
//! [`CountingAllocator`] proves "no allocation in a control or simulation step": install it in a
//! test binary and wrap the calls in [`allocations_in`].
//!
//! ```ignore
//! #[global_allocator]
//! static ALLOC: tdectl_testkit::CountingAllocator = tdectl_testkit::CountingAllocator;
//! assert_eq!(tdectl_testkit::allocations_in(|| step()), 0);
//! ```

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    // Per thread, so the test harness's other threads do not count.
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

/// The system allocator, counting allocations and reallocations of the calling thread.
pub struct CountingAllocator;

// SAFETY: forwards every call unchanged to `System`; the counter is a const-initialised
// thread-local `Cell`, which itself never allocates.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// How many allocations `f` made on this thread (meaningful only with [`CountingAllocator`]
/// installed as the global allocator).
pub fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCS.with(Cell::get);
    f();
    ALLOCS.with(Cell::get) - before
}
