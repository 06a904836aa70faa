//! CartPole-v1's accelerations, generic over the SIMD lane type: one env per lane.
//!
//! The scalar step ([`Task::step`](crate::tasks::Task::step)) is this code's `f64` instance,
//! so a group stepped on lanes gives each env the scalar result bit for bit at every SIMD
//! level (plain IEEE operations in gymnasium's order, no fused multiply-add: [`crate::simd`]).

use super::task::CartPoleEnv;
use super::task::constants::*;
use crate::math::{Real, SIN_COS_SMALL_MAX, sin_cos_small_lanes};
use crate::simd::{Lane, SimdLevel};
use crate::tasks::{EndCode, StepItem, Transition};

/// Envs per group: the batch's.
pub(crate) const GROUP: usize = crate::tasks::STEP_GROUP;

/// gymnasium's `(thetaacc, xacc)` from the force, θ̇ and θ's sine and cosine, operation for
/// operation.
#[inline(always)]
pub(crate) fn accelerations<L: Lane>(force: L, theta_dot: L, sintheta: L, costheta: L) -> (L, L) {
    let c = L::splat;
    let temp = force.add(c(POLEMASS_LENGTH).mul(theta_dot.mul(theta_dot)).mul(sintheta)).div(c(TOTAL_MASS));
    let den = c(LENGTH).mul(c(4.0 / 3.0).sub(c(MASS_POLE).mul(costheta.mul(costheta)).div(c(TOTAL_MASS))));
    let thetaacc = c(GRAVITY).mul(sintheta).sub(costheta.mul(temp)).div(den);
    let xacc = temp.sub(c(POLEMASS_LENGTH).mul(thetaacc).mul(costheta).div(c(TOTAL_MASS)));
    (thetaacc, xacc)
}

/// The accelerations of [`GROUP`] envs, `L::W` at a time, into `out` (θ̈ then ẍ).
#[inline(always)]
fn kernel<L: Lane>(
    force: &[Real; GROUP],
    theta_dot: &[Real; GROUP],
    theta: &[Real; GROUP],
    out: &mut [[Real; GROUP]; 2],
) {
    let mut k = 0;
    while k < GROUP {
        let (sin, cos) = sin_cos_small_lanes(L::load(&theta[k..]));
        let (a, b) = accelerations(L::load(&force[k..]), L::load(&theta_dot[k..]), sin, cos);
        a.store(&mut out[0][k..]);
        b.store(&mut out[1][k..]);
        k += L::W;
    }
}

/// The accelerations of a group on SSE2's lanes when `level` has them (at AVX and above the
/// whole step runs on lanes, [`step_group_avx`]), else one env at a time, each env's exactly
/// as [`accelerations`] with [`sin_cos_small`](crate::math::sin_cos_small) gives them alone.
/// False, with nothing written, when some `|θ|` exceeds the polynomial's range (the pole has
/// fallen far past gymnasium's 12°, or the state was set so): then the envs step one by one.
#[inline]
pub(crate) fn group_accelerations(
    level: SimdLevel,
    force: &[Real; GROUP],
    theta_dot: &[Real; GROUP],
    theta: &[Real; GROUP],
    out: &mut [[Real; GROUP]; 2],
) -> bool {
    if theta.iter().any(|t| t.abs() > SIN_COS_SMALL_MAX) {
        return false;
    }
    match level {
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Sse2 | SimdLevel::Avx | SimdLevel::Avx512 => {
            kernel::<crate::simd::Sse2x2>(force, theta_dot, theta, out)
        }
        _ => kernel::<Real>(force, theta_dot, theta, out),
    }
    true
}

