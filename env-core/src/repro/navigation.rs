//! §4: navigation with beacons and the ruler law's closed loop (the digest's §1.7, §3.F).

use super::Sink;
use crate::analysis::navigation::{
    beacon_mapping_fractions, bisect_critical_ruler_distance, critical_ruler_distance, cubic_roots,
    dead_reckoning_vs_linear, ruler_loop_cubic, ruler_loop_linearization, virtual_ruler_rate,
};
use crate::math::Real;
use crate::models::DriveParams;

/// §4: the fix from one beacon (4.11), corrected, on noiseless data (the printed sign puts it
/// on the far side of the beacon), and the spline's curvature jumps at its joints (the paper
/// calls the spline of (4.3)–(4.5) C²; the digest's 6-beacon example).
pub(super) fn navigation(s: &mut Sink) {
    use crate::courses::{Course, Piece};
    use crate::estimation::fix_from_one_beacon;
    use crate::field::{Side, snake_route};
    use crate::math::Vec2;
    use crate::planning::{SplineShape, joint_curvature_jumps, route_waypoints, turning_points};

    let l = 0.17;
    let (x, y, phi, v, w, b) = (0.3, -0.2, 0.4, 1.0, 0.5, Vec2::new(3.0, 1.0));
    let d = b - Vec2::new(x, y);
    let (rho, alpha) = (d.norm(), d.angle() - phi);
    let alpha_rate = v * alpha.sin() / rho - w;
    let fix = fix_from_one_beacon(b, alpha, alpha_rate, v + w * l, v - w * l, phi, l)
        .unwrap_or(Vec2::new(Real::NAN, Real::NAN));
    let printed = Vec2::new(2.0 * b.x - fix.x, 2.0 * b.y - fix.y);
    s.value(
        "4",
        "(4.11)",
        "fix from one beacon, noiseless: its error (m)",
        Some((printed - Vec2::new(x, y)).norm()),
        0.0,
        (fix - Vec2::new(x, y)).norm(),
        1e-9,
    );

    let m: Vec<Vec2> = [(0.0, 0.0), (1.2, 0.1), (3.0, -0.1), (4.1, 0.2), (6.0, 0.0), (7.0, 0.1)]
        .map(|(x, y)| Vec2::new(x, y))
        .to_vec();
    let route = snake_route(6, Side::Left, false);
    let mut turning = vec![];
    turning_points(&m, &route, &mut turning);
    let mut wps = vec![];
    route_waypoints(&m, &route, &turning, SplineShape { offset: 0.5, tangent: 1.5 }, &mut wps);
    let pieces: Vec<Piece> = wps
        .windows(2)
        .map(|p| Piece::Hermite { p0: p[0].point, p1: p[1].point, q0: p[0].tangent, q1: p[1].tangent })
        .collect();
    let jumps = Course::new(pieces, false).map(|c| joint_curvature_jumps(&c)).unwrap_or_default();
    for (k, want) in [(1, 0.0888), (2, 0.0857)] {
        let got = jumps.get(k).copied().unwrap_or(Real::NAN);
        s.value(
            "4",
            "(4.3)–(4.5)",
            format!("the spline's curvature jump at joint {} (1/m); the paper: C²", k + 1),
            Some(0.0),
            want,
            got,
            5e-5,
        );
    }
}

