//! High-accuracy reference integration, for checking the fast integrators.

use crate::math::Real;
use crate::models::{DRIVE_STATE_DIM, DriveInput, DriveParams, DriveState, consistent_currents, derivative};

/// Classical fixed-step RK4 of `ẏ = f(y)` over `steps` steps of size `h`.
pub fn rk4<const N: usize>(f: impl Fn(&[Real; N]) -> [Real; N], y0: [Real; N], h: Real, steps: usize) -> [Real; N] {
    let mut y = y0;
    let add = |y: &[Real; N], k: &[Real; N], s: Real| {
        let mut o = *y;
        for i in 0..N {
            o[i] += s * k[i];
        }
        o
    };
    for _ in 0..steps {
        let k1 = f(&y);
        let k2 = f(&add(&y, &k1, 0.5 * h));
        let k3 = f(&add(&y, &k2, 0.5 * h));
        let k4 = f(&add(&y, &k3, h));
        for i in 0..N {
            y[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
    }
    y
}

/// Integrates the drive model [`derivative`] from `state` over `duration` (s) at constant
/// voltages `u` with classical RK4 at a step no longer than `max_step` (s), which must be well
/// below the electrical time constant `L/R` (say `L/R / 50`) for reference accuracy.
pub fn drive_reference(
    p: &DriveParams,
    state: &DriveState,
    u: DriveInput,
    duration: Real,
    max_step: Real,
) -> DriveState {
    let steps = (duration / max_step).ceil().max(1.0) as usize;
    let h = duration / steps as Real;
    let f = |y: &[Real; DRIVE_STATE_DIM]| derivative(p, &DriveState::from_array(*y), u).to_array();
    let mut out = DriveState::from_array(rk4(f, state.to_array(), h, steps));
    consistent_currents(p, &mut out, u);
    out
}
