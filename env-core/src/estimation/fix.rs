//! The position fix from one beacon, (4.11) corrected.

use crate::math::{Real, Vec2};

/// The position of A from one beacon at `beacon` (m), seen at bearing `alpha` (rad, from the
/// robot's axis) changing at `alpha_rate` (rad/s), with the measured wheel-centre speeds
/// `(V_rS, V_lS)` (m/s), heading `phi` (rad) and half-track `half_track` (m), (4.11) with the
/// digest's correction (erratum 31):
///
/// `ρ = (V_rS + V_lS) l sin α / ((V_rS − V_lS) + 2l α̇)`,
/// `x = x_B − ρ cos(φ + α)`, `y = y_B − ρ sin(φ + α)`
///
/// (`ρ` is the range: the line of sight turns at `α̇ + Ω = V sin α / ρ`). As printed, with
/// `+ρ`, the fix lands on the far side of the beacon, metres off. `None` when the bearing
/// does not move relative to the motion (the beacon dead ahead or the robot still).
pub fn fix_from_one_beacon(
    beacon: Vec2,
    alpha: Real,
    alpha_rate: Real,
    v_right: Real,
    v_left: Real,
    phi: Real,
    half_track: Real,
) -> Option<Vec2> {
    let den = (v_right - v_left) + 2.0 * half_track * alpha_rate;
    let num = (v_right + v_left) * half_track * alpha.sin();
    if den.abs() <= 1e-12 * (num.abs() + 1.0) {
        return None;
    }
    let rho = num / den;
    let (s, c) = (phi + alpha).sin_cos();
    Some(Vec2::new(beacon.x - rho * c, beacon.y - rho * s))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact for noiseless data (the digest: 4e-8 m); the printed sign errs by metres.
    #[test]
    fn the_corrected_fix_is_exact_for_noiseless_data() {
        let l = 0.17;
        for (x, y, phi, v, w, bx, by) in [
            (0.3, -0.2, 0.4, 1.0, 0.5, 3.0, 1.0),
            (-1.0, 2.0, -2.0, 0.6, -1.2, 0.5, -0.5),
            (5.0, 5.0, 3.0, 1.5, 0.0, 2.0, 7.0),
        ] {
            let (vr, vl) = (v + w * l, v - w * l);
            let b = Vec2::new(bx, by);
            let d = b - Vec2::new(x, y);
            let rho = d.norm();
            let alpha = d.angle() - phi;
            // α̇ = V sin α / ρ − Ω for a fixed beacon.
            let alpha_rate = v * alpha.sin() / rho - w;
            let p = fix_from_one_beacon(b, alpha, alpha_rate, vr, vl, phi, l).unwrap();
            assert!((p.x - x).abs() < 1e-9 && (p.y - y).abs() < 1e-9, "{p:?} vs ({x}, {y})");
            let printed = Vec2::new(2.0 * b.x - p.x, 2.0 * b.y - p.y);
            assert!((printed - Vec2::new(x, y)).norm() > 1.0, "the printed + lands 2ρ away");
        }
    }
}
