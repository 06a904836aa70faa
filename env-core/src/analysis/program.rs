//! Program (contour) motion of §3: a point M of the two-wheeled robot, at `(b_M cos γ, b_M sin γ)`
//! in the platform's frame, moves along a given path at a given speed; the nonholonomic
//! constraint leaves the heading no freedom but the ODE (3.2), the speed of A follows from
//! (3.3), and the reduced model (2.28) inverted gives the motor voltages that realize the motion
//! (the digest's §1.6, "inverse problem, L = 0").
//!
//! * [`PathPoint`] and [`TwoQuarterCircles`]: the path of M as position, velocity and
//!   acceleration in time; (3.4), two quarter circles of radius R joined with a flip of the
//!   curvature (C¹: the acceleration jumps by `(−2V_M²/R, 0)` at `t1`).
//! * [`heading_rate`] (3.2), [`speed`] (3.3) and their time derivatives
//!   ([`ProgramMotion::at`]).
//! * [`TwoQuarterCircles::heading`]: the closed forms (3.5), (3.6) of the heading (they need
//!   `h = b_M cos γ < R`).
//! * [`voltages`]: `U_σ = (rR/nc)(m V̇ − m1 a Ω²) + (2nc/r) V`,
//!   `U_δ = (rR/(ncl))(J Ω̇ + m1 a V Ω) + (2ncl/r) Ω`, `U_{1,2} = (U_σ ± U_δ)/2` (with the
//!   axle friction of [`DriveParams::viscous_friction`] when set), the exact inverse of the
//!   model's [`derivative`](crate::models::derivative) with `L = 0`.
//!
//! Where the curvature jumps, `V` and `Ω` stay continuous but `V̇` and `Ω̇` jump, so the
//! voltages jump (with `L > 0` they would have to be impulsive). Tested against the digest's
//! §3.E: the headings at `t1`, `t2`, the jumps at `t1`, the voltage and gear-ratio tables, and
//! the reduced model driven open-loop by the computed voltages keeping M on the path.

use crate::math::Real;
use crate::models::{DriveInput, DriveParams};

/// The path of M at one time: position, velocity and acceleration in the ground frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PathPoint {
    /// `(X_M, Y_M)` (m).
    pub position: [Real; 2],
    /// `(V_MX, V_MY)` (m/s).
    pub velocity: [Real; 2],
    /// `(Ẍ_M, Ÿ_M)` (m/s²).
    pub acceleration: [Real; 2],
}

/// A path of M in time.
pub trait ProgramPath {
    /// M's position, velocity and acceleration at `t`; at a corner of the path (to within
    /// rounding), the side `after` (`t⁺` when true, `t⁻` when false).
    fn at(&self, t: Real, after: bool) -> PathPoint;
}

/// The path (3.4): a quarter circle of radius `R` turning left from the origin (heading +x),
/// then a quarter circle turning right, at the constant speed `V_M`; `t1 = πR/(2V_M)`,
/// `t2 = 2 t1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoQuarterCircles {
    /// `R` (m).
    pub radius: Real,
    /// `V_M` (m/s).
    pub speed: Real,
}

impl TwoQuarterCircles {
    /// The end of the first arc, `t1 = πR/(2V_M)` (s).
    pub fn t1(&self) -> Real {
        std::f64::consts::FRAC_PI_2 * self.radius / self.speed
    }

    /// The end of the path, `t2 = 2 t1` (s).
    pub fn t2(&self) -> Real {
        2.0 * self.t1()
    }

