//! A global allocator that counts the allocations (and reallocations) of each thread, for the
//! tests that check that a solve allocates nothing. Tests run in parallel threads, so each thread
//! counts its own. A test binary installs it with
//!
//! ```ignore
//! #[global_allocator]
//! static GLOBAL: sinew_testkit::alloc::Counting = sinew_testkit::alloc::Counting;
//! ```
//!
//! and measures with [`allocations`] (or [`allocs_here`] before and after).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// The counting allocator: [`System`]'s, counting every allocation and reallocation of the
/// calling thread.
pub struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn bump() {
    // `try_with`: the thread-local may already be gone while a thread shuts down.
    let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
}

/// Allocations and reallocations made by the current thread so far (0 unless [`Counting`] is
/// the global allocator).
pub fn allocs_here() -> usize {
    ALLOCS.with(|c| c.get())
}

/// The allocations and reallocations the current thread makes while running `f`.
pub fn allocations<R>(f: impl FnOnce() -> R) -> usize {
    let before = allocs_here();
    std::hint::black_box(f());
    allocs_here() - before
}

#[allow(unsafe_code)]
// SAFETY: every call is passed on unchanged to the system allocator; counting touches only a
// thread-local counter and never allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}
