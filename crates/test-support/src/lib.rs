//! Helpers shared by the workspace's test suites; a dev-dependency only.
//!
//! - [`counting_allocator`]: the counting global allocator of every allocation test
//!   (DESIGN §9: after construction a tick allocates nothing).
//! - [`rk4`](fn@rk4): the fixed-step RK4 reference of the LIPM integration tests.

pub mod counting_allocator;
pub mod rk4;

pub use counting_allocator::{
    allocations_in, allocations_on_every_thread_in, assert_the_counter_counts, CountingAllocator,
};
pub use rk4::rk4;