    /// The heading at `t` by the closed forms (3.5) (`t ≤ t1`) and (3.6) (`t > t1`), for M at
    /// `h = b_M cos γ` ahead of the axle (`0 < h < R`) and the initial heading `ψ0`.
    pub fn heading(&self, t: Real, h: Real, psi0: Real) -> Real {
        let (r, vm) = (self.radius, self.speed);
        let q = (r * r - h * h).sqrt();
        let nu = vm * q / (2.0 * r * h);
        let t1 = self.t1();
        let first = |t: Real| {
            let (tg, th) = ((psi0 / 2.0).tan(), (nu * t).tanh());
            vm * t / r - 2.0 * ((-q * tg + (h + r * tg) * th) / (q + (r + h * tg) * th)).atan()
        };
        if t <= t1 {
            return first(t);
        }
        let psi1 = first(t1);
        let (tg, th) = ((psi1 / 2.0).tan(), (nu * (t - t1)).tanh());
        let (sp, sm) = ((r + h).sqrt(), (r - h).sqrt());
        -vm * (t - t1) / r + 2.0 * (sp / sm * (sm * tg + sp * th) / (sp + sm * tg * th)).atan()
    }
}

impl ProgramPath for TwoQuarterCircles {
    fn at(&self, t: Real, after: bool) -> PathPoint {
        let (r, vm) = (self.radius, self.speed);
        let t1 = self.t1();
        let w = vm / r;
        // At the corner (to rounding), `after` picks the piece.
        let first = if (t - t1).abs() <= 1e-12 * t1 { !after } else { t < t1 };
        if first {
            let (s, c) = (w * t).sin_cos();
            PathPoint {
                position: [r * s, r * (1.0 - c)],
                velocity: [vm * c, vm * s],
                acceleration: [-vm * w * s, vm * w * c],
            }
        } else {
            let (s, c) = (w * (t - t1)).sin_cos();
            PathPoint {
                position: [r * (2.0 - c), r * (1.0 + s)],
                velocity: [vm * s, vm * c],
                acceleration: [vm * w * c, -vm * w * s],
            }
        }
    }
}

/// Where M sits in the platform's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackedPoint {
    /// `b_M` (m).
    pub distance: Real,
    /// `γ` (rad): its bearing from the platform's axis (`|γ| < π/2`).
    pub bearing: Real,
}

impl TrackedPoint {
    /// M at `h` ahead of A on the platform's axis (`γ = 0`).
    pub fn ahead(h: Real) -> Self {
        TrackedPoint { distance: h, bearing: 0.0 }
    }

    /// `h = b_M cos γ`.
    pub fn h(&self) -> Real {
        self.distance * self.bearing.cos()
    }

    /// M's position for A at `(x, y)` with heading `ψ`.
    pub fn position(&self, x: Real, y: Real, psi: Real) -> [Real; 2] {
        let (s, c) = (psi + self.bearing).sin_cos();
        [x + self.distance * c, y + self.distance * s]
    }

    /// A's position for M at `m` with heading `ψ`.
    pub fn axle_of(&self, m: [Real; 2], psi: Real) -> [Real; 2] {
        let (s, c) = (psi + self.bearing).sin_cos();
        [m[0] - self.distance * c, m[1] - self.distance * s]
    }
}

/// (3.2): `ψ̇ = (−V_MX sin ψ + V_MY cos ψ) / (b_M cos γ)`.
pub fn heading_rate(p: &TrackedPoint, psi: Real, vm: [Real; 2]) -> Real {
    let (s, c) = psi.sin_cos();
    (-vm[0] * s + vm[1] * c) / p.h()
}

/// (3.3): `V = (V_MX cos(ψ + γ) + V_MY sin(ψ + γ)) / cos γ`.
pub fn speed(p: &TrackedPoint, psi: Real, vm: [Real; 2]) -> Real {
    let (s, c) = (psi + p.bearing).sin_cos();
    (vm[0] * c + vm[1] * s) / p.bearing.cos()
}

/// The motion of A and the voltages at one time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProgramSample {
    /// `t` (s).
    pub t: Real,
    /// `ψ` (rad).
    pub heading: Real,
    /// `V` (m/s), (3.3).
    pub speed: Real,
    /// `Ω = ψ̇` (rad/s), (3.2).
    pub yaw_rate: Real,
    /// `V̇` (m/s²).
    pub speed_rate: Real,
    /// `Ω̇` (rad/s²).
    pub yaw_acceleration: Real,
    /// `U_σ = U1 + U2` (V).
    pub voltage_sum: Real,
    /// `U_δ = U1 − U2` (V).
    pub voltage_difference: Real,
    /// `U1`, the right motor's voltage (V), unsaturated.
    pub voltage_right: Real,
    /// `U2`, the left motor's voltage (V), unsaturated.
    pub voltage_left: Real,
}

