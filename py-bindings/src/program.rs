//! Program motion of §3 (`env_core::analysis::program`) for Python's `wheelgym.program`.

use crate::errors::config_message;
use env_core::analysis::program::{ProgramMotion, ProgramPath, TrackedPoint, TwoQuarterCircles};
use env_core::models::{DRIVE_PARAM_NAMES, DriveParams};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The digest's proposed robot (§4.1) with `overrides` (drive parameter names, SI units), the
/// reduced model (L = 0).
fn robot_of(overrides: Option<&Bound<'_, PyDict>>) -> PyResult<DriveParams> {
    let mut v = DriveParams::proposed().to_array();
    if let Some(d) = overrides {
        for (k, val) in d.iter() {
            let k: String = k.extract()?;
            let Some(i) = DRIVE_PARAM_NAMES.iter().position(|n| *n == k) else {
                return Err(config_message(format!(
                    "robot: unknown parameter {k:?}; expected one of {}",
                    DRIVE_PARAM_NAMES.join(", ")
                )));
            };
            v[i] = val.extract().map_err(|_| config_message(format!("robot: {k} must be a number")))?;
        }
    }
    let p = DriveParams::from_array(v, true);
    p.validate().map_err(|e| config_message(format!("robot: {e}")))?;
    Ok(p)
}

/// The program motion of M at `h` ahead of the axle (γ = 0) along the two quarter circles
/// (3.4) of `radius` at `speed`, from the heading `psi0`: `samples` times over `[0, t2]`, plus
/// `t1` twice (before and after the corner), each with the heading (3.5)/(3.6), V, Ω, V̇, Ω̇,
/// U_σ, U_δ and the motor voltages U1 (right), U2 (left), unsaturated; M's path `xm`, `ym`.
#[pyfunction]
#[pyo3(signature = (h, psi0=0.0, radius=1.0, speed=1.0, robot=None, samples=2001))]
pub fn program_two_quarter_circles<'py>(
    py: Python<'py>,
    h: f64,
    psi0: f64,
    radius: f64,
    speed: f64,
    robot: Option<&Bound<'py, PyDict>>,
    samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    if !(radius.is_finite() && radius > 0.0 && speed.is_finite() && speed > 0.0) {
        return Err(config_message(format!("program: radius and speed must be > 0, got {radius}, {speed}")));
    }
    if !(h.is_finite() && h > 0.0 && h < radius) {
        return Err(config_message(format!("program: h must be in (0, radius) for (3.5)/(3.6), got {h}")));
    }
    if !psi0.is_finite() || !(2..=10_000_000).contains(&samples) {
        return Err(config_message(format!(
            "program: need a finite psi0 and 2 <= samples <= 1e7, got {psi0}, {samples}"
        )));
    }
    let p = robot_of(robot)?;
    let path = TwoQuarterCircles { radius, speed };
    let prog = ProgramMotion { path: &path, point: TrackedPoint::ahead(h), robot: &p };
    let (t1, t2) = (path.t1(), path.t2());
    let mut times: Vec<(f64, bool)> = (0..samples).map(|i| (t2 * i as f64 / (samples - 1) as f64, true)).collect();
    times.retain(|(t, _)| (t - t1).abs() > 1e-12 * t1);
    let at = times.partition_point(|(t, _)| *t < t1);
    times.splice(at..at, [(t1, false), (t1, true)]);
    let names = [
        "t",
        "heading",
        "speed",
        "yaw_rate",
        "speed_rate",
        "yaw_acceleration",
        "voltage_sum",
        "voltage_difference",
        "voltage_right",
        "voltage_left",
        "xm",
        "ym",
    ];
    let mut cols: Vec<Vec<f64>> = vec![Vec::with_capacity(times.len()); names.len()];
    for (t, after) in times {
        let s = prog.at(t, path.heading(t, h, psi0), after);
        let m = path.at(t, after).position;
        let row = [
            s.t,
            s.heading,
            s.speed,
            s.yaw_rate,
            s.speed_rate,
            s.yaw_acceleration,
            s.voltage_sum,
            s.voltage_difference,
            s.voltage_right,
            s.voltage_left,
            m[0],
            m[1],
        ];
        for (c, v) in cols.iter_mut().zip(row) {
            c.push(v);
        }
    }
    let d = PyDict::new(py);
    for (name, c) in names.iter().zip(cols) {
        d.set_item(*name, PyArray1::from_vec(py, c))?;
    }
    d.set_item("t1", t1)?;
    d.set_item("t2", t2)?;
    d.set_item("battery_voltage", p.battery_voltage)?;
    Ok(d)
}

/// The paper's analytic results checked (`env_core::repro`): dicts of `section`, `equation`,
/// `quantity`, `paper`, `reference`, `simulated`, `tolerance`, `passed`, for `section` (all
/// when None).
#[pyfunction]
#[pyo3(signature = (section=None, quick=true))]
pub fn repro_checks<'py>(
    py: Python<'py>,
    section: Option<&str>,
    quick: bool,
) -> PyResult<Bound<'py, pyo3::types::PyList>> {
    let checks = py.detach(|| env_core::repro::checks(section, quick)).map_err(config_message)?;
    let out = pyo3::types::PyList::empty(py);
    for c in checks {
        let d = PyDict::new(py);
        d.set_item("section", c.section)?;
        d.set_item("equation", c.equation)?;
        d.set_item("quantity", c.quantity)?;
        d.set_item("paper", c.paper)?;
        d.set_item("reference", c.reference)?;
        d.set_item("simulated", c.simulated)?;
        d.set_item("tolerance", c.tolerance)?;
        d.set_item("passed", c.passed)?;
        out.append(d)?;
    }
    Ok(out)
}
