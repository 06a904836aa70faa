//! The gyrowheel's derivative and RK4 step generic over the SIMD lane type: one robot per lane.
//!
//! The scalar model ([`derivative`](super::derivative), [`GyroStepper::step`]) is this code's
//! `f64` instance, so that [`step_group`] (eight robots, four at a time on AVX, eight on
//! AVX-512) gives each robot the scalar result bit for bit on any machine: the same IEEE
//! operations in the same order, no fused multiply-add (crate::simd). That includes the sines
//! and cosines, computed here by a polynomial of plain operations ([`sin_cos_lanes`]) instead of the
//! platform's `sin`.

// Index loops over the state's entries and the lanes read best in a numerical kernel.
#![allow(clippy::needless_range_loop)]

use super::generated::{forcing_lanes, mass_matrix_lanes};
use super::{GYRO_STATE_DIM, GyroInput, GyroIntegrator, GyroState, GyroStepper, ix};
use crate::math::Real;
use crate::math::sin_cos_lanes;
use crate::simd::{Lane, SimdLevel};

/// The per-robot values the lane kernel reads: the bodies (in `Bodies::lanes` order) and the
/// motors' (c_u, c_v, battery voltage, torque limit, precession friction).
#[derive(Clone, Copy)]
pub(crate) struct LaneModel<L> {
    pub(crate) bodies: [L; 18],
    pub(crate) motors: [L; 5],
}

impl GyroStepper {
    /// This robot's values for the lane kernel.
    pub(crate) fn lane_values(&self) -> ([Real; 18], [Real; 5]) {
        let p = &self.params;
        (self.bodies.lanes(), [p.c_u, p.c_v, p.battery_voltage, p.max_torque, p.precession_friction])
    }
}

/// Solves `M x = b` per lane for a symmetric positive definite 5×5 `M` by LDLᵀ.
#[inline(always)]
pub(crate) fn solve_spd5<L: Lane>(m: &[[L; 5]; 5], b: &[L; 5]) -> [L; 5] {
    let zero = L::splat(0.0);
    let mut l = [[zero; 5]; 5];
    let mut d = [zero; 5];
    for j in 0..5 {
        let mut dj = m[j][j];
        for k in 0..j {
            dj = dj.sub(l[j][k].mul(l[j][k]).mul(d[k]));
        }
        d[j] = dj;
        for i in j + 1..5 {
            let mut v = m[i][j];
            for k in 0..j {
                v = v.sub(l[i][k].mul(l[j][k]).mul(d[k]));
            }
            l[i][j] = v.div(dj);
        }
    }
    let mut y = *b;
    for i in 0..5 {
        for k in 0..i {
            y[i] = y[i].sub(l[i][k].mul(y[k]));
        }
    }
    for i in 0..5 {
        y[i] = y[i].div(d[i]);
    }
    for i in (0..5).rev() {
        for k in i + 1..5 {
            y[i] = y[i].sub(l[k][i].mul(y[k]));
        }
    }
    y
}

/// The derivative of the state per lane (see [`super::derivative`]).
#[inline(always)]
pub(crate) fn derivative<L: Lane>(m: &LaneModel<L>, s: &[L; GYRO_STATE_DIM], input: &[L; 2]) -> [L; GYRO_STATE_DIM] {
    let (s_lam, c_lam) = sin_cos_lanes(s[ix::LAM]);
    let (s_sigma, c_sigma) = sin_cos_lanes(s[ix::PHI].add(s[ix::ALPHA]));
    let (s_beta, c_beta) = sin_cos_lanes(s[ix::BETA]);
    let k = [s_lam, c_lam, s_sigma, c_sigma, s_beta, c_beta];
    let w = [s[7], s[8], s[9], s[10], s[11]];
    let mass = mass_matrix_lanes(&m.bodies, &k);
    let f = forcing_lanes(&m.bodies, &k, &w);
    // The motors' generalized forces (module docs of `gyrowheel`).
    let [c_u, c_v, battery, max_torque, friction] = m.motors;
    let i1 = m.bodies[15];
    let voltage = clamp(input[0], battery);
    let torque = clamp(input[1], max_torque);
    let q_alpha = i1.mul(c_u.mul(voltage).add(c_v.mul(i1).mul(w[3]))).neg();
    let q_beta = torque.sub(friction.mul(w[4]));
    let acc = solve_spd5(&mass, &[f[0], f[1], f[2], f[3].add(q_alpha), f[4].add(q_beta)]);
    let (s_psi, c_psi) = sin_cos_lanes(s[ix::PSI]);
    let v = m.bodies[0].mul(w[2]);
    [v.mul(c_psi), v.mul(s_psi), w[0], w[1], w[2], w[3], w[4], acc[0], acc[1], acc[2], acc[3], acc[4]]
}

