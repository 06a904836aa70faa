//! The vector env's episode infos, built in one pass over the step's episode outputs.
//!
//! At N = 4096 with 1 % of envs ending per step, the numpy version (a masked `np.where` and a
//! cast per entry, an object array of end reasons) took 80–150 µs, a third of a LineFollow
//! step; here it is one loop and one allocation per entry.

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// gymnasium's vector episode infos from a step's episode outputs (`Batch.episode_outputs()`:
/// `end_reason`, `episode_return`, `episode_length`, `final_metrics`): a dict
/// `{"episode": {...}, "_episode": ended}` whose `episode` holds, per env, `r` (float32),
/// `l` (int64), `t` (`l · dt`, float64), `end_reason` (the name from `reason_names` by code,
/// None where no episode ended) and each of `metric_names` (float64, the column of
/// `final_metrics`), each 0 where no episode ended.
#[pyfunction]
pub fn episode_infos<'py>(
    py: Python<'py>,
    outputs: &Bound<'py, PyDict>,
    dt: f64,
    reason_names: &Bound<'py, PyList>,
    metric_names: &Bound<'py, PyList>,
) -> PyResult<Bound<'py, PyDict>> {
    let get = |key: &str| {
        outputs
            .get_item(key)?
            .ok_or_else(|| pyo3::exceptions::PyKeyError::new_err(format!("episode outputs: no {key}")))
    };
    let reason: PyReadonlyArray1<'_, u8> = get("end_reason")?.extract()?;
    let ret: PyReadonlyArray1<'_, f32> = get("episode_return")?.extract()?;
    let len: PyReadonlyArray1<'_, u32> = get("episode_length")?.extract()?;
    let metrics: PyReadonlyArray2<'_, f64> = get("final_metrics")?.extract()?;
    let (reason, ret, len, metrics) = (reason.as_array(), ret.as_array(), len.as_array(), metrics.as_array());
    let n = reason.len();
    let m = metric_names.len();
    if ret.len() != n || len.len() != n || metrics.nrows() != n || metrics.ncols() != m {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "episode outputs: {n} end reasons but {} returns, {} lengths, {:?} metrics for {m} names",
            ret.len(),
            len.len(),
            metrics.shape()
        )));
    }
    // Fresh zeroed arrays, written in place; the end reasons an object array of None
    // (numpy's `empty` fills object arrays with None), the names set at the ended rows.
    static EMPTY: pyo3::sync::PyOnceLock<Py<PyAny>> = pyo3::sync::PyOnceLock::new();
    let empty = EMPTY.get_or_try_init(py, || py.import("numpy")?.getattr("empty").map(Bound::unbind))?;
    let object = numpy::PyArrayDescr::object(py);
    let why = empty.bind(py).call1((n, object))?.cast_into::<PyArray1<Py<PyAny>>>()?;
    let ended = PyArray1::<bool>::zeros(py, n, false);
    let r = PyArray1::<f32>::zeros(py, n, false);
    let l = PyArray1::<i64>::zeros(py, n, false);
    let t = PyArray1::<f64>::zeros(py, n, false);
    let cols: Vec<Bound<'py, PyArray1<f64>>> = (0..m).map(|_| PyArray1::<f64>::zeros(py, n, false)).collect();
    {
        // SAFETY: the arrays were just created here and no other reference to them exists yet.
        let (why_s, ended_s, r_s, l_s, t_s) = unsafe {
            (why.as_slice_mut()?, ended.as_slice_mut()?, r.as_slice_mut()?, l.as_slice_mut()?, t.as_slice_mut()?)
        };
        let mut col_s: Vec<&mut [f64]> = cols.iter().map(|c| unsafe { c.as_slice_mut() }).collect::<Result<_, _>>()?;
        for i in 0..n {
            let code = reason[i] as usize;
            if code == 0 {
                continue;
            }
            let name = reason_names.get_item(code).map_err(|_| {
                pyo3::exceptions::PyValueError::new_err(format!("episode outputs: end reason code {code} has no name"))
            })?;
            why_s[i] = name.unbind();
            ended_s[i] = true;
            r_s[i] = ret[i];
            l_s[i] = i64::from(len[i]);
            t_s[i] = f64::from(len[i]) * dt;
            for (k, col) in col_s.iter_mut().enumerate() {
                col[i] = metrics[[i, k]];
            }
        }
    }
    let episode = PyDict::new(py);
    episode.set_item("r", r)?;
    episode.set_item("l", l)?;
    episode.set_item("t", t)?;
    episode.set_item("end_reason", why)?;
    for (name, col) in metric_names.iter().zip(cols) {
        episode.set_item(name, col)?;
    }
    let info = PyDict::new(py);
    info.set_item("episode", episode)?;
    info.set_item("_episode", ended)?;
    Ok(info)
}
