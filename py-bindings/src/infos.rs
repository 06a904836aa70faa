//! The vector env's episode infos, built in one pass over the step's episode outputs, and the
//! check and conversion of discrete actions.
//!
//! At N = 4096 with 1 % of envs ending per step, the numpy version (a masked `np.where` and a
//! cast per entry, an object array of end reasons) took 80–150 µs, a third of a LineFollow
//! step; here it is one loop and one allocation per entry.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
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

/// Checks one `Discrete(n)` choice per env and writes them as the native float32 column: the
/// integers `actions[i]` (int64 or int32, one dimension, any stride) into `out[i, 0]`
/// (float32 `[K, 1]`, C-contiguous, K = len(actions)). Returns −1 when every choice is in
/// `0..n`, else the first env whose choice is not (and `out` is then partly written: the
/// caller raises and steps nothing). One pass, no temporaries: the numpy check (two
/// comparisons, an or, an any and a cast) took 15–23 µs at N = 4096. Other dtypes are a
/// `TypeError` (the caller converts them the numpy way).
#[pyfunction]
pub fn discrete_rows(actions: &Bound<'_, PyAny>, n: i64, out: &Bound<'_, PyArray2<f32>>) -> PyResult<i64> {
    fn fill<T: Copy + Into<i64> + numpy::Element>(
        a: numpy::ndarray::ArrayView1<'_, T>,
        n: i64,
        out: &mut [f32],
    ) -> i64 {
        let first_bad = |a: &numpy::ndarray::ArrayView1<'_, T>| {
            a.iter().position(|&v| !(0..n).contains(&v.into())).map_or(-1, |i| i as i64)
        };
        match a.as_slice() {
            // Contiguous (the usual case): the range check as one branch-free pass, then the
            // conversion; the position of a bad value is looked for only when there is one.
            Some(s) => {
                let limit = n as u64;
                let bad = s.iter().fold(false, |bad, &v| bad | (v.into() as u64 >= limit));
                if bad {
                    return first_bad(&a);
                }
                for (o, &v) in out.iter_mut().zip(s) {
                    *o = v.into() as f32;
                }
                -1
            }
            None => {
                let bad = first_bad(&a);
                if bad < 0 {
                    for (o, &v) in out.iter_mut().zip(a.iter()) {
                        *o = v.into() as f32;
                    }
                }
                bad
            }
        }
    }
    let mut out = out.try_readwrite()?;
    let out = out.as_slice_mut().map_err(|_| pyo3::exceptions::PyValueError::new_err("out: not C-contiguous"))?;
    let k = out.len();
    let rows = |len: usize| {
        if len == k {
            Ok(())
        } else {
            Err(pyo3::exceptions::PyValueError::new_err(format!("actions: {len} for {k} rows")))
        }
    };
    if let Ok(a) = actions.extract::<PyReadonlyArray1<'_, i64>>() {
        let a = a.as_array();
        rows(a.len())?;
        return Ok(fill(a, n, out));
    }
    if let Ok(a) = actions.extract::<PyReadonlyArray1<'_, i32>>() {
        let a = a.as_array();
        rows(a.len())?;
        return Ok(fill(a, n, out));
    }
    Err(pyo3::exceptions::PyTypeError::new_err("actions: not a one-dimensional int64 or int32 array"))
}
