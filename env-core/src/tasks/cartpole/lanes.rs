//! CartPole-v1's accelerations, generic over the SIMD lane type: one env per lane.
//!
//! The scalar step ([`Task::step`](crate::tasks::Task::step)) is this code's `f64` instance,
//! so a group stepped on lanes gives each env the scalar result bit for bit at every SIMD
//! level (plain IEEE operations in gymnasium's order, no fused multiply-add: [`crate::simd`]).

use super::task::constants::*;
use crate::math::{Real, SIN_COS_SMALL_MAX, sin_cos_small_lanes};
use crate::simd::{Lane, SimdLevel};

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

/// The accelerations of a group on the widest lanes `level` offers, each env's exactly as
/// [`accelerations`] with [`sin_cos_small`](crate::math::sin_cos_small) gives them alone.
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
        SimdLevel::Sse2 => kernel::<crate::simd::Sse2x2>(force, theta_dot, theta, out),
        // SAFETY: the caller's level is supported.
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx => unsafe { kernel_avx(force, theta_dot, theta, out) },
        // SAFETY: the caller's level is supported.
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx512 => unsafe { kernel_avx512(force, theta_dot, theta, out) },
        _ => kernel::<Real>(force, theta_dot, theta, out),
    }
    true
}

crate::simd::lane_kernels!(kernel => kernel_avx, kernel_avx512(
    force: &[Real; GROUP],
    theta_dot: &[Real; GROUP],
    theta: &[Real; GROUP],
    out: &mut [[Real; GROUP]; 2],
));

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::sin_cos_small;
    use rand::{Rng, SeedableRng};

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
