//! The tricycle with a caster wheel of §2.1 (`env_core::models::tricycle`) for Python's
//! `wheelgym.tricycle`: its coefficients and `p1 … p5`, free or driven motion by RK4, and the
//! dimensionless system (2.16) with its singular points.

use crate::errors::config_message;
use env_core::models::tricycle::{
    self, TRICYCLE_STATE_DIM, TricycleMoments, TricycleParams, TricycleState, reduced_rhs, reduced_rk4_step,
};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

const SCALARS: [&str; 7] =
    ["com_offset", "pivot_offset", "fork_com", "trail", "half_track", "wheel_radius", "caster_radius"];
const ARRAYS: [(&str, usize); 3] = [("mass", 5), ("gyration", 5), ("axle_gyration", 3)];

/// The parameters from a dict with exactly the keys of `TricycleParams` (each checked).
fn params_of(d: &Bound<'_, PyDict>) -> PyResult<TricycleParams> {
    for (k, _) in d.iter() {
        let k: String = k.extract()?;
        if !SCALARS.contains(&k.as_str()) && !ARRAYS.iter().any(|(a, _)| *a == k) {
            return Err(config_message(format!(
                "tricycle: unknown parameter {k:?}; expected {} and {}",
                SCALARS.join(", "),
                ARRAYS.map(|(a, n)| format!("{a} ({n} values)")).join(", ")
            )));
        }
    }
    let scalar = |k: &str| -> PyResult<f64> {
        let v: f64 = d
            .get_item(k)?
            .ok_or_else(|| config_message(format!("tricycle: missing parameter {k:?}")))?
            .extract()
            .map_err(|_| config_message(format!("tricycle: {k} must be a number")))?;
        if !v.is_finite() {
            return Err(config_message(format!("tricycle: {k} must be finite, got {v}")));
        }
        Ok(v)
    };
    let array = |k: &str, n: usize| -> PyResult<Vec<f64>> {
        let v: Vec<f64> = d
            .get_item(k)?
            .ok_or_else(|| config_message(format!("tricycle: missing parameter {k:?}")))?
            .extract()
            .map_err(|_| config_message(format!("tricycle: {k} must be a sequence of {n} numbers")))?;
        if v.len() != n || v.iter().any(|x| !x.is_finite() || *x < 0.0) {
            return Err(config_message(format!("tricycle: {k} must be {n} finite values >= 0, got {v:?}")));
        }
        Ok(v)
    };
    let p = TricycleParams {
        com_offset: scalar("com_offset")?,
        pivot_offset: scalar("pivot_offset")?,
        fork_com: scalar("fork_com")?,
        trail: scalar("trail")?,
        half_track: scalar("half_track")?,
        wheel_radius: scalar("wheel_radius")?,
        caster_radius: scalar("caster_radius")?,
        mass: array("mass", 5)?.try_into().expect("length checked"),
        gyration: array("gyration", 5)?.try_into().expect("length checked"),
        axle_gyration: array("axle_gyration", 3)?.try_into().expect("length checked"),
    };
    for (k, v) in [
        ("trail", p.trail),
        ("half_track", p.half_track),
        ("wheel_radius", p.wheel_radius),
        ("caster_radius", p.caster_radius),
    ] {
        if v <= 0.0 {
            return Err(config_message(format!("tricycle: {k} must be > 0, got {v}")));
        }
    }
    if p.mass[0] <= 0.0 {
        return Err(config_message(format!("tricycle: mass[0] (the platform's m1) must be > 0, got {}", p.mass[0])));
    }
    Ok(p)
}

/// The coefficients of (2.8), (2.11), (2.12) and the `p` of (2.16) of `params`, with the fork
/// gyration `ρ2` that satisfies (2.12) (None when none does).
#[pyfunction]
pub fn tricycle_coefficients<'py>(py: Python<'py>, params: &Bound<'py, PyDict>) -> PyResult<Bound<'py, PyDict>> {
    let p = params_of(params)?;
    let c = p.coefficients();
    let d = PyDict::new(py);
    for (k, v) in [
        ("a11", c.a11),
        ("a12", c.a12),
        ("a22", c.a22),
        ("a25", c.a25),
        ("gamma", c.gamma),
        ("gamma1", c.gamma1),
        ("gamma2", c.gamma2),
    ] {
        d.set_item(k, v)?;
    }
    d.set_item("p", c.p().to_vec())?;
    d.set_item("balanced_fork_gyration", p.balanced_fork_gyration())?;
    Ok(d)
}

