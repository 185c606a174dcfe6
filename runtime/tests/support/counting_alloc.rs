//! A counting global allocator for the zero-allocation tests of the runtime and the player
//! (`#[path]`-included by each `no_alloc.rs`, which makes it that test binary's allocator).
//! Counts per thread: the test harness and other tests allocate on other threads at any time.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static WATCHED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    if WATCHED.with(|w| w.get()) {
        COUNT.with(|c| c.set(c.get() + 1));
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Runs `f` and returns its result and the allocations (and reallocations) this thread made
/// during it.
pub fn allocations_during<R>(f: impl FnOnce() -> R) -> (R, usize) {
    WATCHED.with(|w| w.set(true));
    let before = COUNT.with(|c| c.get());
    let result = f();
    let after = COUNT.with(|c| c.get());
    WATCHED.with(|w| w.set(false));
    (result, after - before)
}
