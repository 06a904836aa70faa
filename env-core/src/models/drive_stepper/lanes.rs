//! [`DriveStepper::step`] for a group of robots at once: the same operations on SIMD lanes.
//!
//! A batch of robots sharing one parameter set (the default: every env of a batch whose drive
//! parameters are fixed shares one stepper) runs exactly the same arithmetic per robot, only
//! on different numbers. [`DriveStepper::step_group`] reads each quantity of [`GROUP`] robots
//! into [`Lane`] registers, one robot per lane, runs the step on them and writes the results
//! back: 8 lanes with AVX-512, 4 with AVX, 2 with SSE2 (see [`crate::simd`]). Every lane performs the scalar
//! step's operations in the scalar step's order (no fused multiply-add, no reassociation), so
//! each robot's result is identical bit for bit to [`DriveStepper::step`]'s, whatever the
//! instruction set: the batch stays deterministic across machines and thread counts (tested
//! below for every level the CPU has, and end to end in `tests/`).
//!
//! Where the scalar code branches per robot, the lanes compute both sides and select
//! (`small_sin_cos`' two series) or fall back to the scalar call for the lanes that need it
//! (a heading increment beyond 0.1 rad per half substep).

// Off x86-64 only the scalar level exists and the lane kernel goes unused.
#![cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]

use super::{DriveStepper, StepElectrics};
use crate::math::{Real, sin_cos_series_long, sin_cos_series_short};
use crate::models::{DriveInput, DriveState};
use crate::simd::{Lane, SimdLevel};

/// Robots per [`DriveStepper::step_group`] call: one AVX-512 register of lanes.
pub const GROUP: usize = 8;

/// The robots of a group: each one's state and `(sin ψ, cos ψ)` cache.
pub type Robots<'a> = [(&'a mut DriveState, &'a mut (Real, Real)); GROUP];

/// The group's poses at the end of the period, by quantity: `[x, y, sin ψ, cos ψ]`, robot
/// `k` in entry `k` of each (as written to its state), stored lane-wide so that lane code
/// that follows (the sensors) reads them back in one load each.
pub type GroupPoses = [[Real; GROUP]; 4];

/// A (σ, δ) pair of registers.
type Pair<S> = [S; 2];
/// A block state or forcing: three rows of (σ, δ) pairs.
type Rows<S> = [Pair<S>; 3];

/// What a substep hands to the next.
#[derive(Clone, Copy)]
struct Carry<S> {
    z: Rows<S>,
    x: S,
    y: S,
    sin: S,
    cos: S,
}

/// What every substep of the period shares.
struct Period<S> {
    half: Rows<S>,
    full: Rows<S>,
    sin0: S,
    cos0: S,
}

/// The scalar `small_sin_cos` per lane: both series on every lane, each lane keeping the one
/// its angle calls for, then the library call for the lanes beyond 0.1 rad.
#[inline(always)]
fn small_sin_cos<S: Lane>(d: S) -> (S, S) {
    let (ss, cs) = sin_cos_series_short(d);
    let (sl, cl) = sin_cos_series_long(d);
    let a = d.abs();
    let (s, c) = (a.select_le(0.01, ss, sl), a.select_le(0.01, cs, cl));
    if a.any_gt(S::splat(0.1)) { sin_cos_fallback(d, s, c) } else { (s, c) }
}

/// The library `sin_cos` for the lanes whose angle is beyond the series' range (a robot
/// turning faster than 20 rad/s: rare, so out of line, where the registers go through memory).
#[cold]
#[inline(never)]
fn sin_cos_fallback<S: Lane>(d: S, s: S, c: S) -> (S, S) {
    let (mut dv, mut sv, mut cv) = ([0.0; GROUP], [0.0; GROUP], [0.0; GROUP]);
    d.store(&mut dv);
    s.store(&mut sv);
    c.store(&mut cv);
    for i in 0..S::W {
        if dv[i].abs() > 0.1 {
            (sv[i], cv[i]) = dv[i].sin_cos();
        }
    }
    (S::load(&sv), S::load(&cv))
}