/// CartPole-v1's whole step of a group on AVX, each env's bit for bit as the scalar step
/// (gymnasium's accelerations, then its Euler update, the episode's maxima, the observation
/// and the end), with four envs on the four lanes. The states are loaded as rows and turned
/// into columns (x, ẋ, θ, θ̇ of four envs) by AVX's shuffles, stepped there and turned back;
/// each observation is its new state rounded to f32 by one conversion; the largest |x| and |θ|
/// are raised by one `max` of the pair, as `f64::max` raises them. Both halves' accelerations
/// are computed before either half is updated, so that their chains of dependent divisions
/// overlap. False, with nothing written, when some `|θ|` exceeds the sine's polynomial range
/// (as [`group_accelerations`]): then the envs step one by one.
///
/// With only the accelerations on lanes, moving each env's numbers in and out for the scalar
/// update was most of the group's cost: 105 instructions an env (callgrind, random actions),
/// 75 this way.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
pub(crate) fn step_group_avx(items: &mut [StepItem<'_, CartPoleEnv>; GROUP], out: &mut [Transition; GROUP]) -> bool {
    use crate::simd::Avx4;
    use std::arch::x86_64::*;
    let rows: [__m256d; GROUP] = std::array::from_fn(|i| {
        let s = &items[i].env.state;
        // SAFETY: `s` is four f64.
        unsafe { _mm256_loadu_pd(s.as_ptr()) }
    });
    let cols = [transpose([rows[0], rows[1], rows[2], rows[3]]), transpose([rows[4], rows[5], rows[6], rows[7]])];
    let abs = |v: __m256d| _mm256_andnot_pd(_mm256_set1_pd(-0.0), v);
    let limit = _mm256_set1_pd(SIN_COS_SMALL_MAX);
    if cols.iter().any(|c| _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(abs(c[2]), limit)) != 0) {
        return false;
    }
    // gymnasium's force, `force_mag` for action 1 and `-force_mag` else, selected per lane:
    // with random actions a branch per env would go the wrong way every other time.
    let act: [f32; GROUP] = std::array::from_fn(|i| items[i].action[0]);
    let push = |h: usize| {
        let a = _mm256_cvtps_pd(_mm_setr_ps(act[4 * h], act[4 * h + 1], act[4 * h + 2], act[4 * h + 3]));
        let one = _mm256_cmp_pd::<_CMP_EQ_OQ>(a, _mm256_set1_pd(1.0));
        Avx4::from_raw(_mm256_blendv_pd(_mm256_set1_pd(-FORCE_MAG), _mm256_set1_pd(FORCE_MAG), one))
    };
    let tau = _mm256_set1_pd(TAU);
    let euler = |v: __m256d, d: __m256d| _mm256_add_pd(v, _mm256_mul_pd(tau, d));
    let (x_lim, th_lim) = (_mm256_set1_pd(X_THRESHOLD), _mm256_set1_pd(THETA_THRESHOLD));
    let (x_neg, th_neg) = (_mm256_set1_pd(-X_THRESHOLD), _mm256_set1_pd(-THETA_THRESHOLD));
    // Both halves' accelerations before either's update, so that their chains of dependent
    // divisions run side by side.
    let acc = [0, 1].map(|h| {
        let (sin, cos) = sin_cos_small_lanes(Avx4::from_raw(cols[h][2]));
        accelerations(push(h), Avx4::from_raw(cols[h][3]), sin, cos)
    });
    for (h, ([x, x_dot, theta, theta_dot], (thetaacc, xacc))) in cols.into_iter().zip(acc).enumerate() {
        let next =
            [euler(x, x_dot), euler(x_dot, xacc.raw()), euler(theta, theta_dot), euler(theta_dot, thetaacc.raw())];
        // gymnasium's comparisons as written, ordered (false for NaN).
        let fell = _mm256_or_pd(
            _mm256_or_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(next[0], x_neg), _mm256_cmp_pd::<_CMP_GT_OQ>(next[0], x_lim)),
            _mm256_or_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(next[2], th_neg), _mm256_cmp_pd::<_CMP_GT_OQ>(next[2], th_lim)),
        );
        let fell = _mm256_movemask_pd(fell);
        for (j, row) in transpose(next).into_iter().enumerate() {
            let StepItem { env, obs, .. } = &mut items[4 * h + j];
            let obs = obs.first_chunk_mut::<4>().expect("a row of four");
            let a = abs(row);
            let pair = _mm_unpacklo_pd(_mm256_castpd256_pd128(a), _mm256_extractf128_pd::<1>(a));
            // SAFETY: four f64 of the state, two of the maxima, four f32 of the row.
            unsafe {
                _mm256_storeu_pd(env.state.as_mut_ptr(), row);
                _mm_storeu_ps(obs.as_mut_ptr(), _mm256_cvtpd_ps(row));
                let m = _mm_loadu_pd(env.max_abs.as_ptr());
                // `m.max(pair)`: MAXPD gives its second operand when either is NaN, and
                // `f64::max` the one that is not NaN.
                let raised = _mm_blendv_pd(_mm_max_pd(pair, m), pair, _mm_cmpunord_pd(m, m));
                _mm_storeu_pd(env.max_abs.as_mut_ptr(), raised);
            }
            env.steps += 1;
            let end = if fell >> j & 1 != 0 { EndCode::terminated(1) } else { EndCode::RUNNING };
            out[4 * h + j] = Transition { reward: 1.0, end };
        }
    }
    true
}

