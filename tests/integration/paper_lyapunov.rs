//! §2.3 bounded solutions of (2.35): the Lyapunov-like function (2.46), its derivative (2.47),
//! and long runs for the sets of figs 2.8–2.12 (digest §1.4, table 3.B "long-term behaviour").

use env_core::analysis::dimensionless::{lyapunov, lyapunov_derivative, lyapunov_derivative_max, rhs};
use env_core::analysis::free_motion::long_run;
use env_core::analysis::rk4;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use wheelgym_tests::{FIG_SETS, assert_abs};

/// Integrates (2.35) at `u_σ = α` for `duration` (dimensionless) with RK4 step `h` (negative
/// to integrate backwards).
fn flow(xi: [f64; 4], tau: f64, nu: f64, alpha: f64, u_delta: f64, duration: f64, h: f64) -> [f64; 4] {
    let steps = (duration / h).abs().round() as usize;
    rk4(|x| rhs(x, tau, nu, alpha, u_delta), xi, h, steps)
}

/// (2.47) along trajectories (digest §1.4): at points of trajectories of (2.35) for the fig
/// sets, the derivative of (2.46) from a 4th-order central difference in time of V along the
/// RK4 solution (δ = 1e-3, RK4 step 1e-5) equals the closed form
/// `−2(ξ3² + ξ4²/ν) + 2αξ3`, and with `u_δ = 0.6` the extra `+2u_δξ4/ν` (1e-7 of the size of
/// the terms). Dropping the u_δ term would fail by far more.
#[test]
fn lyapunov_derivative_2_47_along_trajectories() {
    for (name, tau, nu, alpha) in FIG_SETS {
        for u_delta in [0.0, 0.6] {
            let mut xi = [alpha + 0.3, 0.4, -0.2, 0.5];
            for _ in 0..4 {
                xi = flow(xi, tau, nu, alpha, u_delta, 0.7, 1e-3);
                let delta = 1e-3;
                let v = |d: f64| lyapunov(&flow(xi, tau, nu, alpha, u_delta, d.abs(), 1e-5 * d.signum()), tau, nu);
                let fd = (8.0 * (v(delta) - v(-delta)) - (v(2.0 * delta) - v(-2.0 * delta))) / (12.0 * delta);
                let closed = lyapunov_derivative(&xi, nu, alpha, u_delta);
                let size = 2.0 * (xi[2] * xi[2] + xi[3] * xi[3] / nu)
                    + (2.0 * alpha * xi[2]).abs()
                    + (2.0 * u_delta * xi[3] / nu).abs();
                assert_abs(&format!("{name}, u_δ = {u_delta}: V' at {xi:?}"), fd, closed, 1e-7 * size);
                if u_delta != 0.0 {
                    let without = closed - 2.0 * u_delta * xi[3] / nu;
                    assert!((fd - without).abs() > 1e3 * 1e-7 * size, "{name}: the u_δ term must matter");
                }
            }
        }
    }
}

/// The bound of (2.47) (digest §1.4, erratum 18): at 20 000 random points and random
/// (τ, ν, α), the derivative of (2.46) along (2.35) at `u_δ = 0`, computed by the chain rule
/// from [`rhs`] (independently of the closed form), is at most α²/2 (up to 1e-12 of the
/// terms) and equals the closed form; the bound is attained on ξ3 = α/2, ξ4 = 0 whatever
/// ξ1, ξ2 — so V' is not negative far from the origin.
#[test]
fn lyapunov_derivative_bounded_by_alpha_squared_over_2() {
    let mut rng = ChaCha8Rng::seed_from_u64(2005);
    for _ in 0..20_000 {
        let tau = rng.random_range(0.01..2.0);
        let nu = rng.random_range(0.05..15.0);
        let alpha = rng.random_range(-20.0..20.0);
        let xi: [f64; 4] = std::array::from_fn(|_| rng.random_range(-30.0..30.0));
        let f = rhs(&xi, tau, nu, alpha, 0.0);
        let grad = [2.0 * xi[0], 2.0 * xi[1], 2.0 * tau * xi[2], 2.0 * tau / nu * xi[3]];
        let chain: f64 = (0..4).map(|i| grad[i] * f[i]).sum();
        let size: f64 = (0..4).map(|i| (grad[i] * f[i]).abs()).sum();
        assert!(chain <= lyapunov_derivative_max(alpha) + 1e-12 * size, "V' = {chain} > α²/2 at {xi:?}");
        assert_abs("chain rule vs (2.47)", chain, lyapunov_derivative(&xi, nu, alpha, 0.0), 1e-12 * size.max(1.0));
        let far = [xi[0] * 1e3, xi[1] * 1e3, 0.5 * alpha, 0.0];
        assert_abs(
            "V' on ξ3 = α/2, ξ4 = 0",
            lyapunov_derivative(&far, nu, alpha, 0.0),
            0.5 * alpha * alpha,
            1e-12 * alpha * alpha,
        );
    }
}