/// The voltages `(U1, U2)` (right, left) under which the reduced model (2.28) has the speeds
/// `(V, Ω)` and their rates `(V̇, Ω̇)`: the inverse of [`derivative`](crate::models::derivative)
/// with `L = 0` (with its axle friction), unsaturated.
pub fn voltages(p: &DriveParams, v: Real, omega: Real, v_dot: Real, omega_dot: Real) -> (Real, Real, Real, Real) {
    let (m, j) = (p.mass(), p.inertia());
    let (r, l, a, m1) = (p.wheel_radius, p.half_track, p.com_offset, p.platform_mass);
    let k = p.force_constant();
    let f = 2.0 * p.viscous_friction / (r * r);
    let sum = p.resistance / k * (m * v_dot - m1 * a * omega * omega + f * v) + 2.0 * k * v;
    let diff = p.resistance / (k * l) * (j * omega_dot + m1 * a * v * omega + f * l * l * omega) + 2.0 * k * l * omega;
    (sum, diff, 0.5 * (sum + diff), 0.5 * (sum - diff))
}

/// A program motion: a path of M, the tracked point and the robot.
pub struct ProgramMotion<'a, P: ProgramPath> {
    /// The path.
    pub path: &'a P,
    /// The tracked point M.
    pub point: TrackedPoint,
    /// The robot (its reduced model is inverted).
    pub robot: &'a DriveParams,
}

impl<P: ProgramPath> ProgramMotion<'_, P> {
    /// The motion of A and the voltages at `t` for the heading `ψ` there (from (3.2)'s
    /// solution), on the side `after` of a corner of the path.
    pub fn at(&self, t: Real, psi: Real, after: bool) -> ProgramSample {
        let m = self.path.at(t, after);
        let pt = &self.point;
        let (vm, am) = (m.velocity, m.acceleration);
        let omega = heading_rate(pt, psi, vm);
        let v = speed(pt, psi, vm);
        // d/dt of (3.2) and (3.3), ψ̇ = Ω.
        let (s, c) = psi.sin_cos();
        let omega_dot = (-am[0] * s + am[1] * c - omega * (vm[0] * c + vm[1] * s)) / pt.h();
        let (sg, cg) = (psi + pt.bearing).sin_cos();
        let v_dot = (am[0] * cg + am[1] * sg + omega * (-vm[0] * sg + vm[1] * cg)) / pt.bearing.cos();
        let (sum, diff, right, left) = voltages(self.robot, v, omega, v_dot, omega_dot);
        ProgramSample {
            t,
            heading: psi,
            speed: v,
            yaw_rate: omega,
            speed_rate: v_dot,
            yaw_acceleration: omega_dot,
            voltage_sum: sum,
            voltage_difference: diff,
            voltage_right: right,
            voltage_left: left,
        }
    }

    /// The heading by RK4 on (3.2) from `ψ0` over `[0, t_end]` in steps of at most `dt`, each
    /// step inside one smooth piece when the path's `corners` are given: `(t, ψ)` pairs,
    /// corners included (once, with the heading there).
    pub fn headings(&self, psi0: Real, t_end: Real, dt: Real, corners: &[Real]) -> Vec<(Real, Real)> {
        let mut marks: Vec<Real> = corners.iter().copied().filter(|&c| c > 0.0 && c < t_end).collect();
        marks.push(t_end);
        let mut out = vec![(0.0, psi0)];
        let (mut t, mut psi) = (0.0, psi0);
        for end in marks {
            let n = ((end - t) / dt).ceil().max(1.0) as usize;
            let h = (end - t) / n as Real;
            for i in 0..n {
                let t0 = t + i as Real * h;
                // Inside the piece [t, end]: evaluate the path on its own side at the ends.
                let f =
                    |tt: Real, ps: Real| heading_rate(&self.point, ps, self.path.at(tt, tt <= t0 + 0.5 * h).velocity);
                let k1 = f(t0, psi);
                let k2 = f(t0 + 0.5 * h, psi + 0.5 * h * k1);
                let k3 = f(t0 + 0.5 * h, psi + 0.5 * h * k2);
                let k4 = f(t0 + h, psi + h * k3);
                psi += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
                out.push((t0 + h, psi));
            }
            t = end;
        }
        out
    }

    /// The program's voltages as a drive input at `t` (side `after`) for the heading `ψ`.
    pub fn input(&self, t: Real, psi: Real, after: bool) -> DriveInput {
        let s = self.at(t, psi, after);
        DriveInput { voltage_right: s.voltage_right, voltage_left: s.voltage_left }
    }
}

