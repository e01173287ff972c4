//! The counting global allocator of every allocation test (DESIGN §9: after
//! construction a tick allocates nothing). A test binary installs it with
//!
//! ```ignore
//! #[global_allocator]
//! static ALLOCATOR: poise_test_support::CountingAllocator = poise_test_support::CountingAllocator;
//! ```
//!
//! It counts allocations, zeroed allocations and reallocations made *on the thread
//! that runs the measured closure*, so other test threads of the same binary, a
//! logger's writer thread or a library's background thread never spoil a count;
//! deallocations are free. The counter lives in a thread-local `Cell` with a const
//! initialiser, so counting itself allocates nothing. [`allocations_on_every_thread_in`]
//! counts every thread instead, for code with worker threads of its own.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The counting allocator; it forwards every call to [`System`].
pub struct CountingAllocator;

thread_local! {
    /// Allocations counted on this thread while armed; `None` while not counting.
    static COUNT: Cell<Option<usize>> = const { Cell::new(None) };
}

/// Allocations on every thread while `EVERY_THREAD_ARMED` ([`allocations_on_every_thread_in`]).
static EVERY_THREAD: AtomicUsize = AtomicUsize::new(0);
static EVERY_THREAD_ARMED: AtomicBool = AtomicBool::new(false);

fn note() {
    // `try_with`: allocations during thread teardown find no thread-local.
    let _ = COUNT.try_with(|c| {
        if let Some(n) = c.get() {
            c.set(Some(n + 1));
        }
    });
    if EVERY_THREAD_ARMED.load(Ordering::Relaxed) {
        EVERY_THREAD.fetch_add(1, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for CountingAllocator {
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

/// Runs `f` and returns its result with the number of allocations it made on this
/// thread. Nested calls count into the innermost one only.
pub fn allocations_in<R>(f: impl FnOnce() -> R) -> (R, usize) {
    let outer = COUNT.with(|c| c.replace(Some(0)));
    let result = f();
    let n = COUNT.with(|c| c.replace(outer)).unwrap_or(0);
    (result, n)
}

/// Runs `f` and returns its result with the number of allocations made meanwhile on
/// *every* thread, for code that hands work to threads of its own (`TwoAxisMpc`'s
/// worker). Anything else running in the process counts too, so a binary that uses
/// this runs one measurement at a time (`harness = false`).
pub fn allocations_on_every_thread_in<R>(f: impl FnOnce() -> R) -> (R, usize) {
    EVERY_THREAD.store(0, Ordering::SeqCst);
    EVERY_THREAD_ARMED.store(true, Ordering::SeqCst);
    let result = f();
    EVERY_THREAD_ARMED.store(false, Ordering::SeqCst);
    (result, EVERY_THREAD.load(Ordering::SeqCst))
}

/// The counter counts: a test binary calls this once so that a broken or missing
/// allocator (no `#[global_allocator]` in the binary) cannot make every
/// "0 allocations" pass vacuously.
pub fn assert_the_counter_counts() {
    let ((), n) = allocations_in(|| drop(std::hint::black_box(vec![1u8; 64])));
    assert!(n >= 1, "the counting allocator saw {n} allocations of a Vec");
}