/// `x` limited to ± `limit`: `if x >= −limit { x } else { −limit }`, then the same above.
#[inline(always)]
fn clamp<L: Lane>(x: L, limit: L) -> L {
    let lo = limit.neg();
    let x = L::select(x.ge(lo), x, lo);
    L::select(x.le(limit), x, limit)
}

/// One classical RK4 step of length `h` per lane.
#[inline(always)]
pub(crate) fn rk4<L: Lane>(m: &LaneModel<L>, s: &mut [L; GYRO_STATE_DIM], input: &[L; 2], h: Real) {
    let axpy = |s: &[L; GYRO_STATE_DIM], a: Real, k: &[L; GYRO_STATE_DIM]| {
        let mut o = *s;
        for i in 0..GYRO_STATE_DIM {
            o[i] = o[i].add(L::splat(a).mul(k[i]));
        }
        o
    };
    let k1 = derivative(m, s, input);
    let k2 = derivative(m, &axpy(s, 0.5 * h, &k1), input);
    let k3 = derivative(m, &axpy(s, 0.5 * h, &k2), input);
    let k4 = derivative(m, &axpy(s, h, &k3), input);
    let h6 = L::splat(h / 6.0);
    let two = L::splat(2.0);
    for i in 0..GYRO_STATE_DIM {
        s[i] = s[i].add(h6.mul(k1[i].add(two.mul(k2[i])).add(two.mul(k3[i])).add(k4[i])));
    }
}

/// Robots stepped together by [`step_group`].
pub const GROUP: usize = 8;

/// One robot of a group: its stepper, state and input.
pub struct GroupRobot<'a> {
    /// Its parameters and integrator (every robot of a group integrates alike).
    pub stepper: &'a GyroStepper,
    /// Its state, advanced in place.
    pub state: &'a mut GyroState,
    /// Its input over the period.
    pub input: GyroInput,
}