/// `m f` for `f = (f0, f1, 0)` (the scalar `force`).
#[inline(always)]
fn force<S: Lane>(m: &[[Real; 2]; 3], f0: S, f1: S) -> [S; 3] {
    // Macros rather than closures throughout the kernel: a closure may stay out of line,
    // compiled without the kernel's target features, and then every register crosses a call.
    macro_rules! row {
        ($r:expr) => {
            f0.scale(m[$r][0]).add(f1.scale(m[$r][1]))
        };
    }
    [row!(0), row!(1), row!(2)]
}

/// The scalar `pprop`: `M z` of both blocks, third column `(0, 0, 1)`.
#[inline(always)]
fn pprop<S: Lane>(m: &[[[Real; 2]; 2]; 3], z: &Rows<S>) -> Rows<S> {
    macro_rules! row {
        ($r:expr, $b:expr) => {
            z[0][$b].scale(m[$r][0][$b]).add(z[1][$b].scale(m[$r][1][$b]))
        };
    }
    [[row!(0, 0), row!(0, 1)], [row!(1, 0), row!(1, 1)], [row!(2, 0).add(z[2][0]), row!(2, 1).add(z[2][1])]]
}

/// The scalar `pstage`: `z + col · n + c` row by row.
#[inline(always)]
fn pstage<S: Lane>(z: &Rows<S>, col: &[[Real; 2]; 3], n: &Pair<S>, c: &Rows<S>) -> Rows<S> {
    macro_rules! e {
        ($r:expr, $b:expr) => {
            z[$r][$b].add(n[$b].scale(col[$r][$b])).add(c[$r][$b])
        };
    }
    [[e!(0, 0), e!(0, 1)], [e!(1, 0), e!(1, 1)], [e!(2, 0), e!(2, 1)]]
}

impl DriveStepper {
    /// [`step`](DriveStepper::step) for [`GROUP`] robots at once, robot `k` advancing
    /// `robots[k]` at voltages `u[k]`, on the widest SIMD this CPU has
    /// ([`SimdLevel::detect`]): the same results bit for bit as `GROUP` calls of `step`.
    #[inline]
    pub fn step_group(&self, robots: &mut Robots<'_>, u: &[DriveInput; GROUP], out: &mut [StepElectrics; GROUP]) {
        self.step_group_at(SimdLevel::detect(), robots, u, out, &mut [[0.0; GROUP]; 4])
    }

    /// [`step_group`](DriveStepper::step_group), also writing the final poses to `poses`.
    #[inline]
    pub fn step_group_posed(
        &self,
        robots: &mut Robots<'_>,
        u: &[DriveInput; GROUP],
        out: &mut [StepElectrics; GROUP],
        poses: &mut GroupPoses,
    ) {
        self.step_group_at(SimdLevel::detect(), robots, u, out, poses)
    }

    /// [`step_group_posed`](DriveStepper::step_group_posed) at a given SIMD level.
    ///
    /// # Panics
    /// If this CPU does not support `level`.
    pub fn step_group_at(
        &self,
        level: SimdLevel,
        robots: &mut Robots<'_>,
        u: &[DriveInput; GROUP],
        out: &mut [StepElectrics; GROUP],
        poses: &mut GroupPoses,
    ) {
        assert!(level.is_supported(), "this CPU has no {} instructions", level.name());
        // The reference stepper (RK4 on the derivative) has no lane form.
        let level = if self.reference_substeps.is_some() { SimdLevel::Scalar } else { level };
        match level {
            // One lane: the scalar step itself (shorter than the one-lane kernel).
            SimdLevel::Scalar => {
                for (i, (s, sc)) in robots.iter_mut().enumerate() {
                    out[i] = self.step(s, sc, u[i]);
                    [poses[0][i], poses[1][i], poses[2][i], poses[3][i]] = [s.x, s.y, sc.0, sc.1];
                }
            }
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Sse2 => kernel::<crate::simd::Sse2x2>(self, robots, u, out, poses),
            // SAFETY: the level is supported (asserted above).
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx => unsafe { kernel_avx(self, robots, u, out, poses) },
            // SAFETY: the level is supported (asserted above).
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx512 => unsafe { kernel_avx512(self, robots, u, out, poses) },
            #[cfg(not(target_arch = "x86_64"))]
            _ => unreachable!("unsupported levels were refused above"),
        }
    }