/// Bounded long runs and the limit cycles of figs 2.8–2.10 (digest §1.4 and table 3.B):
/// from four initial states (near (2.36), near the origin, and two far ones with V(0) up to
/// ~1.3·10³) each run of t̃ = 2500 (including the digest's t̃ = 500) stays bounded: V of (2.46) never
/// exceeds `max(1.01 V(0), 10 (α² + ν²))`. For figs 2.8–2.10 the run settles on a unique
/// symmetric limit cycle: over t̃ ∈ [2000, 2500] the successive ξ2 maxima agree to 1e-7
/// relative, the minima are their negatives (1e-7), and all initial states give the same
/// amplitude (1e-6). (Fig 2.8 converges slowly: at t̃ = 500 its maxima still drift by 1e-3.)
/// For figs 2.11–2.12 the maxima stay irregular (spread > 10 % of the mean), as the digest
/// reports.
#[test]
fn long_runs_bounded_and_limit_cycles() {
    for (i, (name, tau, nu, alpha)) in FIG_SETS.iter().copied().enumerate() {
        let starts = [
            [alpha + 0.01, 0.01, 0.0, 0.0],
            [0.1, -0.1, 0.1, 0.1],
            [20.0, -15.0, 10.0, -30.0],
            [-25.0, 25.0, -5.0, 5.0],
        ];
        let mut amplitudes = Vec::new();
        for xi0 in starts {
            let run = long_run(tau, nu, alpha, xi0, 2500.0, 2000.0);
            assert!(run.finite, "{name} from {xi0:?}: blow-up");
            let (vmax, ext) = (run.v_max, run.extrema);
            let bound = (1.01 * lyapunov(&xi0, tau, nu)).max(10.0 * (alpha * alpha + nu * nu));
            let (mean, sp) = ext.maxima_spread();
            eprintln!(
                "{name} from {xi0:?}: max V = {vmax:.3} (bound {bound:.1}), {} maxima, mean {mean:.9}, spread {sp:.2e}",
                ext.maxima.len()
            );
            assert!(vmax <= bound, "{name} from {xi0:?}: V reached {vmax} > {bound}");
            assert!(ext.maxima.len() >= 10, "{name}: the run oscillates ({} maxima)", ext.maxima.len());
            if i < 3 {
                assert!(sp <= 1e-7 * mean.abs(), "{name} from {xi0:?}: ξ2 maxima spread {sp:e} around {mean}");
                let (tmean, tsp) = ext.minima_spread();
                assert!(
                    tsp <= 1e-7 * mean.abs() && (tmean + mean).abs() <= 1e-7 * mean.abs(),
                    "{name}: asymmetric cycle, minima {tmean} ± {tsp:e} vs maxima {mean}"
                );
                amplitudes.push(mean);
            } else {
                assert!(
                    sp > 0.1 * mean.abs(),
                    "{name} from {xi0:?}: ξ2 maxima look periodic (spread {sp:e} around {mean})"
                );
            }
        }
        for a in &amplitudes {
            assert!((a - amplitudes[0]).abs() <= 1e-6 * amplitudes[0].abs(), "{name}: cycle amplitudes {amplitudes:?}");
        }
    }
}
