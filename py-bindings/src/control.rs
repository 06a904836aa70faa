//! Controllers as Python sees them: the paper controller's description, a controller by name,
//! and the results of `evaluate` as numpy arrays (shared by `Batch` and `ServerBatch`).

use crate::errors::config_message;
use env_core::tasks::Evaluation;
use env_core::tasks::controllers::{Controller, STATE_FEEDBACK};
use env_server::protocol::ControllerInfo;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The task's controllers as a dict: `name`, `doc`, `gains` (a list of dicts with `name`,
/// `unit`, `default`, `low`, `high`, `search`, `doc`), and `feedback` (a dict with `about`,
/// `state_names`, `input_names`, `doc`, or None); the same on both backends.
pub fn controller_dict<'py>(py: Python<'py>, c: &ControllerInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", &c.name)?;
    d.set_item("doc", &c.doc)?;
    let gains = pyo3::types::PyList::empty(py);
    for g in &c.gains {
        let e = PyDict::new(py);
        e.set_item("name", &g.name)?;
        e.set_item("unit", &g.unit)?;
        e.set_item("default", g.default)?;
        e.set_item("low", g.low.unwrap_or(f64::NEG_INFINITY))?;
        e.set_item("high", g.high.unwrap_or(f64::INFINITY))?;
        e.set_item("search", (g.search.0, g.search.1))?;
        e.set_item("doc", &g.doc)?;
        gains.append(e)?;
    }
    d.set_item("gains", gains)?;
    match &c.feedback {
        Some(f) => {
            let e = PyDict::new(py);
            e.set_item("about", &f.about)?;
            e.set_item("state_names", f.state_names.clone())?;
            e.set_item("input_names", f.input_names.clone())?;
            e.set_item("doc", &f.doc)?;
            d.set_item("feedback", e)?;
        }
        None => d.set_item("feedback", py.None())?,
    }
    Ok(d)
}

/// The controller `name` (`"baseline"` or the paper controller's own name, with `gains` or the
/// envs' own; `"state_feedback"` with its `K`s) of a task, or a `ValueError` naming the
/// choices.
pub fn controller_of<'a>(
    info: &ControllerInfo,
    name: &str,
    gains: Option<&'a [f64]>,
    speed: Option<f64>,
) -> PyResult<Controller<'a>> {
    let paper = info.name.as_str();
    if name == "baseline" || name == paper {
        if speed.is_some() {
            return Err(config_message(format!("controller {name:?}: `speed` goes with state feedback")));
        }
        return Ok(gains.map_or(Controller::Baseline, Controller::Gains));
    }
    if name == STATE_FEEDBACK && info.feedback.is_some() {
        let gains = gains.ok_or_else(|| config_message("state_feedback needs its gains K".into()))?;
        return Ok(Controller::StateFeedback { gains, speed });
    }
    let mut names = vec![format!("\"baseline\" (= \"{paper}\")")];
    if info.feedback.is_some() {
        names.push(format!("\"{STATE_FEEDBACK}\""));
    }
    Err(config_message(format!("unknown controller {name:?}; this environment has {}", names.join(", "))))
}

/// `evaluate`'s results for `n` envs as a dict of numpy arrays: `returns` `[N, E]` float32,
/// `lengths` `[N, E]` uint32, `end_reasons` `[N, E]` uint8, `metrics` `[N, E, M]` float64, and
/// `env_steps`.
pub fn evaluation_dict<'py>(py: Python<'py>, e: Evaluation, n: usize, md: usize) -> PyResult<Bound<'py, PyDict>> {
    let k = e.episodes;
    let d = PyDict::new(py);
    d.set_item("returns", PyArray1::from_vec(py, e.returns).reshape([n, k])?)?;
    d.set_item("lengths", PyArray1::from_vec(py, e.lengths).reshape([n, k])?)?;
    d.set_item("end_reasons", PyArray1::from_vec(py, e.end_reasons).reshape([n, k])?)?;
    d.set_item("metrics", PyArray1::from_vec(py, e.metrics).reshape([n, k, md])?)?;
    d.set_item("env_steps", e.env_steps)?;
    Ok(d)
}