/// Four rows of four reals as four columns: lane `i` of column `j` is row `i`'s `j`-th value
/// (its own inverse). The values are moved, never rounded.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn transpose(r: [std::arch::x86_64::__m256d; 4]) -> [std::arch::x86_64::__m256d; 4] {
    use std::arch::x86_64::*;
    // SAFETY: only called from functions compiled for AVX (`step_group_avx`).
    unsafe {
        let t0 = _mm256_unpacklo_pd(r[0], r[1]);
        let t1 = _mm256_unpackhi_pd(r[0], r[1]);
        let t2 = _mm256_unpacklo_pd(r[2], r[3]);
        let t3 = _mm256_unpackhi_pd(r[2], r[3]);
        [
            _mm256_permute2f128_pd::<0x20>(t0, t2),
            _mm256_permute2f128_pd::<0x20>(t1, t3),
            _mm256_permute2f128_pd::<0x31>(t0, t2),
            _mm256_permute2f128_pd::<0x31>(t1, t3),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::sin_cos_small;
    use crate::tasks::Task;
    use crate::tasks::cartpole::{CartPoleConfig, CartPoleTask};
    use rand::{Rng, SeedableRng};

    /// An env in state `s` with the largest |x| and |θ| so far `m` and `steps` steps taken.
    fn env(s: [Real; 4], m: [Real; 2], steps: u64) -> CartPoleEnv {
        let mut e = CartPoleEnv::default();
        e.state = s;
        e.max_abs = m;
        e.steps = steps;
        e
    }

    /// Everything a step leaves, as bits.
    fn bits(e: &CartPoleEnv, obs: &[f32], tr: &Transition) -> (Vec<u64>, u64, Vec<u32>, u32, u8) {
        let s = e.state.iter().chain(&e.max_abs).map(|v| v.to_bits()).collect();
        (s, e.steps, obs.iter().map(|v| v.to_bits()).collect(), tr.reward.to_bits(), tr.end.0)
    }

    /// The whole group step on AVX leaves each env, its observation row and its transition as
    /// the scalar `step` does, bit for bit: random states across the thresholds (x at ±2.4,
    /// θ at ±12°, so that some envs fall and some stay), both actions, NaN velocities (a NaN
    /// state, which the polynomial passes through and `f64::max` passes over), states lying
    /// exactly on the thresholds after the update, and maxima above and below the new |x| and
    /// |θ|, and NaN. A group with some |θ| past the polynomial's range is refused with
    /// nothing written.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx_group_step_is_the_scalar_step() {
        if !SimdLevel::Avx.is_supported() {
            eprintln!("this CPU has no AVX: the AVX group step is not run here");
            return;
        }
        let task = CartPoleTask::new(
            <CartPoleConfig as crate::registry::TaskConfig>::from_table(&toml::Table::new()).unwrap(),
        );
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut draws = crate::tasks::EnvRng::seed_from_u64(0);
        let (mut fell, mut ran) = (0, 0);
        for trial in 0..4000 {
            let mut envs: Vec<CartPoleEnv> = (0..GROUP)
                .map(|_| {
                    let s = [
                        rng.random_range(-2.5..2.5),
                        rng.random_range(-4.0..4.0),
                        rng.random_range(-0.3..0.3),
                        rng.random_range(-4.0..4.0),
                    ];
                    let m = [rng.random_range(0.0..2.5), rng.random_range(0.0..0.25)];
                    env(s, m, rng.random_range(0..500))
                })
                .collect();
            match trial % 5 {
                // x and θ land exactly on their thresholds, on either side.
                1 => {
                    envs[3].state = [X_THRESHOLD, 0.0, -THETA_THRESHOLD, 0.0];
                    envs[4].state = [-X_THRESHOLD, 0.0, THETA_THRESHOLD, 0.0];
                }
                2 => envs[5].state[1] = Real::NAN,
                3 => envs[6].state[3] = Real::NAN,
                // Maxima no step leaves, which `f64::max` replaces.
                4 => envs[1].max_abs = [Real::NAN, Real::NAN],
                _ => {}
            }
            let acts: Vec<[f32; 1]> = (0..GROUP).map(|_| [if rng.random() { 1.0 } else { 0.0 }]).collect();
            let mut scalar = envs.clone();
            let mut obs_scalar = [[0.0f32; 4]; GROUP];
            let want: Vec<_> = (0..GROUP)
                .map(|i| {
                    let tr = task.step(&mut scalar[i], &mut draws, &acts[i], &mut obs_scalar[i]);
                    bits(&scalar[i], &obs_scalar[i], &tr)
                })
                .collect();
            let mut obs = vec![[f32::NAN; 4]; GROUP];
            let mut rngs: Vec<_> = (0..GROUP).map(|_| crate::tasks::EnvRng::seed_from_u64(0)).collect();
            let mut items: Vec<StepItem<'_, CartPoleEnv>> = envs
                .iter_mut()
                .zip(&mut rngs)
                .zip(&acts)
                .zip(&mut obs)
                .map(|(((env, rng), action), obs)| StepItem { env, rng, action, obs })
                .collect();
            let items: &mut [StepItem<'_, CartPoleEnv>; GROUP] = (&mut items[..]).try_into().unwrap();
            let mut out = [Transition { reward: Real::NAN as f32, end: EndCode(99) }; GROUP];
            // SAFETY: AVX is supported (checked above).
            assert!(unsafe { step_group_avx(items, &mut out) });
            for i in 0..GROUP {
                assert_eq!(bits(&envs[i], &obs[i], &out[i]), want[i], "trial {trial}, env {i}");
                fell += usize::from(out[i].end.is_termination());
                ran += 1;
            }
        }
        assert!(fell > ran / 20 && fell < ran / 2, "{fell} of {ran} fell: the thresholds are not exercised");

        let mut envs: Vec<CartPoleEnv> = (0..GROUP).map(|_| env([0.0, 0.0, 0.1, 0.0], [0.0; 2], 7)).collect();
        envs[2].state[2] = -0.31;
        let before: Vec<_> = envs.iter().map(|e| bits(e, &[], &Transition { reward: 0.0, end: EndCode(0) })).collect();
        let mut obs = vec![[f32::NAN; 4]; GROUP];
        let mut rngs: Vec<_> = (0..GROUP).map(|_| crate::tasks::EnvRng::seed_from_u64(0)).collect();
        let mut items: Vec<StepItem<'_, CartPoleEnv>> = envs
            .iter_mut()
            .zip(&mut rngs)
            .zip(&mut obs)
            .map(|((env, rng), obs)| StepItem { env, rng, action: &[1.0], obs })
            .collect();
        let items: &mut [StepItem<'_, CartPoleEnv>; GROUP] = (&mut items[..]).try_into().unwrap();
        let mut out = [Transition { reward: 0.0, end: EndCode(99) }; GROUP];
        // SAFETY: as above.
        assert!(!unsafe { step_group_avx(items, &mut out) }, "θ = -0.31 is past the polynomial's range");
        let after: Vec<_> = envs.iter().map(|e| bits(e, &[], &Transition { reward: 0.0, end: EndCode(0) })).collect();
        assert_eq!(before, after, "nothing written");
        assert!(obs.iter().flatten().all(|v| v.is_nan()) && out.iter().all(|t| t.end.0 == 99));
    }

    /// Every SIMD level this CPU has gives each env of a group the scalar accelerations bit for
    /// bit, over the angles an episode sees and past them; a group with an angle beyond the
    /// polynomial's range is left to the scalar step.
    #[test]
    fn group_accelerations_are_the_scalar_ones_at_every_level() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for level in SimdLevel::ALL.into_iter().filter(|l| l.is_supported()) {
            for _ in 0..2000 {
                let theta: [Real; GROUP] = std::array::from_fn(|_| rng.random_range(-0.3..=0.3));
                let theta_dot: [Real; GROUP] = std::array::from_fn(|_| rng.random_range(-4.0..4.0));
                let force: [Real; GROUP] = std::array::from_fn(|_| if rng.random() { FORCE_MAG } else { -FORCE_MAG });
                let mut out = [[Real::NAN; GROUP]; 2];
                assert!(group_accelerations(level, &force, &theta_dot, &theta, &mut out));
                for i in 0..GROUP {
                    let (s, c) = sin_cos_small(theta[i]);
                    let (a, b) = accelerations::<Real>(force[i], theta_dot[i], s, c);
                    assert_eq!(
                        (out[0][i].to_bits(), out[1][i].to_bits()),
                        (a.to_bits(), b.to_bits()),
                        "{}: env {i}",
                        level.name()
                    );
                }
            }
            let mut theta = [0.1; GROUP];
            theta[5] = -0.31;
            let mut out = [[Real::NAN; GROUP]; 2];
            assert!(!group_accelerations(level, &[FORCE_MAG; GROUP], &[0.0; GROUP], &theta, &mut out));
            assert!(out[0][0].is_nan(), "nothing written");
        }
    }
}
