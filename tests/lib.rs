//! Shared helpers of wheelgym's cross-crate tests (see `integration/main.rs` for the index).
