//! A counting global allocator for the zero-allocation tests of the runtime and the player
//! (`#[path]`-included by the runtime's `no_alloc.rs` and the player's `tests/all/main.rs`,
//! which makes it that test binary's allocator).
//! Counts per thread: the test harness and other tests allocate on other threads at any time.

#![deny(clippy::undocumented_unsafe_blocks)]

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

// SAFETY: every call is forwarded unchanged to `System`, which upholds `GlobalAlloc`'s
// contract; counting only touches thread-local cells, whose `const` initialisers never allocate
// (so the allocator does not re-enter itself).
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: the caller's guarantees for `alloc` (a non-zero-size layout) pass on as given.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from this allocator, i.e. from `System`, with this `layout`.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: `ptr` came from `System` with `layout`, and the caller's guarantees for
        // `new_size` pass on as given.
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