/// The motion from `state` (`x, y, ψ, β, φ3, φ4, φ5, V, Ω`) by `steps` RK4 steps of `dt` under
/// the constant `moments` `(M2, M3, M4, M5)`: `[steps + 1, 10]`, the start first, each row the
/// state and the kinetic energy (2.7).
#[pyfunction]
#[pyo3(signature = (params, state, dt, steps, moments=None))]
pub fn tricycle_simulate<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyDict>,
    state: Vec<f64>,
    dt: f64,
    steps: usize,
    moments: Option<[f64; 4]>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let p = params_of(params)?;
    let s0: TricycleState = state.as_slice().try_into().map_err(|_| {
        config_message(format!("tricycle: state must have {TRICYCLE_STATE_DIM} entries, got {}", state.len()))
    })?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(config_message(format!("tricycle: dt must be > 0, got {dt}")));
    }
    if steps > 50_000_000 {
        return Err(config_message(format!("tricycle: steps must be at most 5e7, got {steps}")));
    }
    let m = moments.map_or(TricycleMoments::default(), |[pivot, right, left, caster]| TricycleMoments {
        pivot,
        right,
        left,
        caster,
    });
    let out = py.detach(|| {
        let mut out = Vec::with_capacity((steps + 1) * (TRICYCLE_STATE_DIM + 1));
        let mut s = s0;
        let row = |out: &mut Vec<f64>, s: &TricycleState| {
            out.extend_from_slice(s);
            out.push(p.kinetic_energy(s[3], s[7], s[8]));
        };
        row(&mut out, &s);
        for _ in 0..steps {
            s = p.rk4_step(&s, dt, &m);
            row(&mut out, &s);
        }
        out
    });
    PyArray1::from_vec(py, out).reshape([steps + 1, TRICYCLE_STATE_DIM + 1])
}

/// The four singular points of (2.16) for `p`: dicts of `name`, `at` (α, β), `jacobian`,
/// `eigenvalues` (pairs of real and imaginary parts) and `kind`.
#[pyfunction]
pub fn tricycle_singular_points<'py>(py: Python<'py>, p: [f64; 5]) -> PyResult<Bound<'py, PyList>> {
    let out = PyList::empty(py);
    for pt in tricycle::singular_points(&p) {
        let d = PyDict::new(py);
        d.set_item("name", pt.name)?;
        d.set_item("at", pt.at.to_vec())?;
        let j = pt.jacobian;
        d.set_item("jacobian", vec![vec![j[(0, 0)], j[(0, 1)]], vec![j[(1, 0)], j[(1, 1)]]])?;
        let ev: Vec<(f64, f64)> = pt.eigenvalues.iter().map(|z| (z.re, z.im)).collect();
        d.set_item("eigenvalues", ev)?;
        d.set_item("kind", pt.kind.name())?;
        out.append(d)?;
    }
    Ok(out)
}

/// Trajectories of (2.16) from `starts` (`[K, 2]`: α, β) by `steps` RK4 steps of `dtau` in the
/// dimensionless time: `[K, steps + 1, 2]`.
#[pyfunction]
pub fn tricycle_reduced_trajectories<'py>(
    py: Python<'py>,
    p: [f64; 5],
    starts: PyReadonlyArray2<'py, f64>,
    dtau: f64,
    steps: usize,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let starts = starts.as_array();
    if starts.ncols() != 2 {
        return Err(config_message(format!("tricycle: starts must be [K, 2], got {:?}", starts.shape())));
    }
    if !(dtau.is_finite() && dtau > 0.0) || steps > 10_000_000 {
        return Err(config_message(format!("tricycle: need dtau > 0 and steps <= 1e7, got {dtau}, {steps}")));
    }
    let k = starts.nrows();
    let z0: Vec<[f64; 2]> = starts.rows().into_iter().map(|r| [r[0], r[1]]).collect();
    let out = py.detach(|| {
        let mut out = Vec::with_capacity(k * (steps + 1) * 2);
        for mut z in z0 {
            out.extend_from_slice(&z);
            for _ in 0..steps {
                z = reduced_rk4_step(&p, z, dtau);
                out.extend_from_slice(&z);
            }
        }
        out
    });
    PyArray1::from_vec(py, out).reshape([k, steps + 1, 2])
}

/// `(α', β')` at a set of points.
type Flow<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// The right side of (2.16) at the points `alpha`, `beta` (equal lengths): `(α', β')`.
#[pyfunction]
pub fn tricycle_reduced_rhs<'py>(
    py: Python<'py>,
    p: [f64; 5],
    alpha: PyReadonlyArray1<'py, f64>,
    beta: PyReadonlyArray1<'py, f64>,
) -> PyResult<Flow<'py>> {
    let (a, b) = (alpha.as_array(), beta.as_array());
    if a.len() != b.len() {
        return Err(config_message(format!("tricycle: alpha and beta differ in length, {} and {}", a.len(), b.len())));
    }
    let (mut da, mut db) = (Vec::with_capacity(a.len()), Vec::with_capacity(a.len()));
    for (x, y) in a.iter().zip(b.iter()) {
        let f = reduced_rhs(&p, *x, *y);
        da.push(f[0]);
        db.push(f[1]);
    }
    Ok((PyArray1::from_vec(py, da), PyArray1::from_vec(py, db)))
}
