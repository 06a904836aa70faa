//! The vector env's episode infos, built in one pass over the step's episode outputs, and the
//! check and conversion of discrete actions.
//!
//! At N = 4096 with 1 % of envs ending per step, the numpy version (a masked `np.where` and a
//! cast per entry, an object array of end reasons) took 80–150 µs, a third of a LineFollow
//! step; here it is one loop and one allocation per entry.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// A step's episode outputs as slices: per env its end reason code (0: running), episode
/// return and length, and its row of `m` final metrics (row-major, `[n, m]`).
pub struct EpisodeRows<'a> {
    /// End reason codes, `[n]`.
    pub reason: &'a [u8],
    /// Episode returns, `[n]`.
    pub ret: &'a [f32],
    /// Episode lengths (steps), `[n]`.
    pub len: &'a [u32],
    /// Final metrics, `[n, m]` row-major.
    pub metrics: &'a [f64],
}

/// A fresh zeroed one-dimensional numpy array of `n` elements holding `value(i)` at the rows
/// `at` (most rows stay zero: at N = 4096 a few per cent of envs end per step).
fn scattered<'py, T: numpy::Element + Copy>(
    py: Python<'py>,
    n: usize,
    at: &[usize],
    value: impl Fn(usize) -> T,
) -> PyResult<Bound<'py, PyArray1<T>>> {
    let a = PyArray1::<T>::zeros(py, n, false);
    {
        // SAFETY: the array was just created here and no other reference to it exists yet.
        let s = unsafe { a.as_slice_mut()? };
        for &i in at {
            s[i] = value(i);
        }
    }
    Ok(a)
}

/// gymnasium's vector episode infos, `{"episode": {...}, "_episode": ended}`, from a step's
/// episode outputs: `episode` holds, per env, `r` (float32), `l` (int64), `t` (`l · dt`,
/// float64), `end_reason` (`reason_names[code]`, None where no episode ended) and each of
/// `metric_names` (float64, the column of the final metrics), each 0 where no episode ended.
/// Every array is fresh (a caller may keep it).
pub fn build_episode_infos<'py>(
    py: Python<'py>,
    rows: &EpisodeRows<'_>,
    dt: f64,
    reason_names: &[Py<PyAny>],
    metric_names: &[Py<PyAny>],
) -> PyResult<Bound<'py, PyDict>> {
    let (n, m) = (rows.reason.len(), metric_names.len());
    if rows.ret.len() != n || rows.len.len() != n || rows.metrics.len() != n * m {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "episode outputs: {n} end reasons but {} returns, {} lengths, {} metrics for {m} names",
            rows.ret.len(),
            rows.len.len(),
            rows.metrics.len()
        )));
    }
    let mut ended_rows = Vec::new();
    for (i, &code) in rows.reason.iter().enumerate() {
        if code != 0 {
            if code as usize >= reason_names.len() {
                return Err(pyo3::exceptions::PyValueError::new_err(format!(
                    "episode outputs: end reason code {code} has no name"
                )));
            }
            ended_rows.push(i);
        }
    }
    let at = &ended_rows[..];
    // The end reasons: an object array of None (numpy's `empty` fills object arrays with
    // None, faster than writing them one by one here), the names set at the ended rows.
    static EMPTY: pyo3::sync::PyOnceLock<Py<PyAny>> = pyo3::sync::PyOnceLock::new();
    let empty = EMPTY.get_or_try_init(py, || py.import("numpy")?.getattr("empty").map(Bound::unbind))?;
    let why = empty.bind(py).call1((n, numpy::PyArrayDescr::object(py)))?.cast_into::<PyArray1<Py<PyAny>>>()?;
    {
        // SAFETY: the array was just created here and no other reference to it exists yet.
        let why_s = unsafe { why.as_slice_mut()? };
        for &i in at {
            why_s[i] = reason_names[rows.reason[i] as usize].clone_ref(py);
        }
    }
    let ended = scattered(py, n, at, |_| true)?;
    let r = scattered(py, n, at, |i| rows.ret[i])?;
    let l = scattered(py, n, at, |i| i64::from(rows.len[i]))?;
    let t = scattered(py, n, at, |i| f64::from(rows.len[i]) * dt)?;
    let episode = PyDict::new(py);
    episode.set_item(pyo3::intern!(py, "r"), r)?;
    episode.set_item(pyo3::intern!(py, "l"), l)?;
    episode.set_item(pyo3::intern!(py, "t"), t)?;
    episode.set_item(pyo3::intern!(py, "end_reason"), why)?;
    for (k, name) in metric_names.iter().enumerate() {
        episode.set_item(name, scattered(py, n, at, |i| rows.metrics[i * m + k])?)?;
    }
    let info = PyDict::new(py);
    info.set_item(pyo3::intern!(py, "episode"), episode)?;
    info.set_item(pyo3::intern!(py, "_episode"), ended)?;
    Ok(info)
}

/// What `step_vector` returns as its infos: [`build_episode_infos`] of `rows()` when an
/// episode ended, else an empty dict. `names` are the end reasons' and the metrics'.
pub fn step_infos<'a, 'py>(
    py: Python<'py>,
    ended: bool,
    rows: impl FnOnce() -> EpisodeRows<'a>,
    dt: f64,
    names: &(Vec<Py<PyAny>>, Vec<Py<PyAny>>),
) -> PyResult<Bound<'py, PyAny>> {
    if ended {
        Ok(build_episode_infos(py, &rows(), dt, &names.0, &names.1)?.into_any())
    } else {
        Ok(PyDict::new(py).into_any())
    }
}

/// gymnasium's vector episode infos from a step's episode outputs (`Batch.episode_outputs()`:
/// `end_reason`, `episode_return`, `episode_length`, `final_metrics`): see
/// [`build_episode_infos`]. (The in-process batch's `step_vector` builds them from its own
/// buffers without this dict.)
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
    let m = metric_names.len();
    if metrics.as_array().ncols() != m {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "episode outputs: {:?} metrics for {m} names",
            metrics.as_array().shape()
        )));
    }
    // Contiguous (the batches' own buffers) read in place, anything else copied.
    fn flat<'a, T: numpy::Element + Copy, D: numpy::ndarray::Dimension>(
        a: &'a numpy::PyReadonlyArray<'_, T, D>,
    ) -> std::borrow::Cow<'a, [T]> {
        match a.as_slice() {
            Ok(s) => std::borrow::Cow::Borrowed(s),
            Err(_) => std::borrow::Cow::Owned(a.as_array().iter().copied().collect()),
        }
    }
    let (reason, ret, len, metrics) = (flat(&reason), flat(&ret), flat(&len), flat(&metrics));
    let names: Vec<Py<PyAny>> = reason_names.iter().map(Bound::unbind).collect();
    let metric_names: Vec<Py<PyAny>> = metric_names.iter().map(Bound::unbind).collect();
    build_episode_infos(
        py,
        &EpisodeRows { reason: &reason, ret: &ret, len: &len, metrics: &metrics },
        dt,
        &names,
        &metric_names,
    )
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
