//! wheelgym's cross-crate tests, one binary. Where new tests go:
//!
//! * `paper_*`: the paper's analytic results (equilibria, eigenvalues, determinants, critical
//!   parameters), with the digest's corrections, checked against our models. Each test's doc
//!   comment cites the equation and the digest section it checks.
//!   * [`paper_drive`]: §2.2–§2.3 on the dimensional model — straight motion (2.36), the scales
//!     (2.34) of the proposed robots (digest §3.A, §4.1), the critical speed, and the loss of
//!     stability at α = −ν with the circling motion (2.37)/(2.39) (variant B).
//!   * [`paper_stability`]: (2.40)–(2.45) from numerical linearizations of the dimensional
//!     model for robots realizing the (τ, ν, α) of figs 2.8–2.12 (digest table 3.B).
//!   * [`paper_lateral`]: §2.4, controllability (2.53) and observability (2.55)–(2.56) of the
//!     lateral motion with the ruler (digest §1.5, table 3.C).
//!   * [`paper_lyapunov`]: (2.46)–(2.47) and long runs of (2.35): boundedness, limit cycles.
//!   * [`paper_ruler_control`]: the corrected ruler law (4.8)–(4.9) in closed loop (digest
//!     §1.7, §3.F).
//!   * [`paper_gyrowheel`]: §5 on the nonlinear gyrowheel: its linearizations against the
//!     corrected (5.5) and (5.9), the eigenvalues and bounds of §3.G, the first integral, the
//!     corrected (5.6) in nonlinear simulation, H_min, (5.8), (5.10), the rolling disc.
//!   * [`paper_navigation`]: §4 on simulated runs: the corrected Euler update (4.13), dead
//!     reckoning errors against (4.14)–(4.15), the virtual ruler's closed loop about the
//!     critical distance (§3.F), the beacon mapping accuracy of §4.1.
//! * [`integrator`]: the drive integrator against high-accuracy references (order, stiffness,
//!   energy, the closed-loop baseline within 1 mm over 10 s).
//! * [`gyrowheel`]: the gyrowheel's integrator against references (order, accuracy at the
//!   default step, energy, the rolling constraint, saturated inputs).
//! * [`every_env`]: the platform's properties for every registered environment (N envs = N
//!   singles, determinism across threads, autoreset modes, bad actions, observation bounds,
//!   subset steps, spec consistency): a new environment is covered by registering it.
//! * [`batch`]: LineFollow's own batch paths (SIMD groups and sensor lanes equal single runs,
//!   the vectorized action check, parameter draws, observation layouts).
//! * [`snake`]: Snake-v0 end to end (the baseline on the default and randomized snakes,
//!   scoring, episode ends, the reward's decomposition, observations, in-place layout draws,
//!   bad layouts).
//! * [`line_follow`]: LineFollow-v0 end to end (the baseline on every shipped course, episode
//!   ends, the reward's decomposition, what the observations measure).
//! * [`configs`]: scenario files, the generated key reference, errors with dotted paths.
//! * Allocation counting needs its own global allocator, so it is the separate binary
//!   `tests/alloc/main.rs`.
//! * Shared helpers (tolerance asserts, spectra, polynomials, the fig sets) live in the
//!   `wheelgym_tests` library (`tests/lib.rs`).
//! * Tests of the real `env-server` binary are in `env-server/tests/server.rs` (Cargo hands a
//!   binary's path only to its own package's tests); the end-to-end tests of Python trainers
//!   against real server processes are in `py-bindings/tests/test_server.py`.

mod batch;
mod configs;
mod controllers;
mod every_env;
mod gyrowheel;
mod gyrowheel_env;
mod integrator;
mod line_follow;
mod paper_drive;
mod paper_gyrowheel;
mod paper_lateral;
mod paper_lyapunov;
mod paper_navigation;
mod paper_ruler_control;
mod paper_stability;
mod snake;
