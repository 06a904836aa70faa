//! Program motion of §3 (`env_core::analysis::program`) for Python's `wheelgym.program`.

use crate::errors::config_message;
use env_core::analysis::program::{ProgramMotion, ProgramPath, TrackedPoint, TwoQuarterCircles};
use env_core::models::{DRIVE_PARAM_NAMES, DriveParams};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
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

/// Times and states of a run.
type Run<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>);

/// Times and one value per time.
type Trace<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

fn check_free_motion(tau: f64, nu: f64, alpha: f64, xi0: &[f64; 4]) -> PyResult<()> {
    if !(tau.is_finite() && tau >= 0.0 && nu.is_finite() && nu > 0.0 && alpha.is_finite()) {
        return Err(config_message(format!(
            "free motion: need tau >= 0, nu > 0 and a finite alpha, got {tau}, {nu}, {alpha}"
        )));
    }
    if !xi0.iter().all(|x| x.is_finite()) {
        return Err(config_message(format!("free motion: the start xi0 must be finite, got {xi0:?}")));
    }
    Ok(())
}

/// The RK4 steps per sample of a run of `duration` sampled every `every`, or why not (at most
/// 10⁷ samples).
fn check_sampling(duration: f64, every: f64) -> PyResult<usize> {
    let (per, samples) = env_core::analysis::free_motion::sampling(duration, every);
    if !(duration.is_finite() && duration > 0.0 && every.is_finite() && samples < 10_000_000) {
        return Err(config_message(format!(
            "free motion: need 0 < duration and at most 1e7 samples, got duration {duration}, every {every}"
        )));
    }
    Ok(per)
}

/// Sampled rows as `(t, rows)` with `t` the sample times (`per` RK4 steps apart).
fn sampled<'py, const W: usize>(py: Python<'py>, rows: Vec<[f64; W]>, per: usize) -> PyResult<Run<'py>> {
    let dt = per as f64 * env_core::analysis::free_motion::LONG_RUN_STEP;
    let t: Vec<f64> = (0..rows.len()).map(|k| k as f64 * dt).collect();
    let n = rows.len();
    let flat: Vec<f64> = rows.into_iter().flatten().collect();
    Ok((PyArray1::from_vec(py, t), PyArray1::from_vec(py, flat).reshape([n, W])?))
}

/// A run of the dimensionless free motion (2.35) (`tau = 0`: the reduced model (2.38)) at `u_σ = α`, `u_δ = 0` from `xi0` over
/// `t̃ ∈ [0, duration]` (RK4 at `analysis::free_motion::LONG_RUN_STEP`), sampled every `every`
/// time units: `(t, xi)` with `xi` `[n, 4]`.
#[pyfunction]
#[pyo3(signature = (tau, nu, alpha, xi0, duration, every=0.05))]
pub fn free_motion_run<'py>(
    py: Python<'py>,
    tau: f64,
    nu: f64,
    alpha: f64,
    xi0: [f64; 4],
    duration: f64,
    every: f64,
) -> PyResult<Run<'py>> {
    check_free_motion(tau, nu, alpha, &xi0)?;
    let per = check_sampling(duration, every)?;
    let mut run = Vec::new();
    py.detach(|| env_core::analysis::free_motion::sampled_run((tau, nu, alpha), xi0, duration, every, &mut run));
    sampled(py, run, per)
}

/// The path of A along a run of (2.35) (`analysis::free_motion::path_of_a`): `(t, path)` with
/// `path` `[n, 3]` of `(x/L_h, y/L_h, ψ)` every `every` time units, for the angle scale
/// `psi_h` (`Ψ_h` of (2.34)).
#[pyfunction]
#[pyo3(signature = (tau, nu, alpha, xi0, psi_h, duration, every=0.05))]
#[allow(clippy::too_many_arguments)]
pub fn free_motion_path<'py>(
    py: Python<'py>,
    tau: f64,
    nu: f64,
    alpha: f64,
    xi0: [f64; 4],
    psi_h: f64,
    duration: f64,
    every: f64,
) -> PyResult<Run<'py>> {
    check_free_motion(tau, nu, alpha, &xi0)?;
    let per = check_sampling(duration, every)?;
    if tau == 0.0 || !psi_h.is_finite() {
        return Err(config_message(format!("free motion path: need tau > 0 and a finite psi_h, got {tau}, {psi_h}")));
    }
    let mut path = Vec::new();
    py.detach(|| env_core::analysis::free_motion::path_of_a((tau, nu, alpha), xi0, psi_h, duration, every, &mut path));
    sampled(py, path, per)
}

