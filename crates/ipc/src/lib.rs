//! # poise-ipc (placeholder)
//!
//! Will hold the fixed-size `#[repr(C)]` state and command messages and the
//! iceoryx2 services between a plant process and a controller process (DESIGN §8).
//! Nothing is implemented yet; the crate exists so the workspace layout of
//! DESIGN §1 is fixed.