    /// One period of robots `k..k + S::W`, in place.
    #[inline(always)]
    fn period_lanes<S: Lane>(
        &self,
        robots: &mut Robots<'_>,
        u: &[DriveInput; GROUP],
        out: &mut [StepElectrics; GROUP],
        poses: &mut GroupPoses,
        k: usize,
    ) {
        let p = &self.params;
        let b = p.battery_voltage;
        // A register from one field of each robot, through a local array that the compiler
        // keeps in registers (one wide load of just-stored scalars would stall on the stores).
        macro_rules! ld {
            ($r:ident => $e:expr) => {{
                let mut a = [0.0; GROUP];
                for i in 0..S::W {
                    let $r = &robots[k + i];
                    a[i] = $e;
                }
                S::load(&a)
            }};
        }
        macro_rules! volts {
            ($f:ident) => {{
                let mut a = [0.0; GROUP];
                for i in 0..S::W {
                    a[i] = u[k + i].$f;
                }
                S::load(&a)
            }};
        }
        let ur = volts!(voltage_right).clip(-b, b);
        let ul = volts!(voltage_left).clip(-b, b);
        // A full register reads the states' first eight entries as rows and transposes them
        // (fewer shuffles than inserting field by field).
        let [x_0, y_0, heading_0, wr_0, wl_0, speed_0, yaw_0, i1_0] = if S::W == GROUP {
            S::transpose(&std::array::from_fn(|i| robots[i].0.head()))
        } else {
            [
                ld!(r => r.0.x),
                ld!(r => r.0.y),
                ld!(r => r.0.heading),
                ld!(r => r.0.wheel_angle_right),
                ld!(r => r.0.wheel_angle_left),
                ld!(r => r.0.speed),
                ld!(r => r.0.yaw_rate),
                ld!(r => r.0.current_right),
            ]
        };
        let i2_0 = ld!(r => r.0.current_left);
        let (sin0, cos0) = (ld!(r => r.1.0), ld!(r => r.1.1));
        let f_sigma = ur.add(ul).scale(self.forcing[0]);
        let f_delta = ur.sub(ul).scale(self.forcing[1]);
        let zero = S::splat(0.0);
        // The voltage enters the current row (full model) or the speed row (reduced).
        let ((fs0, fs1), (fd0, fd1)) =
            if p.reduced { ((f_sigma, zero), (f_delta, zero)) } else { ((zero, f_sigma), (zero, f_delta)) };
        let (sg, dl) = (&self.sigma, &self.delta);
        let (hs, hd) = (force(&sg.p_half, fs0, fs1), force(&dl.p_half, fd0, fd1));
        let (fs, fd) = (force(&sg.phi1_full, fs0, fs1), force(&dl.phi1_full, fd0, fd1));
        let period = Period {
            half: [[hs[0], hd[0]], [hs[1], hd[1]], [hs[2], hd[2]]],
            full: [[fs[0], fd[0]], [fs[1], fd[1]], [fs[2], fd[2]]],
            sin0,
            cos0,
        };
        let start = Carry {
            z: [[speed_0, yaw_0], [i1_0.add(i2_0), i1_0.sub(i2_0)], [zero, zero]],
            x: x_0,
            y: y_0,
            sin: sin0,
            cos: cos0,
        };
        let end = if self.substeps == 1 {
            self.substep_lanes(start, &period)
        } else {
            let mut c = start;
            for _ in 0..self.substeps {
                c = self.substep_lanes(c, &period);
            }
            c
        };
        let (l, inv_r) = (p.half_track, self.inv_wheel_radius);
        let (travel, turn) = (end.z[2][0], end.z[2][1]);
        let (speed, yaw_rate) = (end.z[0][0], end.z[0][1]);
        let wr = wr_0.add(travel.add(turn.scale(l)).scale(inv_r));
        let wl = wl_0.add(travel.sub(turn.scale(l)).scale(inv_r));
        let (i1, i2) = if p.reduced {
            // `reduced_currents`.
            let kf = p.force_constant();
            let rr = S::splat(p.resistance);
            (
                ur.sub(speed.add(yaw_rate.scale(l)).scale(kf)).div(rr),
                ul.sub(speed.sub(yaw_rate.scale(l)).scale(kf)).div(rr),
            )
        } else {
            (end.z[1][0].add(end.z[1][1]).scale(0.5), end.z[1][0].sub(end.z[1][1]).scale(0.5))
        };
        // `electrics`.
        let nc = p.gear_ratio * p.motor_constant;
        let ind = if p.reduced { 0.0 } else { p.inductance };
        let q1 =
            ur.scale(self.period).sub(wr.sub(wr_0).scale(nc)).sub(i1.sub(i1_0).scale(ind)).scale(self.inv_resistance);
        let q2 =
            ul.scale(self.period).sub(wl.sub(wl_0).scale(nc)).sub(i2.sub(i2_0).scale(ind)).scale(self.inv_resistance);
        let energy = ur.mul(q1).add(ul.mul(q2));
        macro_rules! arr {
            ($v:expr) => {{
                let mut a = [0.0; GROUP];
                $v.store(&mut a);
                a
            }};
        }
        end.x.store(&mut poses[0][k..]);
        end.y.store(&mut poses[1][k..]);
        end.sin.store(&mut poses[2][k..]);
        end.cos.store(&mut poses[3][k..]);
        let (sin, cos, i2) = (arr!(end.sin), arr!(end.cos), arr!(i2));
        let (q1, q2, energy) = (arr!(q1), arr!(q2), arr!(energy));
        // The heading advances as the scalar step's `heading += turn`.
        let head = [end.x, end.y, heading_0.add(turn), wr, wl, speed, yaw_rate, i1];
        if S::W == GROUP {
            let mut rows = robots.each_mut().map(|(s, _)| (**s).head_mut());
            S::untranspose(&head, &mut rows);
        } else {
            let mut rows = [[0.0; GROUP]; 8];
            for (row, v) in rows.iter_mut().zip(&head) {
                v.store(row);
            }
            let head = rows;
            for i in 0..S::W {
                *robots[k + i].0.head_mut() = std::array::from_fn(|j| head[j][i]);
            }
        }
        for i in 0..S::W {
            let (s, sc) = &mut robots[k + i];
            **sc = (sin[i], cos[i]);
            s.current_left = i2[i];
            out[k + i] = StepElectrics { charge_right: q1[i], charge_left: q2[i], energy: energy[i] };
        }
    }