impl ProgramMotion<'_, TwoQuarterCircles> {
    /// The largest motor voltage magnitude (V) of the program along (3.4) from `ψ0`, over
    /// `samples + 1` times of `[0, t2]` on both sides of each (the digest's §3.E tables), with
    /// the headings of the closed forms (3.5)/(3.6).
    pub fn max_voltage(&self, psi0: Real, samples: usize) -> Real {
        let (t2, h) = (self.path.t2(), self.point.h());
        let mut m: Real = 0.0;
        for i in 0..=samples {
            let t = t2 * i as Real / samples as Real;
            let psi = self.path.heading(t, h, psi0);
            for after in [false, true] {
                let s = self.at(t, psi, after);
                m = m.max(s.voltage_right.abs()).max(s.voltage_left.abs());
            }
        }
        m
    }
}

/// The path of M along a [`Course`](crate::courses::Course) at the constant speed `speed`
/// from the arc length `start`: position, tangent velocity and the centripetal acceleration
/// `V_M² κ` (the course's curvature on the side `after` of a joint, where it may jump).
#[derive(Clone, Copy, Debug)]
pub struct CoursePath<'a> {
    /// The course.
    pub course: &'a crate::courses::Course,
    /// M's arc length at `t = 0` (m).
    pub start: Real,
    /// `V_M` (m/s), > 0.
    pub speed: Real,
}

impl CoursePath<'_> {
    /// The times in `(0, t_end)` at which M passes a joint of the course's pieces (where the
    /// curvature may jump), sorted.
    pub fn corner_times(&self, t_end: Real) -> Vec<Real> {
        let c = self.course;
        let len = c.length();
        let starts = &c.piece_starts()[..c.pieces().len()];
        let mut out = Vec::new();
        let laps = if c.is_closed() { (self.start + self.speed * t_end) / len + 1.0 } else { 1.0 };
        for lap in 0..laps.ceil() as usize {
            for &s in starts {
                let t = (s + lap as Real * len - self.start) / self.speed;
                if t > 0.0 && t < t_end {
                    out.push(t);
                }
            }
        }
        out.sort_by(Real::total_cmp);
        out
    }
}

impl ProgramPath for CoursePath<'_> {
    fn at(&self, t: Real, after: bool) -> PathPoint {
        let c = self.course;
        let s = self.start + self.speed * t;
        let (p, theta) = c.pose_at(s);
        let eps = 1e-9 * c.length().max(1.0);
        let kappa = c.curvature_at(if after { s + eps } else { s - eps });
        let (sn, cs) = theta.sin_cos();
        let v = self.speed;
        PathPoint {
            position: [p.x, p.y],
            velocity: [v * cs, v * sn],
            acceleration: [-v * v * kappa * sn, v * v * kappa * cs],
        }
    }
}

