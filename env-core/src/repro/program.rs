//! §3: program motion along (3.4) (the digest's §3.E).

use super::Sink;
use crate::analysis::program::{ProgramMotion, TrackedPoint, TwoQuarterCircles};
use crate::math::Real;
use crate::models::DriveParams;

/// §3: program motion along (3.4) (the digest's §3.E).
pub(super) fn program(s: &mut Sink) {
    let robot = DriveParams { reduced: true, ..DriveParams::proposed() };
    let path = TwoQuarterCircles { radius: 1.0, speed: 1.0 };
    let t1 = path.t1();
    for (h, psi1) in [(0.1, 1.47063), (0.2, 1.36953), (0.5, 1.07802)] {
        let prog = ProgramMotion { path: &path, point: TrackedPoint::ahead(h), robot: &robot };
        let heading = prog.headings(0.0, t1, 1e-4, &[]).last().map_or(Real::NAN, |x| x.1);
        s.value("3", "(3.2), (3.5)", format!("psi(t1), h = {h} m, psi0 = 0 (rad)"), None, psi1, heading, 5e-6);
    }
    let prog = ProgramMotion { path: &path, point: TrackedPoint::ahead(0.2), robot: &robot };
    let psi = path.heading(t1, 0.2, 0.0);
    let (b, a) = (prog.at(t1, psi, false), prog.at(t1, psi, true));
    s.value(
        "3",
        "(3.3), (2.28)",
        "jump of U_delta at t1, h = 0.2 m (V)",
        None,
        -2.105,
        a.voltage_difference - b.voltage_difference,
        5e-4,
    );
    s.value("3", "(3.3), (2.28)", "jump of U_sigma at t1 (V)", None, 0.550, a.voltage_sum - b.voltage_sum, 5e-4);
    let prog = ProgramMotion { path: &path, point: TrackedPoint::ahead(0.1), robot: &robot };
    let u0 = prog.at(0.0, 1.0, true);
    s.value(
        "3",
        "fig. 3.3",
        "U2 at t = 0+, h = 0.1 m, psi0 = 1 (V): beyond the 24 V battery",
        None,
        24.51,
        u0.voltage_left,
        5e-3,
    );
}

/// §3: the digest's voltage table (max |U| over the program for (h, ψ0)), and its gear-ratio
/// table: the largest voltage for ψ0 = 0, 0.5, 1 at h = 0.2 m as the gear ratio n grows, where
/// the 24 V battery stops being enough.
pub(super) fn voltage_tables(s: &mut Sink) {
    let robot = DriveParams { reduced: true, ..DriveParams::proposed() };
    let path = TwoQuarterCircles { radius: 1.0, speed: 1.0 };
    let samples = if s.quick { 4000 } else { 20_000 };
    for (h, psi0, want) in [(0.1, 1.0, 24.51), (0.1, 0.0, 13.05), (0.2, 0.0, 12.88), (0.2, 1.0, 16.02)] {
        let prog = ProgramMotion { path: &path, point: TrackedPoint::ahead(h), robot: &robot };
        let m = prog.max_voltage(psi0, samples);
        let over = if m > robot.battery_voltage { ", beyond 24 V" } else { "" };
        s.value("3", "fig. 3.3", format!("max |U|, h = {h} m, psi0 = {psi0} (V){over}"), None, want, m, 7.5e-3);
    }
    for (n, maxes) in [
        (19.0, [12.88, 13.86, 16.02]),
        (30.0, [20.55, 22.62, 23.87]),
        (36.0, [24.72, 27.33, 28.48]),
        (45.0, [30.95, 34.34, 35.50]),
    ] {
        let robot = DriveParams { gear_ratio: n, ..robot };
        let prog = ProgramMotion { path: &path, point: TrackedPoint::ahead(0.2), robot: &robot };
        for (psi0, want) in [0.0, 0.5, 1.0].into_iter().zip(maxes) {
            let m = prog.max_voltage(psi0, samples);
            s.value(
                "3",
                "§3.E",
                format!("gear ratio n = {n}: max |U|, h = 0.2 m, psi0 = {psi0} (V)"),
                None,
                want,
                m,
                7.5e-3,
            );
        }
    }
}

/// §3 in LineFollow: the program's voltages, averaged per 10 ms control period, drive the
/// env's reduced model open loop around the default oval at 1 m/s, and ruler 0's centre M
/// stays on the line (the digest drove (2.28) with tabulated voltages to 1.9e-4 m; the
/// averaging over the period leaves 1.2e-5 m).
pub(super) fn feed_forward(s: &mut Sink) {
    use crate::batch::{AutoresetMode, Batch, OwnedBuffers};
    use crate::tasks::{LineFollowConfig, LineFollowTask, Task};
    let text = "[motor]\nmodel = \"reduced\"\n[start]\nspeed = 1.0\n[task]\nterminate_on_line_lost = false";
    let worst = (|| -> Result<Real, String> {
        let cfg = LineFollowConfig::from_toml_str(text, "repro").map_err(|e| e.to_string())?;
        let mut b =
            Batch::new(LineFollowTask::new(cfg), 1, 0, AutoresetMode::Disabled, Some(1)).map_err(|e| e.to_string())?;
        let mut bufs = OwnedBuffers::for_batch(&b);
        b.reset(None, &mut bufs.obs).map_err(|e| e.to_string())?;
        let h = b.env(0).rulers().next().map_or(0.0, |r| r.distance);
        let steps = ((6.0 + std::f64::consts::TAU) / 0.01).round() as usize;
        let mut actions = vec![0.0f32; 2 * steps];
        b.task().program_actions(b.env(0), 1.0, steps, &mut actions)?;
        let mut worst: Real = 0.0;
        for a in actions.chunks_exact(2) {
            b.step(a, bufs.view()).map_err(|e| e.to_string())?;
            let e = b.env(0);
            let st = e.drive_state();
            let m = crate::math::Vec2::new(st.x + h * st.heading.cos(), st.y + h * st.heading.sin());
            worst = worst.max(e.course().nearest_global(m).lateral.abs());
        }
        Ok(worst)
    })();
    let worst = match worst {
        Ok(w) => w,
        Err(e) => {
            s.text("3", "(3.2), (3.3), (2.28)", "LineFollow driven open loop by the program", "—", "runs", &e);
            return;
        }
    };
    s.value(
        "3",
        "(3.2), (3.3), (2.28)",
        "LineFollow, the oval at 1 m/s driven open loop by the program: M's largest distance from the line (m)",
        None,
        0.0,
        worst,
        3e-5,
    );
}