    /// The scalar `substep` on lanes.
    #[inline(always)]
    fn substep_lanes<S: Lane>(&self, c: Carry<S>, k: &Period<S>) -> Carry<S> {
        let pc = &self.paired;
        let (cv, cy) = (self.coriolis_speed, self.coriolis_yaw);
        macro_rules! rot {
            ($d:expr) => {{
                let (sd, cd) = small_sin_cos($d);
                (k.sin0.mul(cd).add(k.cos0.mul(sd)), k.cos0.mul(cd).sub(k.sin0.mul(sd)))
            }};
        }
        // The inertial couplings (a m1 Ω²/m, −a m1 V Ω/J): (cv Ω) Ω and (cy V) Ω.
        macro_rules! coupling {
            ($z:expr) => {
                [$z[0][1].scale(cv).mul($z[0][1]), $z[0][0].scale(cy).mul($z[0][1])]
            };
        }
        let Carry { z, x, y, sin: sn, cos: cs } = c;
        let v_u = z[0][0];
        let n_u = coupling!(z);
        let e = pprop(&pc.e_half, &z);
        let z_a = pstage(&e, &pc.p_half_col, &n_u, &k.half);
        let n_a = coupling!(z_a);
        let z_b = pstage(&e, &pc.p_half_col, &n_a, &k.half);
        let n_b = coupling!(z_b);
        let n_bu = [n_b[0].scale(2.0).sub(n_u[0]), n_b[1].scale(2.0).sub(n_u[1])];
        let z_c = pstage(&pprop(&pc.e_half, &z_a), &pc.p_half_col, &n_bu, &k.half);
        let n_c = coupling!(z_c);
        let ef = pprop(&pc.e_full, &z);
        let sab = [n_a[0].add(n_b[0]), n_a[1].add(n_b[1])];
        macro_rules! zn {
            ($r:expr, $b:expr) => {
                ef[$r][$b]
                    .add(n_u[$b].scale(pc.f1_col[$r][$b]))
                    .add(sab[$b].scale(pc.f2_col[$r][$b]))
                    .add(n_c[$b].scale(pc.f3_col[$r][$b]))
                    .add(k.full[$r][$b])
            };
        }
        let z_n = [[zn!(0, 0), zn!(0, 1)], [zn!(1, 0), zn!(1, 1)], [zn!(2, 0), zn!(2, 1)]];
        let (s_a, c_a) = rot!(z_a[2][1]);
        let (s_b, c_b) = rot!(z_b[2][1]);
        let (s_c, c_c) = rot!(z_c[2][1]);
        let h6 = self.h * (1.0 / 6.0);
        let (va, vb, vc) = (z_a[0][0], z_b[0][0], z_c[0][0]);
        // x + h6 (v_u cos + 2 (v_a c_a + v_b c_b) + v_c c_c), and the same in sin for y.
        let x = x.add(v_u.mul(cs).add(va.mul(c_a).add(vb.mul(c_b)).scale(2.0)).add(vc.mul(c_c)).scale(h6));
        let y = y.add(v_u.mul(sn).add(va.mul(s_a).add(vb.mul(s_b)).scale(2.0)).add(vc.mul(s_c)).scale(h6));
        let (sin, cos) = rot!(z_n[2][1]);
        Carry { z: z_n, x, y, sin, cos }
    }
}