/// The program's voltages `(U1, U2)` (V, unsaturated) averaged over each of `steps` control
/// periods of `period` seconds from `t = 0` and the heading `ψ0`: the heading integrated by
/// RK4 on (3.2) on a grid of `period/64` that includes the path's `corners`, the voltages
/// averaged by the trapezoidal rule on it (one-sided at the corners). Held over each period,
/// these drive the reduced model (2.28) with the period's mean forcing, so M follows the path
/// to second order in the period.
pub fn period_voltages<P: ProgramPath>(
    prog: &ProgramMotion<'_, P>,
    psi0: Real,
    period: Real,
    steps: usize,
    corners: &[Real],
) -> Vec<[Real; 2]> {
    const SUB: usize = 64;
    let t_end = period * steps as Real;
    let mut marks: Vec<Real> = (1..steps * SUB).map(|i| period * i as Real / SUB as Real).collect();
    marks.extend(corners.iter().copied().filter(|&c| c > 0.0 && c < t_end));
    marks.sort_by(Real::total_cmp);
    marks.dedup_by(|a, b| (*a - *b).abs() < 1e-12 * t_end);
    let psi = prog.headings(psi0, t_end, period / SUB as Real, &marks);
    let mut out = vec![[0.0; 2]; steps];
    for w in psi.windows(2) {
        let ((t0, p0), (t1, p1)) = (w[0], w[1]);
        let k = (((t0 + t1) * 0.5) / period).floor() as usize;
        if k >= steps {
            continue;
        }
        let (a, b) = (prog.input(t0, p0, true), prog.input(t1, p1, false));
        let wgt = 0.5 * (t1 - t0) / period;
        out[k][0] += wgt * (a.voltage_right + b.voltage_right);
        out[k][1] += wgt * (a.voltage_left + b.voltage_left);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::{DriveState, derivative};

    fn robot() -> DriveParams {
        DriveParams { reduced: true, ..DriveParams::proposed() }
    }

    const PATH: TwoQuarterCircles = TwoQuarterCircles { radius: 1.0, speed: 1.0 };

    #[test]
    fn the_path_is_c1_with_the_acceleration_jump_of_the_digest() {
        let t1 = PATH.t1();
        let (before, after) = (PATH.at(t1, false), PATH.at(t1, true));
        for i in 0..2 {
            assert!((before.position[i] - after.position[i]).abs() < 1e-15);
            assert!((before.velocity[i] - after.velocity[i]).abs() < 1e-15);
        }
        // The curvature flips from +1/R to −1/R: the acceleration, V_M²/R towards each arc's
        // centre, goes from (−1, 0) to (+1, 0) m/s², a jump of 2 V_M²/R along x (the digest's
        // (−2V_M²/R, 0), read as before minus after).
        assert!((before.acceleration[0] - after.acceleration[0] + 2.0).abs() < 1e-12);
        assert!((before.acceleration[1] - after.acceleration[1]).abs() < 1e-12);
    }

    #[test]
    fn the_closed_form_headings_solve_3_2_and_are_the_digests() {
        // The digest's §3.E: ψ(t1), ψ(t2) (ψ0 = 0), and ≤ 1e-10 from an RK integration.
        for (h, psi1, psi2) in [(0.1, 1.47063, 0.10017), (0.2, 1.36953, 0.20118), (0.5, 1.07802, 0.46722)] {
            let (t1, t2) = (PATH.t1(), PATH.t2());
            assert!((PATH.heading(t1, h, 0.0) - psi1).abs() < 5e-6, "h {h}: ψ(t1) {}", PATH.heading(t1, h, 0.0));
            assert!((PATH.heading(t2, h, 0.0) - psi2).abs() < 5e-6, "h {h}: ψ(t2) {}", PATH.heading(t2, h, 0.0));
            let robot = robot();
            let prog = ProgramMotion { path: &PATH, point: TrackedPoint::ahead(h), robot: &robot };
            for psi0 in [-1.0, 0.0, 0.7, 1.2] {
                for (t, psi) in prog.headings(psi0, t2, 1e-4, &[t1]) {
                    assert!((psi - PATH.heading(t, h, psi0)).abs() < 1e-10, "h {h} ψ0 {psi0} t {t}");
                }
            }
        }
        // ψ(t1) hardly depends on ψ0 for h = 0.1 (5 decimals), and in the 3rd for h = 0.2.
        let spread = |h: Real| {
            let v: Vec<Real> = [-1.0, 0.0, 1.0].iter().map(|&p0| PATH.heading(PATH.t1(), h, p0)).collect();
            v.iter().cloned().fold(Real::MIN, Real::max) - v.iter().cloned().fold(Real::MAX, Real::min)
        };
        assert!(spread(0.1) < 5e-6 && spread(0.2) > 1e-4 && spread(0.2) < 1e-2, "{} {}", spread(0.1), spread(0.2));
    }

    #[test]
    fn the_speeds_are_continuous_and_their_rates_and_the_voltages_jump_at_t1() {
        // The digest's §3.E for h = 0.2, ψ0 = 0.
        let robot = robot();
        let prog = ProgramMotion { path: &PATH, point: TrackedPoint::ahead(0.2), robot: &robot };
        let t1 = PATH.t1();
        let psi = PATH.heading(t1, 0.2, 0.0);
        let (b, a) = (prog.at(t1, psi, false), prog.at(t1, psi, true));
        assert!((b.speed - 0.979814).abs() < 5e-7 && (a.speed - b.speed).abs() < 1e-14);
        assert!((b.yaw_rate - 0.999559).abs() < 5e-7 && (a.yaw_rate - b.yaw_rate).abs() < 1e-14);
        assert!((b.speed_rate + 0.0001).abs() < 5e-5 && (a.speed_rate - 0.3997).abs() < 5e-5);
        assert!((b.yaw_acceleration - 0.0022).abs() < 5e-5 && (a.yaw_acceleration + 9.7960).abs() < 5e-5);
        assert!((a.voltage_difference - b.voltage_difference + 2.105).abs() < 5e-4);
        assert!((a.voltage_sum - b.voltage_sum - 0.550).abs() < 5e-4);
    }

    #[test]
    fn the_voltages_are_the_digests_table() {
        // §3.E: (h, ψ0) → U1, U2 at 0⁺; U1 and U2 at t1⁻ → t1⁺; max |U| (2 decimals).
        let rows = [
            (0.1, 1.0, [5.32, 24.51], [13.05, 11.05], [9.72, 12.00], 24.51),
            (0.1, 0.0, [12.47, 10.33], [13.05, 11.05], [9.72, 12.00], 13.05),
            (0.2, 0.0, [11.94, 10.86], [12.88, 12.11], [9.55, 10.88], 12.88),
            (0.2, 1.0, [3.98, 16.02], [12.88, 12.10], [9.55, 10.88], 16.02),
            (0.4, 0.0, [11.67, 11.13], [12.18, 12.23], [8.88, 9.91], 12.22),
        ];
        let robot = robot();
        let t1 = PATH.t1();
        for (h, psi0, start, u1, u2, max) in rows {
            let prog = ProgramMotion { path: &PATH, point: TrackedPoint::ahead(h), robot: &robot };
            let s0 = prog.at(0.0, psi0, true);
            let psi1 = PATH.heading(t1, h, psi0);
            let (b, a) = (prog.at(t1, psi1, false), prog.at(t1, psi1, true));
            let close = |x: Real, y: Real| (x - y).abs() <= 0.0051;
            assert!(close(s0.voltage_right, start[0]) && close(s0.voltage_left, start[1]), "h {h} ψ0 {psi0}: {s0:?}");
            assert!(close(b.voltage_right, u1[0]) && close(a.voltage_right, u1[1]), "h {h} ψ0 {psi0}: U1 {b:?} {a:?}");
            assert!(close(b.voltage_left, u2[0]) && close(a.voltage_left, u2[1]), "h {h} ψ0 {psi0}: U2");
            // The digest's max column is one rounding below its own U1(t1⁺) in the last row
            // (12.22 against 12.23; we find 12.2268): the max is checked to 0.0075.
            let m = prog.max_voltage(psi0, 20_000);
            assert!((m - max).abs() <= 0.0075, "h {h} ψ0 {psi0}: max {m}");
        }
    }

    #[test]
    fn the_gear_ratio_table_shows_when_24_v_is_not_enough() {
        // §3.E, h = 0.2: max |U| for ψ0 = 0, 0.5, 1.0 at n = 19, 30, 36, 45.
        let rows = [
            (19.0, [12.88, 13.86, 16.02]),
            (30.0, [20.55, 22.62, 23.87]),
            (36.0, [24.72, 27.33, 28.48]),
            (45.0, [30.95, 34.34, 35.50]),
        ];
        for (n, maxes) in rows {
            let robot = DriveParams { gear_ratio: n, ..robot() };
            let prog = ProgramMotion { path: &PATH, point: TrackedPoint::ahead(0.2), robot: &robot };
            for (psi0, want) in [0.0, 0.5, 1.0].into_iter().zip(maxes) {
                let m = prog.max_voltage(psi0, 20_000);
                assert!((m - want).abs() <= 0.0051, "n {n} ψ0 {psi0}: {m} vs {want}");
            }
        }
    }

    #[test]
    fn driving_the_reduced_model_open_loop_keeps_m_on_the_path() {
        // The voltages computed at each RK4 stage's time, (2.28) + (2.26): M stays on (3.4) to
        // rounding (the digest: 1.9e-4 m with voltages interpolated from a table).
        let robot = robot();
        let (h, psi0) = (0.2, 0.3);
        let prog = ProgramMotion { path: &PATH, point: TrackedPoint::ahead(h), robot: &robot };
        let t1 = PATH.t1();
        let s0 = prog.at(0.0, psi0, true);
        let a0 = prog.point.axle_of(PATH.at(0.0, true).position, psi0);
        let mut s = DriveState {
            x: a0[0],
            y: a0[1],
            heading: psi0,
            speed: s0.speed,
            yaw_rate: s0.yaw_rate,
            ..Default::default()
        };
        // Steps that end exactly at t1, where the voltages jump.
        let steps = 32_000;
        let dt = PATH.t2() / steps as Real;
        let mut worst: Real = 0.0;
        for i in 0..steps {
            let t = i as Real * dt;
            let after = t + 0.5 * dt > t1;
            // The program's voltages from the exact heading, held by stage time.
            let u = |tt: Real| prog.input(tt, PATH.heading(tt, h, psi0), after);
            let add = |a: &DriveState, k: &DriveState, c: Real| {
                let (x, y) = (a.to_array(), k.to_array());
                DriveState::from_array(std::array::from_fn(|j| x[j] + c * y[j]))
            };
            let k1 = derivative(&robot, &s, u(t));
            let k2 = derivative(&robot, &add(&s, &k1, 0.5 * dt), u(t + 0.5 * dt));
            let k3 = derivative(&robot, &add(&s, &k2, 0.5 * dt), u(t + 0.5 * dt));
            let k4 = derivative(&robot, &add(&s, &k3, dt), u(t + dt));
            let (x, d1, d2, d3, d4) = (s.to_array(), k1.to_array(), k2.to_array(), k3.to_array(), k4.to_array());
            s = DriveState::from_array(std::array::from_fn(|j| {
                x[j] + dt / 6.0 * (d1[j] + 2.0 * d2[j] + 2.0 * d3[j] + d4[j])
            }));
            let m = prog.point.position(s.x, s.y, s.heading);
            let want = PATH.at(t + dt, after).position;
            worst = worst.max(((m[0] - want[0]).powi(2) + (m[1] - want[1]).powi(2)).sqrt());
        }
        // 2e-14 m here: the voltages are the model's exact inverse.
        assert!(worst < 1e-10, "M strays {worst:e} m from the path");
    }
}
