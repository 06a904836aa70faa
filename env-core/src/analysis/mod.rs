//! Analysis tools: reference integrations, linearization, controllability and observability.

mod reference;

pub use reference::{drive_reference, rk4};
