//! `CartPole-v1`: gymnasium's CartPole-v1 on wheelgym's batch, for comparing engines on the
//! same work (see `README.md`, the docs page).

mod lanes;
mod task;

pub use task::{CartPoleConfig, CartPoleEnv, CartPoleTask, constants};