/// Advances [`GROUP`] robots by `dt`, each exactly as [`GyroStepper::step`] would, on the
/// widest lanes `level` offers (the reference integrator runs robot by robot).
pub fn step_group(robots: &mut [GroupRobot<'_>; GROUP], dt: Real, level: SimdLevel) {
    assert!(level.is_supported(), "this CPU has no {} instructions", level.name());
    let substeps = match robots[0].stepper.integrator {
        GyroIntegrator::Rk4 { substeps } => substeps.max(1),
        GyroIntegrator::Reference { .. } => 0,
    };
    let uniform = robots.iter().all(|r| r.stepper.integrator == robots[0].stepper.integrator);
    if substeps == 0 || !uniform || level == SimdLevel::Scalar {
        for r in robots.iter_mut() {
            r.stepper.step(r.state, &r.input, dt);
        }
        return;
    }
    match level {
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Sse2 => kernel::<crate::simd::Sse2x2>(robots, dt, substeps),
        // SAFETY: the level is supported (asserted above).
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx => unsafe { kernel_avx(robots, dt, substeps) },
        // SAFETY: the level is supported (asserted above).
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx512 => unsafe { kernel_avx512(robots, dt, substeps) },
        _ => unreachable!("scalar is handled above; unsupported levels were refused"),
    }
}

/// The group's periods on `L` registers, `L::W` robots at a time.
#[inline(always)]
fn kernel<L: Lane>(robots: &mut [GroupRobot<'_>; GROUP], dt: Real, substeps: u32) {
    let h = dt / substeps as Real;
    let mut k = 0;
    while k < GROUP {
        let w = L::W.min(GROUP - k);
        // Lane j holds robot k + j (unused lanes of a narrower tail compute on zeros... never:
        // GROUP is a multiple of every lane width).
        let mut bodies = [[0.0; 8]; 18];
        let mut motors = [[0.0; 8]; 5];
        let mut state = [[0.0; 8]; GYRO_STATE_DIM];
        let mut inputs = [[0.0; 8]; 2];
        for j in 0..w {
            let r = &robots[k + j];
            let (b, m) = r.stepper.lane_values();
            for i in 0..18 {
                bodies[i][j] = b[i];
            }
            for i in 0..5 {
                motors[i][j] = m[i];
            }
            for i in 0..GYRO_STATE_DIM {
                state[i][j] = r.state[i];
            }
            inputs[0][j] = r.input.voltage;
            inputs[1][j] = r.input.torque;
        }
        let model = LaneModel {
            bodies: std::array::from_fn(|i| L::load(&bodies[i])),
            motors: std::array::from_fn(|i| L::load(&motors[i])),
        };
        let mut s: [L; GYRO_STATE_DIM] = std::array::from_fn(|i| L::load(&state[i]));
        let input = [L::load(&inputs[0]), L::load(&inputs[1])];
        for _ in 0..substeps {
            rk4(&model, &mut s, &input, h);
        }
        let mut out = [[0.0; 8]; GYRO_STATE_DIM];
        for i in 0..GYRO_STATE_DIM {
            s[i].store(&mut out[i]);
        }
        for j in 0..w {
            for i in 0..GYRO_STATE_DIM {
                robots[k + j].state[i] = out[i][j];
            }
        }
        k += L::W;
    }
}

crate::simd::lane_kernels!(kernel => kernel_avx, kernel_avx512(
    robots: &mut [GroupRobot<'_>; GROUP],
    dt: Real,
    substeps: u32,
));

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::gyrowheel::{GyroParams, steady_state};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Every SIMD level this CPU has steps each robot of a group exactly as its own scalar
    /// step, bit for bit, with robots of different parameters, states and inputs.
    #[test]
    fn step_group_is_the_scalar_step_at_every_level() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let steppers: Vec<GyroStepper> = (0..GROUP)
            .map(|_| {
                let p = GyroParams {
                    m2: rng.random_range(3.0..5.0),
                    rotor_speed: rng.random_range(500.0..700.0),
                    ..GyroParams::proposed()
                };
                GyroStepper::new(p, GyroIntegrator::Rk4 { substeps: 5 })
            })
            .collect();
        for level in SimdLevel::ALL.into_iter().filter(|l| l.is_supported()) {
            for _ in 0..20 {
                let states: Vec<GyroState> = (0..GROUP)
                    .map(|_| {
                        let mut s = steady_state(rng.random_range(-4.0..4.0), rng.random_range(-3.0..3.0));
                        s[ix::LAM] = rng.random_range(-0.3..0.3);
                        s[ix::BETA] = rng.random_range(-0.5..0.5);
                        s[ix::W_BETA] = rng.random_range(-5.0..5.0);
                        s[ix::ALPHA] = rng.random_range(-50.0..50.0);
                        s
                    })
                    .collect();
                let inputs: Vec<GyroInput> = (0..GROUP)
                    .map(|_| GyroInput {
                        voltage: rng.random_range(-30.0..30.0),
                        torque: rng.random_range(-25.0..25.0),
                    })
                    .collect();
                let mut want = states.clone();
                for k in 0..GROUP {
                    steppers[k].step(&mut want[k], &inputs[k], 0.01);
                }
                let mut got = states.clone();
                {
                    let mut it = got.iter_mut();
                    let mut robots: [GroupRobot<'_>; GROUP] = std::array::from_fn(|k| GroupRobot {
                        stepper: &steppers[k],
                        state: it.next().unwrap(),
                        input: inputs[k],
                    });
                    step_group(&mut robots, 0.01, level);
                }
                for k in 0..GROUP {
                    for i in 0..GYRO_STATE_DIM {
                        assert_eq!(got[k][i].to_bits(), want[k][i].to_bits(), "{}: robot {k}, entry {i}", level.name());
                    }
                }
            }
        }
    }
}