/// §4: dead reckoning against the linear error equations (4.14)–(4.15); one beacon leaves the
/// rotation about it unobservable (the digest's z*), two make the correction (4.18)–(4.19)
/// full rank; the beacons mapped on an initial straight run (the §4.1 claim).
pub(super) fn estimation(s: &mut Sink) {
    use crate::estimation::{WindowCorrection, z_row};
    use crate::math::Vec2;
    let c = dead_reckoning_vs_linear(&DriveParams::proposed(), [0.01, -0.008, 0.002], (1.0005, 0.9997), 8.0);
    s.value(
        "4",
        "(4.14), (4.15)",
        format!(
            "dead reckoning over {:.1} m with initial and encoder-scale errors: |linear − actual| relative to the error ({:.3})",
            c.distance,
            c.size()
        ),
        None,
        0.0,
        c.worst() / c.size(),
        0.02,
    );
    let (b1, b2) = (Vec2::new(3.0, 1.0), Vec2::new(1.0, -2.5));
    let (x0, y0) = (0.2, -0.1);
    let z_star = [b1.y - y0, x0 - b1.x, 1.0];
    let (mut one, mut two) = (WindowCorrection::new(Vec2::new(x0, y0)), WindowCorrection::new(Vec2::new(x0, y0)));
    let mut worst: Real = 0.0;
    for k in 0..50 {
        let t = k as Real * 0.1;
        let (x, y) = (x0 + 0.8 * t + 0.3 * (1.3 * t).sin(), y0 + 0.5 * t * t.cos());
        let row = z_row(x, y, x0, y0, b1);
        worst = worst.max((0..3).map(|i| row[i] * z_star[i]).sum::<Real>().abs());
        one.add(x, y, b1, 0.0);
        two.add(x, y, b1, 0.0);
        two.add(x, y, b2, 0.0);
    }
    s.value(
        "4",
        "(4.19)",
        "one beacon: (4.19) along z* = (y_B − y0, x0 − x_B, 1), largest over a run",
        None,
        0.0,
        worst,
        1e-12,
    );
    s.value(
        "4",
        "(4.18), (4.19)",
        "one beacon: the smallest eigenvalue of the normal matrix, relative",
        None,
        0.0,
        one.min_eigenvalue() / one.normal_norm(),
        1e-9,
    );
    let rank =
        |w: &WindowCorrection| if w.min_eigenvalue() > 1e-6 * w.normal_norm() { "full rank" } else { "singular" };
    s.text("4", "(4.18), (4.19)", "two beacons: the normal matrix", "—", "full rank", rank(&two));
    // §4.1: ±3° locator errors (1.5° rms on the 1.8° grid), 1.5–2 m of straight run.
    let fields = if s.quick { 100 } else { 1000 };
    let f = beacon_mapping_fractions(0..fields, &[2.0, 1.5, 0.3], 1.5_f64.to_radians(), 0.1);
    for (length, frac, least) in [(2.0, f[0], 0.95), (1.5, f[1], 0.85)] {
        s.at_least(
            "4",
            "§4.1",
            format!("the fraction of beacons within 0.1 m after a {length} m straight run ({fields} fields)"),
            "±0.1 m after 1–2 m",
            least,
            frac,
        );
    }
}

/// §4 and the digest's §3.F: the corrected ruler law's closed loop. Its critical ruler
/// distance (bisected on the numerical linearization of the reduced model closed by the law)
/// against `J V0/(m1 a V0 + k_Ω + 2 k2 g)`, its roots at the digest's gains, and the growth
/// rate of the loop closed in simulation through encoders, dead reckoning and the virtual
/// ruler against the cubic's, either side of the critical distance.
pub(super) fn ruler_law(s: &mut Sink) {
    let p = DriveParams::proposed();
    let v0 = 0.8;
    for (k2, want) in [(0.0, 0.0500), (2.0, 0.0231)] {
        let got = bisect_critical_ruler_distance(&p, v0, 20.0, k2, 1e-4, 0.5).unwrap_or(Real::NAN);
        s.value(
            "4",
            "(4.8)–(4.9), §3.F",
            format!("critical ruler distance h_B at 0.8 m/s, k2 = {k2} V s/rad (m)"),
            None,
            want,
            got,
            5e-5,
        );
    }
    let lin = ruler_loop_linearization(&p, v0, 20.0, 2.0, 0.25, false);
    let ev = crate::analysis::eigenvalues(&lin.a);
    let real = ev.iter().filter(|z| z.im == 0.0).map(|z| z.re).fold(Real::INFINITY, Real::min);
    let pair = ev.iter().copied().filter(|z| z.im > 0.0).min_by(|a, b| b.re.total_cmp(&a.re));
    let pair = pair.unwrap_or(nalgebra::Complex::new(Real::NAN, Real::NAN));
    let what = "closed loop at k1 = 20, k2 = 2, h_B = 0.25 m";
    s.value("4", "(4.8)–(4.9), §3.F", format!("{what}: the fast real root"), None, -33.362, real, 5e-4);
    s.value("4", "(4.8)–(4.9), §3.F", format!("{what}: the pair's real part"), None, -0.6308, pair.re, 5e-5);
    s.value("4", "(4.8)–(4.9), §3.F", format!("{what}: the pair's frequency (rad/s)"), None, 2.0169, pair.im, 5e-5);
    for k2 in [0.0, 2.0] {
        let hc = critical_ruler_distance(&p, v0, k2);
        for f in [0.7, 1.4] {
            let h = f * hc;
            let sigma =
                cubic_roots(ruler_loop_cubic(&p, v0, 20.0, k2, h)).iter().map(|r| r.re).fold(Real::MIN, Real::max);
            let seconds: Real = if sigma > 0.0 { (2.0 + (8.0 as Real).ln() / sigma).min(24.0) } else { 24.0 };
            let rate = virtual_ruler_rate(&p, v0, h, 20.0, k2, seconds, 0.002).unwrap_or(Real::NAN);
            s.value(
                "4",
                "(4.6)–(4.9), §3.F",
                format!("virtual ruler loop, k1 = 20, k2 = {k2}, h_B = {f} × critical: growth rate (1/s), the cubic's {sigma:.4}"),
                None,
                sigma,
                rate,
                0.15 * sigma.abs() + 0.005,
            );
        }
    }
}
