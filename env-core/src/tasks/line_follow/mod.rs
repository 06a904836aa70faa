//! # LineFollow-v0
//!
//! ## Description
//! A two-wheeled robot with two DC motors — the electromechanical model (2.25)–(2.26) of
//! Martynenko (2005), §2.2: platform, centre of mass offset `a` from the drive axle, motor
//! currents with inductance, a 24 V battery — follows a painted line seen by an optical ruler
//! (§2.4). The agent sets the two motor voltages every control period (10 ms by default).
//! The paper's ruler law (4.8)–(4.9), with the digest's sign correction (erratum 29), is built
//! in as a baseline ([`LineFollowTask::ruler_law_action`]).
//!
//! ## Action Space
//! `Box(-1, 1, (2,), float32)`: the voltages as fractions of the battery voltage; motor 1
//! drives the right wheel, so turning left (Ω > 0) needs `U1 > U2`.
//!
//! | index | name            | unit | min | max | meaning                         |
//! |-------|-----------------|------|-----|-----|---------------------------------|
//! | 0     | `voltage_right` | –    | −1  | 1   | `U1 / U_bat`, motor 1 (right)   |
//! | 1     | `voltage_left`  | –    | −1  | 1   | `U2 / U_bat`, motor 2 (left)    |
//!
//! Actions outside `[-1, 1]` or not finite are refused with an error (nothing is stepped).
//!
//! ## Observation Space
//! `Box(low, high, (d,), float32)`; `d` depends on `observation.*` and the number of rulers
//! `R`. With the default `observation.mode = "sensors"`, `R = 1` and nothing appended, `d = 4`:
//!
//! | index   | name                   | unit | min    | max   | meaning |
//! |---------|------------------------|------|--------|-------|---------|
//! | 2k      | `ruler{k}_signal`      | m    | −h_k   | h_k   | ruler k's reading Δ (4.6): signed distance from its centre to the line, positive when the line is to the left; cells, scale, bias and noise applied; 0 when lost (h_k = its half-length) |
//! | 2k+1    | `ruler{k}_detected`    | –    | 0      | 1     | 1 when the line crosses ruler k |
//! | 2R      | `wheel_speed_right`    | m/s  | −v_max | v_max | encoder-measured right wheel centre speed, (4.2) |
//! | 2R+1    | `wheel_speed_left`     | m/s  | −v_max | v_max | encoder-measured left wheel centre speed |
//! | +2      | `measured_current_right`, `measured_current_left` | A | −i_max | i_max | with `observation.include_currents`: the currents as measured (clipped to the sensor range) |
//!
//! `observation.mode = "privileged"` replaces the sensors with the physical state and the
//! course-relative errors: `x`, `y` (m, ±∞), `cos_heading`, `sin_heading` ([−1, 1]), `speed`
//! (m/s, ±∞), `yaw_rate` (rad/s, ±∞), `current_right`, `current_left` (A, ±∞),
//! `lateral_deviation` (m, ±∞), `heading_error` (rad, [−π, π]), `curvature` (1/m, ±∞);
//! `"full"` gives the sensors followed by these. `observation.include_previous_action`
//! appends `previous_action_right`, `previous_action_left` ([−1, 1]) to any mode. The exact
//! names, units and bounds are in [`TaskSpec::observation`](crate::tasks::TaskSpec).
//!
//! ## Rewards
//! Per step, `r = w_p Δs − w_d d² T − w_e E`: `Δs` (m) the progress of A's nearest point
//! along the line, `d` (m) the lateral deviation of A from the line, `T` the control period,
//! `E` (J) the electrical energy drawn from the battery over the step (`U1∫i1 + U2∫i2`,
//! negative when regenerating). Defaults `w_p = 1 /m`, `w_d = 50 /(m² s)`, `w_e = 0.001 /J`
//! (`reward.*`). Following the whole default oval for 30 s at the baseline's ≈1 m/s returns
//! about 30.
//!
//! ## Starting State
//! A at arc length `start.arc_length` of the course (0 by default), offset
//! `start.lateral_offset` to the left of the line, heading `start.heading_error` from the
//! line's direction, forward speed `start.speed`; yaw rate and currents zero. Each of these
//! (like every physical parameter) may be a distribution drawn per env at reset.
//!
//! ## Episode End
//! * Termination, `line_lost`: no ruler sees the line (when `task.terminate_on_line_lost`).
//! * Termination, `course_completed`: on an open course, ruler 0 reached the line's end.
//! * Truncation, `time_limit`: `task.time_limit` (30 s) of simulated time elapsed.
//!
//! ## Arguments
//! Every key of the scenario file, with unit, default and range, is listed in
//! `configs/README.md` (generated from [`config::keys`]).
//!
//! ## Version History
//! * v0: first release.

pub mod config;
mod task;

pub use config::{LineFollowConfig, ObservationMode};
pub use task::{LineFollowEnv, LineFollowTask, METRIC_NAMES, TERMINATIONS};