/// The angle scale `Ψ_h` (rad) and length scale `L_h` (m) of (2.34) for the digest's proposed
/// robot with its platform inertia and inductance set for `(tau, nu)`
/// (`analysis::dimensionless::realize`).
#[pyfunction]
pub fn realized_scales(tau: f64, nu: f64) -> PyResult<(f64, f64)> {
    if !(tau.is_finite() && tau >= 0.0 && nu.is_finite() && nu > 0.0) {
        return Err(config_message(format!("realize: need tau >= 0 and nu > 0, got {tau}, {nu}")));
    }
    let p = env_core::analysis::dimensionless::realize(&DriveParams::proposed(), tau, nu);
    Ok((p.angle_scale(), p.length_scale()))
}

/// The two largest finite-time Lyapunov exponents of (2.35) at `u_σ = α` from `xi0`, over
/// `[transient, transient + duration]` (`analysis::free_motion::lyapunov_exponents`).
#[pyfunction]
#[pyo3(signature = (tau, nu, alpha, xi0, transient=1000.0, duration=4000.0))]
pub fn free_motion_exponents(
    py: Python<'_>,
    tau: f64,
    nu: f64,
    alpha: f64,
    xi0: [f64; 4],
    transient: f64,
    duration: f64,
) -> PyResult<(f64, f64)> {
    check_free_motion(tau, nu, alpha, &xi0)?;
    if tau == 0.0 {
        return Err(config_message("free motion: the exponents need tau > 0 (the full model (2.35))".to_string()));
    }
    if !(transient.is_finite() && transient >= 0.0 && (1.0..=1e7).contains(&duration)) {
        return Err(config_message(format!(
            "free motion: need transient >= 0 and 1 <= duration <= 1e7, got {transient}, {duration}"
        )));
    }
    let l = py.detach(|| env_core::analysis::free_motion::lyapunov_exponents(tau, nu, alpha, xi0, transient, duration));
    Ok((l[0], l[1]))
}

/// The spectral abscissa of (2.35)'s Jacobian at the straight motion (2.36) or the circles
/// (2.37) (`circling`) on the grid `alphas × taus`, `[len(alphas), len(taus)]` (NaN where the
/// circles do not exist): figs. 2.7 a and b.
#[pyfunction]
pub fn free_motion_abscissa<'py>(
    py: Python<'py>,
    taus: Vec<f64>,
    nu: f64,
    alphas: Vec<f64>,
    circling: bool,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    if !(nu.is_finite() && nu > 0.0)
        || taus.iter().any(|t| !(t.is_finite() && *t > 0.0))
        || alphas.iter().any(|a| !a.is_finite())
        || taus.len() * alphas.len() > 10_000_000
    {
        return Err(config_message(
            "free motion: need nu > 0, taus > 0, finite alphas and at most 1e7 points".to_string(),
        ));
    }
    let v: Vec<f64> = py.detach(|| {
        alphas
            .iter()
            .flat_map(|&a| {
                taus.iter().map(move |&t| env_core::analysis::free_motion::equilibrium_abscissa(t, nu, a, circling))
            })
            .collect()
    });
    PyArray1::from_vec(py, v).reshape([alphas.len(), taus.len()])
}

/// The gyrowheel's β-loop `u = −(k4 β̇ + k5 β)` in the nonlinear model after a lateral push
/// (`analysis::gyrowheel::tilt_run`), for the digest's lumped robot (§3.G: wheel, housing,
/// rotor and pinion as one 10 kg mass at the wheel centre) with the torque limit lifted:
/// `(t, tilt)` sampled every `every` seconds until `t_end` or a fall (|tilt| > 0.5 rad).
#[pyfunction]
#[pyo3(signature = (omega, k4, k5, push=0.01, t_end=10.0, every=0.01))]
pub fn gyrowheel_tilt_run<'py>(
    py: Python<'py>,
    omega: f64,
    k4: f64,
    k5: f64,
    push: f64,
    t_end: f64,
    every: f64,
) -> PyResult<Trace<'py>> {
    use env_core::analysis::gyrowheel::{TILT_STEP, tilt_run};
    use env_core::models::gyrowheel::GyroParams;
    let ok = [omega, k4, k5, push].iter().all(|x| x.is_finite());
    if !(ok && t_end.is_finite() && t_end > 0.0 && t_end <= 1e4 && every.is_finite() && every >= TILT_STEP) {
        return Err(config_message(format!(
            "gyrowheel tilt run: need finite omega, gains and push, 0 < t_end <= 1e4 s and every >= {TILT_STEP} s"
        )));
    }
    let p = GyroParams { m1: 10.0, m3: 0.0, Ip: 0.0, max_torque: 1e3, ..GyroParams::proposed() };
    let per = (every / TILT_STEP).round().max(1.0) as usize;
    let (mut t, mut tilt) = (vec![0.0], vec![0.0]);
    let mut k = 0usize;
    py.detach(|| {
        tilt_run(&p, omega, (k4, k5), push, t_end, |time, lam| {
            k += 1;
            if k.is_multiple_of(per) {
                t.push(time);
                tilt.push(lam);
            }
            lam.abs() <= 0.5
        })
    });
    Ok((PyArray1::from_vec(py, t), PyArray1::from_vec(py, tilt)))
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