/// The group's periods on `S` registers.
#[inline(always)]
fn kernel<S: Lane>(
    stepper: &DriveStepper,
    robots: &mut Robots<'_>,
    u: &[DriveInput; GROUP],
    out: &mut [StepElectrics; GROUP],
    poses: &mut GroupPoses,
) {
    let mut k = 0;
    while k < GROUP {
        stepper.period_lanes::<S>(robots, u, out, poses, k);
        k += S::W;
    }
}

crate::simd::lane_kernels!(kernel => kernel_avx, kernel_avx512(
    stepper: &DriveStepper,
    robots: &mut Robots<'_>,
    u: &[DriveInput; GROUP],
    out: &mut [StepElectrics; GROUP],
    poses: &mut GroupPoses,
));

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::DriveParams;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    type Case = (DriveState, (Real, Real), DriveInput);

    fn random_cases(rng: &mut ChaCha8Rng, n: usize) -> Vec<Case> {
        (0..n)
            .map(|_| {
                let heading: Real = rng.random_range(-4.0..4.0);
                let s = DriveState {
                    x: rng.random_range(-5.0..5.0),
                    y: rng.random_range(-5.0..5.0),
                    heading,
                    wheel_angle_right: rng.random_range(-100.0..100.0),
                    wheel_angle_left: rng.random_range(-100.0..100.0),
                    speed: rng.random_range(-3.0..3.0),
                    // Up to 30 rad/s, so that some heading increments leave the series' range.
                    yaw_rate: rng.random_range(-30.0..30.0) * rng.random::<Real>().powi(3),
                    current_right: rng.random_range(-10.0..10.0),
                    current_left: rng.random_range(-10.0..10.0),
                };
                // Voltages inside and beyond the battery's.
                let u = DriveInput {
                    voltage_right: rng.random_range(-30.0..30.0),
                    voltage_left: rng.random_range(-30.0..30.0),
                };
                (s, heading.sin_cos(), u)
            })
            .collect()
    }

    fn check(stepper: &DriveStepper, level: SimdLevel, seed: u64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut cases = random_cases(&mut rng, 64 * GROUP);
        let mut expected = cases.clone();
        let scalar: Vec<StepElectrics> = expected.iter_mut().map(|(s, sc, u)| stepper.step(s, sc, *u)).collect();
        for (g, group) in cases.chunks_exact_mut(GROUP).enumerate() {
            let u: [DriveInput; GROUP] = std::array::from_fn(|i| group[i].2);
            let mut it = group.iter_mut();
            let mut robots = std::array::from_fn(|_| {
                let (s, sc, _) = it.next().unwrap();
                (s, sc)
            });
            let mut out = [StepElectrics::default(); GROUP];
            let mut poses = [[Real::NAN; GROUP]; 4];
            stepper.step_group_at(level, &mut robots, &u, &mut out, &mut poses);
            for (i, e) in out.iter().enumerate() {
                let want = &scalar[g * GROUP + i];
                let bits = |e: &StepElectrics| [e.charge_right, e.charge_left, e.energy].map(Real::to_bits);
                assert_eq!(bits(e), bits(want), "{level:?}: electrics of robot {i} of group {g}");
                let (s, sc, _) = &expected[g * GROUP + i];
                let pose = [poses[0][i], poses[1][i], poses[2][i], poses[3][i]].map(Real::to_bits);
                assert_eq!(pose, [s.x, s.y, sc.0, sc.1].map(Real::to_bits), "{level:?}: pose of robot {i}");
            }
        }
        for (k, (got, want)) in cases.iter().zip(&expected).enumerate() {
            assert_eq!(
                got.0.to_array().map(Real::to_bits),
                want.0.to_array().map(Real::to_bits),
                "{level:?}: state of robot {k}"
            );
            assert_eq!(
                (got.1.0.to_bits(), got.1.1.to_bits()),
                (want.1.0.to_bits(), want.1.1.to_bits()),
                "{level:?}: (sin, cos) of robot {k}"
            );
        }
    }

    /// Every SIMD level this CPU has gives each robot exactly the scalar step's state,
    /// heading cache and electrics, bit for bit, on random states and voltages (saturated
    /// ones and heading increments beyond the series' range included), for both motor models,
    /// several substep counts, friction, and the reference stepper.
    #[test]
    fn groups_equal_the_scalar_step_bit_for_bit() {
        let p = DriveParams::default();
        let steppers = [
            DriveStepper::new(p, 0.01, 1),
            DriveStepper::new(p, 0.01, 3),
            DriveStepper::new(DriveParams { reduced: true, ..p }, 0.01, 1),
            DriveStepper::new(DriveParams { viscous_friction: 0.02, inductance: 0.05, ..p }, 0.02, 2),
            DriveStepper::reference(p, 0.01, 1e-3),
        ];
        let levels: Vec<SimdLevel> = SimdLevel::ALL.into_iter().filter(|l| l.is_supported()).collect();
        assert!(levels.contains(&SimdLevel::Scalar));
        for (k, stepper) in steppers.iter().enumerate() {
            for &level in &levels {
                check(stepper, level, k as u64);
            }
        }
    }
}
