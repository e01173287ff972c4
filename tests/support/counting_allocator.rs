//! The counting global allocator of every allocation test (DESIGN §9: after
//! construction a tick allocates nothing). One file, included by each test crate
//! that needs it:
//!
//! ```ignore
//! #[path = "../../../tests/support/counting_allocator.rs"]
//! mod counting_allocator;
//! use counting_allocator::allocations_in;
//! ```
//!
//! It counts allocations, zeroed allocations and reallocations made *on the thread
//! that runs the measured closure*, so other test threads of the same binary, a
//! logger's writer thread or a library's background thread never spoil a count;
//! deallocations are free. The counter lives in a thread-local `Cell` with a const
//! initialiser, so counting itself allocates nothing.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    /// Allocations counted on this thread while armed; `None` while not counting.
    static COUNT: Cell<Option<usize>> = const { Cell::new(None) };
}

fn note() {
    // `try_with`: allocations during thread teardown find no thread-local.
    let _ = COUNT.try_with(|c| {
        if let Some(n) = c.get() {
            c.set(Some(n + 1));
        }
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Runs `f` and returns its result with the number of allocations it made on this
/// thread. Nested calls count into the innermost one only.
pub fn allocations_in<R>(f: impl FnOnce() -> R) -> (R, usize) {
    let outer = COUNT.with(|c| c.replace(Some(0)));
    let result = f();
    let n = COUNT.with(|c| c.replace(outer)).unwrap_or(0);
    (result, n)
}

/// The counter counts: a test binary calls this once so that a broken allocator
/// cannot make every "0 allocations" pass vacuously.
#[allow(dead_code)]
pub fn assert_the_counter_counts() {
    let ((), n) = allocations_in(|| drop(std::hint::black_box(vec![1u8; 64])));
    assert!(n >= 1, "the counting allocator saw {n} allocations of a Vec");
}
