//! # Testbed-v0 (test-only)
//!
//! A puck on a table, pushed by two thrusters and turned by a reaction wheel, must stop on a
//! target without leaving the table. It exists for the test suites, not for users: compiled
//! with the `test-envs` feature and registered in the registry's table, it runs through every
//! platform test (batch properties, Python conformance, the server) with dimensions and
//! episode ends unlike LineFollow's (3 actions with unequal bounds, 5 observations, two
//! terminations of its own), so that nothing may assume LineFollow's.
//! It is also the smallest complete example of an environment: its folder and one line of
//! the table.
//!
//! ## Action Space
//! `Box([-1, -1, -0.5], [1, 1, 0.5], (3,), float32)`
//!
//! | index | name       | unit | min  | max | meaning |
//! |-------|------------|------|------|-----|---------|
//! | 0     | `thrust_x` | –    | −1   | 1   | force along +x as a fraction of `robot.max_force` |
//! | 1     | `thrust_y` | –    | −1   | 1   | force along +y as a fraction of `robot.max_force` |
//! | 2     | `torque`   | –    | −0.5 | 0.5 | reaction-wheel torque as a fraction of `robot.max_torque` |
//!
//! ## Observation Space
//!
//! | index | name         | unit  | min  | max | meaning |
//! |-------|--------------|-------|------|-----|---------|
//! | 0     | `target_dx`  | m     | −2R  | 2R  | target minus puck, x |
//! | 1     | `target_dy`  | m     | −2R  | 2R  | target minus puck, y |
//! | 2     | `velocity_x` | m/s   | −v   | v   | measured velocity, x (noisy, clipped to `sensor.max_speed`) |
//! | 3     | `velocity_y` | m/s   | −v   | v   | measured velocity, y |
//! | 4     | `yaw_rate`   | rad/s | −10  | 10  | the puck's yaw rate (a gyro, clipped to its range) |
//!
//! ## Rewards
//! The decrease of the distance to the target over the step, minus `0.01 |a|² T`.
//!
//! ## Starting State
//! Puck and target uniform in the disc of radius `R/2`, at rest.
//!
//! ## Episode End
//! * Termination `target_reached`: within `arena.tolerance` of the target.
//! * Termination `left_table`: farther than `R` from the centre.
//! * Truncation `time_limit`: `task.time_limit` elapsed.

mod task;

pub use task::{TestbedConfig, TestbedEnv, TestbedTask};
