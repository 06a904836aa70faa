//! Benchmarks of wheelgym. Run them with `cargo bench -p wheelgym-benches`; see `line_follow.rs`.

/// Actions for the benchmarks' regimes: what an untrained policy gives and what a held input
/// gives, for any task's action space.
pub mod actions {
    use env_core::tasks::{ActionKind, TaskSpec};
    use rand::Rng;

    /// Uniform random actions over the action space, row by row: each entry in its bounds (a
    /// discrete action one of its integers).
    pub fn random(spec: &TaskSpec, rng: &mut impl Rng, actions: &mut [f32]) {
        for row in actions.chunks_exact_mut(spec.action_dim()) {
            for (a, e) in row.iter_mut().zip(&spec.action) {
                *a = match spec.action_kind {
                    ActionKind::Discrete(n) => rng.random_range(0..n) as f32,
                    ActionKind::Continuous => rng.random_range(e.low..=e.high),
                };
            }
        }
    }

    /// The box's midpoint for every env (action 0 for a discrete one).
    pub fn constant(spec: &TaskSpec, actions: &mut [f32]) {
        for row in actions.chunks_exact_mut(spec.action_dim()) {
            for (a, e) in row.iter_mut().zip(&spec.action) {
                *a = match spec.action_kind {
                    ActionKind::Discrete(_) => 0.0,
                    ActionKind::Continuous => 0.5 * (e.low + e.high),
                };
            }
        }
    }
}
