//! `wheelgym._native.Batch`: an env-core batch of any task, with its output buffers.

use crate::convert::{dict_to_table, to_toml};
use crate::errors::build_error;
use crate::errors::{action_error, batch_error, config_error, config_message, wheelgym_error};
use env_core::batch::{AutoresetMode, StepBuffers};
use env_core::config::{apply_overrides, load_file};
use env_core::registry::{self, AnyBatch, Threads};
use env_core::tasks::TaskSpec;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};

/// The ids of the environments this build provides.
#[pyfunction]
pub fn env_ids() -> Vec<&'static str> {
    registry::env_ids().collect()
}

/// The SIMD level the batches step robots with on this CPU (`"avx512"`, `"avx"`, `"sse2"` or
/// `"scalar"`; `WHEELGYM_SIMD` caps it). Results do not depend on it.
#[pyfunction]
pub fn simd_level() -> &'static str {
    env_core::simd::SimdLevel::detect().name()
}

/// The Markdown reference of every config key of an environment.
#[pyfunction]
pub fn config_reference(env_id: &str) -> PyResult<String> {
    registry::config_reference(env_id).map_err(build_error)
}

/// A pointer to the data of a numpy array this object created and keeps alive.
struct Buffer<T> {
    array: Py<PyAny>,
    data: *mut T,
    len: usize,
}

// SAFETY: the pointed-to memory belongs to a numpy array that `array` keeps alive for as long
// as the Buffer exists; numpy never moves an array's data while it is referenced.
unsafe impl<T: Send> Send for Buffer<T> {}
unsafe impl<T: Sync> Sync for Buffer<T> {}

impl<T: numpy::Element> Buffer<T> {
    /// A zeroed `[rows, cols]` array (`cols = None`: one-dimensional), allocated by numpy so
    /// that a failure is Python's `MemoryError`, not an abort.
    fn zeros(py: Python<'_>, rows: usize, cols: Option<usize>) -> PyResult<Self> {
        let np = py.import("numpy")?;
        let dtype = numpy::dtype::<T>(py);
        let a = match cols {
            Some(c) => np.call_method1("zeros", ((rows, c), dtype))?,
            None => np.call_method1("zeros", (rows, dtype))?,
        };
        let data = a.cast::<numpy::PyArrayDyn<T>>().map_err(PyErr::from)?.data();
        Ok(Buffer { len: rows * cols.unwrap_or(1), data, array: a.unbind() })
    }

    fn new_2d(py: Python<'_>, rows: usize, cols: usize) -> PyResult<Self> {
        Self::zeros(py, rows, Some(cols))
    }

    fn new_1d(py: Python<'_>, len: usize) -> PyResult<Self> {
        Self::zeros(py, len, None)
    }

    /// The buffer as a slice.
    ///
    /// # Safety
    /// No other Rust reference to the buffer may be alive; Python may hold views, which see
    /// the writes (that is the point: the arrays are the step's outputs).
    #[allow(clippy::mut_from_ref)]
    unsafe fn slice(&self) -> &mut [T] {
        // SAFETY: see the type's invariant; the caller guarantees exclusivity on the Rust side.
        unsafe { std::slice::from_raw_parts_mut(self.data, self.len) }
    }
}

/// The outputs of a step, allocated once.
struct Outputs {
    obs: Buffer<f32>,
    rewards: Buffer<f32>,
    terminated: Buffer<bool>,
    truncated: Buffer<bool>,
    final_obs: Buffer<f32>,
    end_reason: Buffer<u8>,
    episode_return: Buffer<f32>,
    episode_length: Buffer<u32>,
    final_metrics: Buffer<f64>,
}

impl Outputs {
    fn new(py: Python<'_>, n: usize, spec: &TaskSpec) -> PyResult<Self> {
        Ok(Outputs {
            obs: Buffer::new_2d(py, n, spec.obs_dim())?,
            rewards: Buffer::new_1d(py, n)?,
            terminated: Buffer::new_1d(py, n)?,
            truncated: Buffer::new_1d(py, n)?,
            final_obs: Buffer::new_2d(py, n, spec.obs_dim())?,
            end_reason: Buffer::new_1d(py, n)?,
            episode_return: Buffer::new_1d(py, n)?,
            episode_length: Buffer::new_1d(py, n)?,
            final_metrics: Buffer::new_2d(py, n, spec.metric_names.len())?,
        })
    }

    /// The arrays by name: every output, or only the episode-end ones.
    fn named(&self, episode_only: bool) -> impl Iterator<Item = (&'static str, &Py<PyAny>)> {
        let all = [
            ("obs", &self.obs.array),
            ("rewards", &self.rewards.array),
            ("terminated", &self.terminated.array),
            ("truncated", &self.truncated.array),
            ("final_obs", &self.final_obs.array),
            ("end_reason", &self.end_reason.array),
            ("episode_return", &self.episode_return.array),
            ("episode_length", &self.episode_length.array),
            ("final_metrics", &self.final_metrics.array),
        ];
        all.into_iter().skip(if episode_only { 4 } else { 0 })
    }

    /// The first `k` rows of every buffer.
    ///
    /// # Safety
    /// As [`Outputs::view`].
    unsafe fn view_rows(&self, k: usize) -> StepBuffers<'_> {
        // SAFETY: the caller's contract.
        let v = unsafe { self.view() };
        let (od, md) = (v.obs.len() / v.rewards.len().max(1), v.final_metrics.len() / v.rewards.len().max(1));
        StepBuffers {
            obs: &mut v.obs[..k * od],
            rewards: &mut v.rewards[..k],
            terminated: &mut v.terminated[..k],
            truncated: &mut v.truncated[..k],
            final_obs: &mut v.final_obs[..k * od],
            end_reason: &mut v.end_reason[..k],
            episode_return: &mut v.episode_return[..k],
            episode_length: &mut v.episode_length[..k],
            final_metrics: &mut v.final_metrics[..k * md],
        }
    }

    /// # Safety
    /// As [`Buffer::slice`]: called only while `&mut NativeBatch` is held.
    unsafe fn view(&self) -> StepBuffers<'_> {
        // SAFETY: each buffer is distinct memory; exclusivity is the caller's.
        unsafe {
            StepBuffers {
                obs: self.obs.slice(),
                rewards: self.rewards.slice(),
                terminated: self.terminated.slice(),
                truncated: self.truncated.slice(),
                final_obs: self.final_obs.slice(),
                end_reason: self.end_reason.slice(),
                episode_return: self.episode_return.slice(),
                episode_length: self.episode_length.slice(),
                final_metrics: self.final_metrics.slice(),
            }
        }
    }
}

/// A batch of N envs of one task, stepped in Rust. The Python package wraps it; its output
/// arrays (`obs`, `rewards`, ...) are allocated once and overwritten in place by every step.
#[pyclass(module = "wheelgym._native", name = "Batch")]
pub struct NativeBatch {
    /// `None` once closed: the envs' memory is released.
    batch: Option<AnyBatch>,
    out: Outputs,
    env_id: &'static str,
    config_toml: String,
    fork_generation: u64,
    num_envs: usize,
    /// Read-only views of `obs`, `rewards`, `terminated`, `truncated`, as `step` returns them.
    views: [Py<PyAny>; 4],
    /// Results of `send`s not yet `recv`ed, for the asynchronous API (allocated at the first
    /// `send`, then reused).
    ring: Option<Ring>,
    /// Which outputs `episode_outputs` describes: the step buffers, or a ring slot.
    last_slot: Option<(usize, usize)>,
    /// Env ids of the latest `send`, reused.
    ids: Vec<u32>,
    /// The episode infos of `step_vector`: the names, and recent steps' arrays to reuse.
    infos: crate::infos::InfoCache,
    /// `step_vector`'s copy of small action arrays (see [`SMALL_ACTIONS`]), sized at
    /// construction for this batch's actions when they are small, else empty.
    small: SmallActions,
}

/// Action arrays of at most this many bytes are copied by `step_vector` into the batch's own
/// buffer under the GIL, not borrowed for the step: numpy's borrow bookkeeping (a shared
/// borrow registered and released in its global table) costs more than such a copy, a tenth
/// of a step at N = 1.
const SMALL_ACTIONS: usize = 1024;

/// The buffers of [`SMALL_ACTIONS`] copies: choices for a `Discrete` task, float rows else.
#[derive(Default)]
struct SmallActions {
    choices: Vec<i64>,
    rows: Vec<f32>,
}

impl SmallActions {
    /// Buffers for `n` envs' actions of `spec`'s kind, when they are small.
    fn for_actions(n: usize, spec: &env_core::tasks::TaskSpec) -> Self {
        let mut s = SmallActions::default();
        match spec.action_kind {
            env_core::tasks::ActionKind::Discrete(_) if n * 8 <= SMALL_ACTIONS => s.choices = vec![0; n],
            env_core::tasks::ActionKind::Continuous if n * spec.action_dim() * 4 <= SMALL_ACTIONS => {
                s.rows = vec![0.0; n * spec.action_dim()]
            }
            _ => {}
        }
        s
    }
}

/// The usual `Discrete(k)` actions, an int64 array of one choice per env (`out.len()` of
/// them, contiguous), checked and written into `out` as float32: false (nothing written) for
/// any other kind of array, and an `ActionError` naming the first env whose choice is not in
/// `0..k`.
pub fn discrete_choices_into(actions: &Bound<'_, PyAny>, k: u32, out: &mut [f32]) -> PyResult<bool> {
    let Ok(arr) = actions.cast::<PyArray1<i64>>() else { return Ok(false) };
    // SAFETY: the GIL is held and no Python code runs while the choices are read (into the
    // caller's rows, before any step releases the GIL); no Rust reference to the array exists.
    let Ok(a) = (unsafe { arr.as_slice() }) else { return Ok(false) };
    if a.len() != out.len() {
        return Ok(false);
    }
    env_core::batch::check_choices(a, k).map_err(batch_error)?;
    env_core::batch::choices_into_rows(a, k, out);
    Ok(true)
}

/// The usual actions of the vector env's one-call step (`step_vector`), ready to step.
pub enum VectorActions<'py> {
    /// `Discrete` choices, checked and converted into the caller's float32 rows.
    Converted,
    /// A C-contiguous float32 `[N, A]` array, borrowed read-only.
    Rows(PyReadonlyArray2<'py, f32>),
}

impl VectorActions<'_> {
    /// The float32 actions: the array's, or the caller's converted `rows`.
    pub fn slice<'a>(&'a self, rows: &'a [f32]) -> PyResult<&'a [f32]> {
        match self {
            VectorActions::Converted => Ok(rows),
            VectorActions::Rows(ro) => {
                ro.as_slice().map_err(|_| action_error("actions: expected a C-contiguous array".into()))
            }
        }
    }
}

/// Takes `actions` for a one-call step of `n` envs with `ad` action entries: for a
/// `Discrete(k)` task (`discrete`) an int64 array of one choice per env, converted into
/// `rows` ([`discrete_choices_into`]), else a C-contiguous float32 `[n, ad]` array. None for
/// any other actions (the caller's general path converts or rejects them); an `ActionError`
/// for a bad choice or an array borrowed mutably elsewhere.
pub fn vector_actions<'py>(
    actions: &Bound<'py, PyAny>,
    discrete: Option<u32>,
    n: usize,
    ad: usize,
    rows: &mut [f32],
) -> PyResult<Option<VectorActions<'py>>> {
    if let Some(k) = discrete {
        return Ok(discrete_choices_into(actions, k, rows)?.then_some(VectorActions::Converted));
    }
    Ok(float_rows(actions, n, ad)?.map(VectorActions::Rows))
}

/// The usual continuous actions of a one-call step, borrowed read-only: a C-contiguous float32
/// `[n, ad]` array. None for any other actions; an `ActionError` for an array borrowed
/// mutably elsewhere.
fn float_rows<'py>(actions: &Bound<'py, PyAny>, n: usize, ad: usize) -> PyResult<Option<PyReadonlyArray2<'py, f32>>> {
    float_rows_array(actions, n, ad).map(borrowed).transpose()
}

/// The array of [`float_rows`], not yet borrowed.
fn float_rows_array<'a, 'py>(
    actions: &'a Bound<'py, PyAny>,
    n: usize,
    ad: usize,
) -> Option<&'a Bound<'py, PyArray2<f32>>> {
    let arr = actions.cast::<PyArray2<f32>>().ok()?;
    (arr.shape() == [n, ad] && arr.is_c_contiguous()).then_some(arr)
}

/// The usual `Discrete(k)` actions of the vector env's one-call step: a C-contiguous int64
/// array of one choice per env (`n` of them), not yet borrowed or copied. None for any other
/// actions (the caller's general path converts or rejects them). The batch checks the choices.
fn choice_array_of<'a, 'py>(actions: &'a Bound<'py, PyAny>, n: usize) -> Option<&'a Bound<'py, PyArray1<i64>>> {
    let arr = actions.cast::<PyArray1<i64>>().ok()?;
    (arr.len() == n && arr.is_c_contiguous()).then_some(arr)
}

/// Copies a contiguous array's data into `into` under the GIL; false, with nothing copied, when
/// the lengths differ.
fn copy_small<T: numpy::Element + Copy>(
    arr: &Bound<'_, numpy::PyArray<T, impl numpy::ndarray::Dimension>>,
    into: &mut [T],
) -> bool {
    // SAFETY: the GIL is held and no Python code runs while the data is copied; no Rust
    // reference to the array exists here (the one-call step holds none, and a mutable borrow
    // elsewhere would be another extension's, writing without the GIL, which numpy's borrow
    // flags would not stop either); the array was checked C-contiguous.
    match unsafe { arr.as_slice() } {
        Ok(a) if a.len() == into.len() => {
            into.copy_from_slice(a);
            true
        }
        _ => false,
    }
}

/// `arr` borrowed read-only for the step: an `ActionError` for an array borrowed mutably
/// elsewhere.
fn borrowed<'py, T: numpy::Element, D: numpy::ndarray::Dimension>(
    arr: &Bound<'py, numpy::PyArray<T, D>>,
) -> PyResult<numpy::PyReadonlyArray<'py, T, D>> {
    arr.try_readonly().map_err(|e| action_error(format!("actions: {e}")))
}

/// `step_vector`'s actions, borrowed read-only for the step, or copied (small ones).
enum Held<'py, 's> {
    Rows(PyReadonlyArray2<'py, f32>),
    Choices(PyReadonlyArray1<'py, i64>),
    CopiedRows(&'s [f32]),
    CopiedChoices(&'s [i64]),
}

/// `step_vector`'s actions, ready for the batch.
#[derive(Clone, Copy)]
enum Ready<'a> {
    Rows(&'a [f32]),
    Choices(&'a [i64]),
}

impl Held<'_, '_> {
    /// The actions' data (both arrays were checked contiguous).
    fn ready(&self) -> PyResult<Ready<'_>> {
        let contiguous = |_| action_error("actions: expected a C-contiguous array".into());
        Ok(match self {
            Held::Rows(r) => Ready::Rows(r.as_slice().map_err(contiguous)?),
            Held::Choices(c) => Ready::Choices(c.as_slice().map_err(contiguous)?),
            Held::CopiedRows(r) => Ready::Rows(r),
            Held::CopiedChoices(c) => Ready::Choices(c),
        })
    }

    /// `actions` as `step_vector` steps them: a small array copied into `small`, a larger one
    /// borrowed; None for any other actions.
    fn of<'py, 's>(
        actions: &Bound<'py, PyAny>,
        spec: &env_core::tasks::TaskSpec,
        n: usize,
        small: &'s mut SmallActions,
    ) -> PyResult<Option<Held<'py, 's>>> {
        Ok(match spec.action_kind {
            env_core::tasks::ActionKind::Discrete(_) => match choice_array_of(actions, n) {
                Some(arr) if !small.choices.is_empty() && copy_small(arr, &mut small.choices) => {
                    Some(Held::CopiedChoices(&small.choices))
                }
                Some(arr) => Some(Held::Choices(borrowed(arr)?)),
                None => None,
            },
            env_core::tasks::ActionKind::Continuous => match float_rows_array(actions, n, spec.action_dim()) {
                Some(arr) if !small.rows.is_empty() && copy_small(arr, &mut small.rows) => {
                    Some(Held::CopiedRows(&small.rows))
                }
                Some(arr) => Some(Held::Rows(borrowed(arr)?)),
                None => None,
            },
        })
    }
}

/// The error of a call on a closed batch.
fn closed() -> PyErr {
    crate::errors::wheelgym_error("the environment is closed".into())
}

/// The control period of an open batch (0 once closed).
fn spec_period(batch: &Option<AnyBatch>) -> f64 {
    batch.as_ref().map_or(0.0, |b| b.spec().control_period)
}

/// Output buffers for the asynchronous API: one set per request in flight.
struct Ring {
    slots: Vec<(Outputs, Buffer<u32>)>,
    /// (slot, rows, was a reset, any episode ended), oldest first.
    queue: std::collections::VecDeque<(usize, usize, bool, bool)>,
    next: usize,
}

/// A config table from `config` (a TOML path, a dict or None) with `overrides` applied.
pub fn load_table(config: Option<&Bound<'_, PyAny>>, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<toml::Table> {
    let mut table = match config {
        None => toml::Table::new(),
        Some(c) if c.is_none() => toml::Table::new(),
        Some(c) => {
            if let Ok(d) = c.cast::<PyDict>() {
                dict_to_table(d, "")?
            } else if c.is_instance_of::<PyString>() || c.hasattr("__fspath__")? {
                let path: std::path::PathBuf = c.extract()?;
                load_file(&path).map_err(|e| config_error(&e))?
            } else {
                return Err(config_message(format!(
                    "config: expected a path to a TOML file, a dict or None, got {}",
                    c.get_type().name()?
                )));
            }
        }
    };
    if let Some(o) = overrides {
        let mut pairs = Vec::with_capacity(o.len());
        for (k, v) in o.iter() {
            let key: String =
                k.extract().map_err(|_| config_message(format!("overrides: keys must be dotted strings, got {k}")))?;
            let value = to_toml(&v, &key)?;
            pairs.push((key, value));
        }
        apply_overrides(&mut table, &pairs).map_err(|e| config_error(&e))?;
    }
    Ok(table)
}

/// One space entry as Python sees it: (name, unit, low, high, description).
pub type EntryTuple = (String, &'static str, f32, f32, String);

fn space_info(entries: &[env_core::tasks::SpaceEntry]) -> Vec<EntryTuple> {
    entries.iter().map(|e| (e.name.clone(), e.unit, e.low, e.high, e.doc.clone())).collect()
}

impl NativeBatch {
    fn inner(&self) -> PyResult<&AnyBatch> {
        self.batch.as_ref().ok_or_else(closed)
    }

    fn inner_mut(&mut self) -> PyResult<&mut AnyBatch> {
        self.batch.as_mut().ok_or_else(closed)
    }

    /// Rebuilds the thread pool when this process is a fork child of the one that built it.
    fn after_fork(&mut self) -> PyResult<()> {
        let g = crate::fork::generation();
        if g != self.fork_generation {
            self.inner_mut()?.rebuild_thread_pool().map_err(batch_error)?;
            self.fork_generation = g;
        }
        Ok(())
    }

    fn readout(&self, py: Python<'_>, what: &str) -> PyResult<Py<PyArray2<f64>>> {
        let inner = self.inner()?;
        let spec = inner.spec();
        let cols = match what {
            "state" => spec.state_names.len(),
            "params" => spec.param_names.len(),
            _ => spec.metric_names.len(),
        };
        let n = inner.num_envs();
        let mut v = vec![0.0; n * cols];
        match what {
            "state" => inner.state(&mut v),
            "params" => inner.params(&mut v),
            _ => inner.metrics(&mut v),
        }
        .map_err(batch_error)?;
        let a = PyArray1::from_vec(py, v).reshape([n, cols])?;
        Ok(a.unbind())
    }
}

impl NativeBatch {
    /// `send` with its ids already read.
    fn send_with(&mut self, py: Python<'_>, actions: &Bound<'_, PyAny>, ids: &Option<Vec<u32>>) -> PyResult<()> {
        let ad = self.inner()?.spec().action_dim();
        let k = ids.as_ref().map_or(self.num_envs, |v| v.len());
        let arr = check_actions(actions, k, ad)?;
        let ro = arr.try_readonly().map_err(|e| action_error(format!("actions: {e}")))?;
        let a = ro.as_slice().map_err(|_| action_error("actions: expected a C-contiguous array".into()))?;
        let slot = self.ring_slot(py)?;
        let ring = self.ring.as_mut().expect("made by ring_slot");
        let (out, id_buf) = &ring.slots[slot];
        // SAFETY: `&mut self` is held; no other Rust reference to the slot's buffers exists.
        let view = unsafe { out.view_rows(k) };
        let inner = self.batch.as_mut().expect("checked open");
        py.detach(|| match ids {
            Some(v) => inner.step_subset(v, a, view),
            None => inner.step(a, view),
        })
        .map_err(batch_error)?;
        // SAFETY: as above.
        let (reasons, idv) = unsafe { (out.end_reason.slice(), id_buf.slice()) };
        let ended = reasons[..k].iter().any(|&r| r != 0);
        match ids {
            Some(v) => idv[..k].copy_from_slice(v),
            None => idv.iter_mut().enumerate().for_each(|(i, x)| *x = i as u32),
        }
        ring.queue.push_back((slot, k, false, ended));
        Ok(())
    }

    /// `send_reset` with its ids already read.
    fn send_reset_with(&mut self, py: Python<'_>, ids: &Option<Vec<u32>>, seed: Option<u64>) -> PyResult<()> {
        let od = self.inner()?.spec().obs_dim();
        let k = ids.as_ref().map_or(self.num_envs, |v| v.len());
        let slot = self.ring_slot(py)?;
        let ring = self.ring.as_mut().expect("made by ring_slot");
        let (out, id_buf) = &ring.slots[slot];
        // SAFETY: `&mut self` is held; no other Rust reference to the slot's buffers exists.
        let (obs, idv, rew, term, trunc) = unsafe {
            (out.obs.slice(), id_buf.slice(), out.rewards.slice(), out.terminated.slice(), out.truncated.slice())
        };
        let inner = self.batch.as_mut().expect("checked open");
        let obs = &mut obs[..k * od];
        py.detach(|| match ids {
            Some(v) => inner.reset_subset(v, seed, obs),
            None => inner.reset(seed, obs),
        })
        .map_err(batch_error)?;
        rew[..k].fill(0.0);
        term[..k].fill(false);
        trunc[..k].fill(false);
        match ids {
            Some(v) => idv[..k].copy_from_slice(v),
            None => idv.iter_mut().enumerate().for_each(|(i, x)| *x = i as u32),
        }
        ring.queue.push_back((slot, k, true, false));
        Ok(())
    }

    /// The env ids of a `send` (None: every env), read into the reused `self.ids` and taken
    /// out of it (give it back with `self.ids = ids` when done, so sends allocate nothing).
    fn ids_of(&mut self, env_ids: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Vec<u32>>> {
        let Some(e) = env_ids.filter(|e| !e.is_none()) else { return Ok(None) };
        env_ids_into(e, self.num_envs, &mut self.ids)?;
        Ok(Some(std::mem::take(&mut self.ids)))
    }

    /// A free ring slot (the one free the longest), or the error when `ASYNC_MAX_IN_FLIGHT`
    /// requests wait for `recv`. Slots are allocated as first needed, then reused.
    fn ring_slot(&mut self, py: Python<'_>) -> PyResult<usize> {
        let n = self.num_envs;
        let ring = self.ring.get_or_insert_with(|| Ring {
            slots: Vec::with_capacity(ASYNC_MAX_IN_FLIGHT),
            queue: std::collections::VecDeque::with_capacity(ASYNC_MAX_IN_FLIGHT),
            next: 0,
        });
        if ring.queue.len() >= ASYNC_MAX_IN_FLIGHT {
            return Err(wheelgym_error(format!("{} requests already in flight; recv() first", ring.queue.len())));
        }
        let m = ring.slots.len();
        let free = (0..m).map(|j| (ring.next + j) % m.max(1)).find(|j| ring.queue.iter().all(|q| q.0 != *j));
        let slot = match free {
            Some(j) => j,
            None => {
                let spec = self.batch.as_ref().expect("checked open").spec();
                ring.slots.push((Outputs::new(py, n, spec)?, Buffer::new_1d(py, n)?));
                m
            }
        };
        ring.next = slot + 1;
        Ok(slot)
    }
}

/// Most `send`s in flight in-process (each has its own output buffers).
const ASYNC_MAX_IN_FLIGHT: usize = 16;

fn rows<'py>(py: Python<'py>, a: &Py<PyAny>, k: usize) -> PyResult<Bound<'py, PyAny>> {
    let v = a.bind(py).get_item(pyo3::types::PySlice::new(py, 0, k as isize, 1))?;
    v.getattr("flags")?.setattr("writeable", false)?;
    Ok(v)
}

#[pymethods]
impl NativeBatch {
    /// Builds a batch: `config` is a path to a TOML scenario, a dict of the same shape, or None
    /// for the shipped default; `overrides` maps dotted keys to values.
    #[new]
    #[allow(clippy::too_many_arguments)] // the Python constructor's keyword arguments
    #[pyo3(signature = (env_id, num_envs, config=None, overrides=None, seed=0, autoreset_mode="next_step", num_threads=None))]
    fn new(
        py: Python<'_>,
        env_id: &str,
        num_envs: usize,
        config: Option<&Bound<'_, PyAny>>,
        overrides: Option<&Bound<'_, PyDict>>,
        seed: u64,
        autoreset_mode: &str,
        num_threads: Option<usize>,
    ) -> PyResult<Self> {
        let mode: AutoresetMode = autoreset_mode.parse().map_err(config_message)?;
        let table = load_table(config, overrides)?;
        let config_toml = toml::to_string(&table).unwrap_or_default();
        let inner = py
            .detach(|| AnyBatch::build(env_id, &table, num_envs, seed, mode, Threads::Own(num_threads)))
            .map_err(build_error)?;
        let env_id = inner.env_id();
        let out = Outputs::new(py, num_envs, inner.spec())?;
        let ro = |a: &Py<PyAny>| -> PyResult<Py<PyAny>> {
            let v = a.bind(py).call_method0("view")?;
            v.getattr("flags")?.setattr("writeable", false)?;
            Ok(v.unbind())
        };
        let views =
            [ro(&out.obs.array)?, ro(&out.rewards.array)?, ro(&out.terminated.array)?, ro(&out.truncated.array)?];
        let spec = inner.spec();
        let small = SmallActions::for_actions(num_envs, spec);
        let name = |s: &str| PyString::new(py, s).into_any().unbind();
        let infos = crate::infos::InfoCache::new(
            spec.end_reason_names().into_iter().map(name).collect(),
            spec.metric_names.iter().map(|s| name(s)).collect(),
        );
        Ok(NativeBatch {
            infos,
            views,
            batch: Some(inner),
            out,
            env_id,
            config_toml,
            fork_generation: crate::fork::generation(),
            num_envs,
            ring: None,
            last_slot: None,
            ids: Vec::new(),
            small,
        })
    }

    /// The environment id.
    #[getter]
    fn env_id(&self) -> &'static str {
        self.env_id
    }

    /// The effective config (after overrides) as TOML text; keys not given take defaults.
    #[getter]
    fn config_toml(&self) -> &str {
        &self.config_toml
    }

    /// Number of envs.
    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// Threads stepping the batch.
    #[getter]
    fn num_threads(&self) -> PyResult<usize> {
        Ok(self.inner()?.num_threads())
    }

    /// `next_step`, `same_step` or `disabled`.
    #[getter]
    fn autoreset_mode(&self) -> PyResult<&'static str> {
        Ok(self.inner()?.autoreset_mode().name())
    }

    /// Steps after which an episode is truncated.
    #[getter]
    fn max_episode_steps(&self) -> PyResult<u64> {
        Ok(self.inner()?.spec().max_episode_steps)
    }

    /// Simulated seconds per step.
    #[getter]
    fn control_period(&self) -> PyResult<f64> {
        Ok(self.inner()?.spec().control_period)
    }

    /// Observation entries: (name, unit, low, high, description).
    #[getter]
    fn observation_entries(&self) -> PyResult<Vec<EntryTuple>> {
        Ok(space_info(&self.inner()?.spec().observation))
    }

    /// Action entries: (name, unit, low, high, description).
    #[getter]
    fn action_entries(&self) -> PyResult<Vec<EntryTuple>> {
        Ok(space_info(&self.inner()?.spec().action))
    }

    /// Names of the `state()` columns.
    #[getter]
    fn state_names(&self) -> PyResult<Vec<String>> {
        Ok(self.inner()?.spec().state_names.clone())
    }

    /// Names of the `params()` columns.
    #[getter]
    fn param_names(&self) -> PyResult<Vec<String>> {
        Ok(self.inner()?.spec().param_names.clone())
    }

    /// Names of the `metrics()` and `final_metrics` columns.
    #[getter]
    fn metric_names(&self) -> PyResult<Vec<String>> {
        Ok(self.inner()?.spec().metric_names.clone())
    }

    /// Names of the `end_reason` codes, indexed by code.
    #[getter]
    fn end_reason_names(&self) -> PyResult<Vec<&'static str>> {
        Ok(self.inner()?.spec().end_reason_names())
    }

    /// The end reasons by code: (name, kind, meaning), kind `"termination"`, `"truncation"` or
    /// `""` (code 0, running).
    #[getter]
    fn end_reasons(&self) -> PyResult<Vec<(&'static str, &'static str, &'static str)>> {
        Ok(self.inner()?.spec().end_reasons())
    }

    /// The output arrays, allocated once and overwritten by every step: a dict of `obs`,
    /// `rewards`, `terminated`, `truncated`, `final_obs`, `end_reason`, `episode_return`,
    /// `episode_length`, `final_metrics`.
    fn buffers<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, a) in self.out.named(false) {
            d.set_item(name, a.bind(py))?;
        }
        Ok(d)
    }

    /// Resets every env (or those where `mask` is true), re-seeding them first when `seed` is
    /// given; writes the first observations into `obs` and returns its read-only view.
    #[pyo3(signature = (seed=None, mask=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        mask: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.after_fork()?;
        let n = self.num_envs;
        let mask_vec = mask.filter(|m| !m.is_none()).map(|m| reset_mask(m, n)).transpose()?;
        // SAFETY: `&mut self` is held; no other Rust reference to the buffers exists.
        let obs = unsafe { self.out.obs.slice() };
        let inner = self.batch.as_mut().expect("checked open by after_fork");
        py.detach(|| match &mask_vec {
            Some(m) => inner.reset_masked(m, seed, obs),
            None => inner.reset(seed, obs),
        })
        .map_err(batch_error)?;
        Ok(self.views[0].bind(py).clone())
    }

    /// Steps every env with `actions`, a C-contiguous float32 array `[N, action_dim]`, writing
    /// the outputs in place, with the GIL released. Returns `(obs, rewards, terminated,
    /// truncated, any_ended)`: read-only views of the output arrays (the same every step).
    fn step<'py>(&mut self, py: Python<'py>, actions: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyTuple>> {
        self.after_fork()?;
        let (n, ad) = (self.num_envs, self.inner()?.spec().action_dim());
        let arr = check_actions(actions, n, ad)?;
        let ro = arr.try_readonly().map_err(|e| action_error(format!("actions: {e}")))?;
        let a = ro.as_slice().map_err(|_| action_error("actions: expected a C-contiguous array".into()))?;
        // SAFETY: `&mut self` is held; no other Rust reference to the buffers exists.
        let out = unsafe { self.out.view() };
        let inner = self.batch.as_mut().expect("checked open by after_fork");
        py.detach(|| inner.step(a, out)).map_err(batch_error)?;
        self.last_slot = None;
        // SAFETY: as above; the step is done.
        let ended = unsafe { self.out.end_reason.slice() }.iter().any(|&r| r != 0);
        let v = &self.views;
        PyTuple::new(
            py,
            [
                v[0].bind(py).clone(),
                v[1].bind(py).clone(),
                v[2].bind(py).clone(),
                v[3].bind(py).clone(),
                pyo3::types::PyBool::new(py, ended).to_owned().into_any(),
            ],
        )
    }

    /// The vector env's `step` in one call for the usual actions: a C-contiguous float32
    /// `[N, A]` array, or for a `Discrete(n)` task an int64 array `[N]` of one choice per env
    /// (handed to the batch as they are: `Batch::step_choices` checks them, and each stepping
    /// thread converts its own chunk's). Returns `(obs, rewards, terminated, truncated, infos)`,
    /// `infos` the episode infos (see `episode_infos`) or None when no episode ended; or None,
    /// stepping nothing, for any other actions (the caller converts or rejects them and calls
    /// `step`). An out-of-range choice is an `ActionError` and steps nothing.
    fn step_vector<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<Option<Bound<'py, PyTuple>>> {
        self.after_fork()?;
        // The batch and the copy's buffer borrowed apart (`inner` would borrow all of `self`).
        let spec = self.batch.as_ref().ok_or_else(closed)?.spec();
        let n = self.num_envs;
        // A Discrete task's choices go to the batch as they are: it checks them, and each
        // stepping thread converts its own chunk's.
        let Some(held) = Held::of(actions, spec, n, &mut self.small)? else { return Ok(None) };
        let actions = held.ready()?;
        // SAFETY: `&mut self` is held; no other Rust reference to the buffers exists.
        let out = unsafe { self.out.view() };
        let dt = spec_period(&self.batch);
        let inner = self.batch.as_mut().expect("checked open by after_fork");
        let infos = if inner.num_threads() > 1 {
            // On several threads the episode infos are filled by the stepping threads, each
            // chunk as it is stepped, where its episode outputs were just written.
            let fill = self.infos.prepare(py, n, dt)?;
            let observe = |c: env_core::batch::ChunkEpisodes<'_>| fill.chunk(c);
            let stepped = py.detach(|| match actions {
                Ready::Rows(a) => inner.step_observed(a, out, &observe),
                Ready::Choices(c) => inner.step_choices_observed(c, out, &observe),
            });
            let done = fill.done();
            drop(held);
            if let Err(e) = stepped {
                self.infos.release(done);
                return Err(batch_error(e));
            }
            // SAFETY: as above; the step is done, and this is read only.
            let reason = unsafe { self.out.end_reason.slice() };
            self.infos.finish(py, done, reason)?
        } else {
            // In the calling thread alone the fill has nothing to gain (the step's outputs are
            // no warmer right after it), and most steps of a small batch end no episode.
            py.detach(|| match actions {
                Ready::Rows(a) => inner.step(a, out),
                Ready::Choices(c) => inner.step_choices(c, out),
            })
            .map_err(batch_error)?;
            drop(held);
            let o = &self.out;
            // SAFETY (the slices): as above; the step is done, and these are read only.
            let reason = unsafe { o.end_reason.slice() };
            let rows = || unsafe {
                crate::infos::EpisodeRows {
                    reason,
                    ret: o.episode_return.slice(),
                    len: o.episode_length.slice(),
                    metrics: o.final_metrics.slice(),
                }
            };
            let ended = reason.iter().any(|&r| r != 0);
            self.infos.step_infos(py, ended, rows, dt)?
        };
        self.last_slot = None;
        let v = &self.views;
        Ok(Some(PyTuple::new(
            py,
            [v[0].bind(py).clone(), v[1].bind(py).clone(), v[2].bind(py).clone(), v[3].bind(py).clone(), infos],
        )?))
    }

    /// Steps the envs `env_ids` (all when None) with `actions` (float32 `[len(env_ids), A]`)
    /// at once, in-process; `recv()` returns the outputs. The same API as a server batch's,
    /// without the overlap (the step is done when `send` returns).
    #[pyo3(signature = (actions, env_ids=None))]
    fn send(&mut self, py: Python<'_>, actions: &Bound<'_, PyAny>, env_ids: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        self.after_fork()?;
        let ids = self.ids_of(env_ids)?;
        let r = self.send_with(py, actions, &ids);
        if let Some(v) = ids {
            self.ids = v;
        }
        r
    }

    /// Resets the envs `env_ids` (all when None) at once, re-seeding them first when `seed` is
    /// given; `recv()` returns their first observations.
    #[pyo3(signature = (env_ids=None, seed=None))]
    fn send_reset(&mut self, py: Python<'_>, env_ids: Option<&Bound<'_, PyAny>>, seed: Option<u64>) -> PyResult<()> {
        self.after_fork()?;
        let ids = self.ids_of(env_ids)?;
        let r = self.send_reset_with(py, &ids, seed);
        if let Some(v) = ids {
            self.ids = v;
        }
        r
    }

    /// The outputs of the oldest `send`/`send_reset`: `(env_ids, obs, rewards, terminated,
    /// truncated, any_ended)`, read-only views valid until that slot is reused (after 16
    /// further sends).
    fn recv<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        self.inner()?;
        let (slot, k, _reset, ended) = self
            .ring
            .as_mut()
            .and_then(|r| r.queue.pop_front())
            .ok_or_else(|| wheelgym_error("no request in flight: send() first".into()))?;
        let ring = self.ring.as_ref().expect("popped from it");
        let (out, ids) = &ring.slots[slot];
        self.last_slot = Some((slot, k));
        PyTuple::new(
            py,
            [
                rows(py, &ids.array, k)?,
                rows(py, &out.obs.array, k)?,
                rows(py, &out.rewards.array, k)?,
                rows(py, &out.terminated.array, k)?,
                rows(py, &out.truncated.array, k)?,
                pyo3::types::PyBool::new(py, ended).to_owned().into_any(),
            ],
        )
    }

    /// Requests sent and not yet received.
    #[getter]
    fn in_flight(&self) -> usize {
        self.ring.as_ref().map_or(0, |r| r.queue.len())
    }

    /// The episode outputs of the latest step (the arrays `buffers()` also gives) or of the
    /// latest `recv`: `final_obs`, `end_reason`, `episode_return`, `episode_length`,
    /// `final_metrics`.
    fn episode_outputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        if let (Some((slot, k)), Some(ring)) = (self.last_slot, self.ring.as_ref()) {
            for (name, a) in ring.slots[slot].0.named(true) {
                d.set_item(name, rows(py, a, k)?)?;
            }
            return Ok(d);
        }
        for (name, a) in self.out.named(true) {
            d.set_item(name, a.bind(py))?;
        }
        Ok(d)
    }

    /// The baseline controller's actions for the envs' current sensor readings, `[N, A]`.
    fn baseline_actions<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        self.after_fork()?;
        let inner = self.inner()?;
        let (n, ad) = (self.num_envs, inner.spec().action_dim());
        let mut v = vec![0.0f32; n * ad];
        py.detach(|| inner.baseline_actions(&mut v)).map_err(batch_error)?;
        PyArray1::from_vec(py, v).reshape([n, ad])
    }

    /// The physical state, `[N, len(state_names)]`, SI units.
    fn state(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        self.readout(py, "state")
    }

    /// The parameters in use, `[N, len(param_names)]`.
    fn params(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        self.readout(py, "params")
    }

    /// The running episodes' metrics, `[N, len(metric_names)]`.
    fn metrics(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        self.readout(py, "metrics")
    }

    /// What to draw of env `index` now: its scene ([`env_core::scene::Scene`]) as JSON text,
    /// which `wheelgym.render` draws.
    fn scene_json(&self, index: usize) -> PyResult<String> {
        let n = self.num_envs;
        let scene = self.inner()?.scene(index).ok_or_else(|| {
            pyo3::exceptions::PyIndexError::new_err(format!("env index {index} out of range for {n} envs"))
        })?;
        Ok(serde_json::to_string(&scene).expect("scenes serialize"))
    }

    /// Every env's linear model (or those of the env indices `envs`) of its own dynamics about
    /// `about` (`"current"`: its state with the last action held; or a named equilibrium of
    /// `equilibria` at forward `speed`, m/s): a
    /// list of dicts with the matrices `a`, `b`, `c`, `d` (2-D float64), the operating point
    /// `x0`, `u0`, `y0`, the inputs' `action_scale`, the `state_names`, `input_names`,
    /// `output_names` and `about`. A bad operating point is a `ValueError`.
    #[pyo3(signature = (about="current", speed=None, envs=None))]
    fn linearize<'py>(
        &self,
        py: Python<'py>,
        about: &str,
        speed: Option<f64>,
        envs: Option<Vec<usize>>,
    ) -> PyResult<Bound<'py, PyList>> {
        let inner = self.inner()?;
        let models = py
            .detach(|| match &envs {
                None => inner.linearize(about, speed),
                Some(ids) => ids.iter().map(|&i| inner.linearize_env(i, about, speed)).collect(),
            })
            .map_err(pyo3::exceptions::PyValueError::new_err)?;
        let out = PyList::empty(py);
        for m in models {
            out.append(model_dict(py, m)?)?;
        }
        Ok(out)
    }

    /// The named equilibria `linearize` accepts besides `"current"`.
    #[getter]
    fn equilibria(&self) -> PyResult<Vec<&'static str>> {
        Ok(self.inner()?.equilibria().to_vec())
    }

    /// `n` when the action is one discrete choice in `0..n` (gymnasium `Discrete(n)`), else
    /// None (a `Box` of `action_entries`).
    #[getter]
    fn discrete_actions(&self) -> PyResult<Option<u32>> {
        Ok(match self.inner()?.spec().action_kind {
            env_core::tasks::ActionKind::Discrete(n) => Some(n),
            env_core::tasks::ActionKind::Continuous => None,
        })
    }

    /// The paper controller and the state feedback, as a dict (see `control::controller_dict`).
    #[getter]
    fn controller<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        crate::control::controller_dict(py, &env_server::protocol::ControllerInfo::of(self.inner()?.spec()))
    }

    /// Env `env`'s open-loop program-motion actions from its state now, `[steps, A]` float32
    /// (`Task::program_actions`: §3's inverse model along the env's path at `speed`); why
    /// there are none is a `ConfigError`.
    fn program_actions<'py>(
        &self,
        py: Python<'py>,
        env: usize,
        speed: f64,
        steps: usize,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let inner = self.inner()?;
        let a = inner.spec().action.len();
        if steps == 0 || steps > 10_000_000 {
            return Err(config_message(format!("program: steps must be in 1..=1e7, got {steps}")));
        }
        let mut v = vec![0.0f32; steps * a];
        py.detach(|| inner.program_actions(env, speed, steps, &mut v)).map_err(config_message)?;
        PyArray1::from_vec(py, v).reshape([steps, a])
    }

    /// Every env's paper-controller gains, `[N, k]` float64.
    fn gains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let inner = self.inner()?;
        let k = inner.spec().controller.dim();
        let mut v = vec![0.0; self.num_envs * k];
        inner.gains(&mut v).map_err(batch_error)?;
        PyArray1::from_vec(py, v).reshape([self.num_envs, k])
    }

    /// Sets every env's paper-controller gains from a flat float64 array of `N * k` values (a
    /// bad gain is a `ConfigError` naming it, with nothing set).
    fn set_gains(&mut self, py: Python<'_>, gains: numpy::PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        let g = gains.as_slice()?;
        let inner = self.inner_mut()?;
        py.detach(|| inner.set_gains(g)).map_err(batch_error)
    }

    /// Every env's action under `controller` now (`"baseline"`, or `"state_feedback"` with the
    /// flat `N * m * n` float64 `gains` about the equilibrium at `speed`), `[N, A]` float32.
    #[pyo3(signature = (controller, gains=None, speed=None))]
    fn controller_actions<'py>(
        &mut self,
        py: Python<'py>,
        controller: &str,
        gains: Option<numpy::PyReadonlyArray1<'_, f64>>,
        speed: Option<f64>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        self.after_fork()?;
        let inner = self.inner()?;
        let g = gains.as_ref().map(|g| g.as_slice()).transpose()?;
        let info = env_server::protocol::ControllerInfo::of(inner.spec());
        let c = crate::control::controller_of(&info, controller, g, speed)?;
        let (n, ad) = (self.num_envs, inner.spec().action_dim());
        let mut v = vec![0.0f32; n * ad];
        py.detach(|| inner.controller_actions(&c, &mut v)).map_err(batch_error)?;
        PyArray1::from_vec(py, v).reshape([n, ad])
    }

    /// `episodes` whole closed-loop episodes per env under `controller` (see
    /// `controller_actions`; the paper controller with the flat `N * k` `gains` or the envs'
    /// own), every env reset with `seed` first (env `i` on stream `i`, or `i mod scenarios`),
    /// stepped inside Rust with the GIL released: a
    /// dict of `returns`, `lengths`, `end_reasons` (`[N, E]`), `metrics` (`[N, E, M]`) and
    /// `env_steps`. Afterwards every episode has ended.
    #[pyo3(signature = (controller, gains=None, episodes=1, seed=0, speed=None, scenarios=None))]
    #[allow(clippy::too_many_arguments)]
    fn evaluate<'py>(
        &mut self,
        py: Python<'py>,
        controller: &str,
        gains: Option<numpy::PyReadonlyArray1<'_, f64>>,
        episodes: usize,
        seed: u64,
        speed: Option<f64>,
        scenarios: Option<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        self.after_fork()?;
        if self.ring.as_ref().is_some_and(|r| !r.queue.is_empty()) {
            return Err(wheelgym_error("evaluate: results of send() are waiting; recv() them first".into()));
        }
        let g = gains.as_ref().map(|g| g.as_slice()).transpose()?;
        let n = self.num_envs;
        let inner = self.batch.as_mut().ok_or_else(|| wheelgym_error("the environment is closed".into()))?;
        let md = inner.spec().metric_names.len();
        let info = env_server::protocol::ControllerInfo::of(inner.spec());
        let c = crate::control::controller_of(&info, controller, g, speed)?;
        let e = py.detach(|| inner.evaluate(&c, episodes, seed, scenarios)).map_err(batch_error)?;
        crate::control::evaluation_dict(py, e, n, md)
    }

    /// Releases the envs and their thread pool; any later use raises. Idempotent.
    fn close(&mut self) {
        self.batch = None;
    }

    /// Whether `close()` was called.
    #[getter]
    fn closed(&self) -> bool {
        self.batch.is_none()
    }
}

/// A linear model as the dict `linearize` returns (2-D float64 matrices, 1-D vectors, names).
pub(crate) fn model_dict(py: Python<'_>, m: env_core::tasks::LinearModel) -> PyResult<Bound<'_, PyDict>> {
    let (n, k, q) = (m.state_names.len(), m.input_names.len(), m.output_names.len());
    let d = PyDict::new(py);
    let mat = |v: Vec<f64>, r: usize, c: usize| PyArray1::from_vec(py, v).reshape([r, c]);
    d.set_item("a", mat(m.a, n, n)?)?;
    d.set_item("b", mat(m.b, n, k)?)?;
    d.set_item("c", mat(m.c, q, n)?)?;
    d.set_item("d", mat(m.d, q, k)?)?;
    d.set_item("x0", PyArray1::from_vec(py, m.x0))?;
    d.set_item("u0", PyArray1::from_vec(py, m.u0))?;
    d.set_item("y0", PyArray1::from_vec(py, m.y0))?;
    d.set_item("action_scale", PyArray1::from_vec(py, m.action_scale))?;
    d.set_item("state_names", m.state_names)?;
    d.set_item("input_names", m.input_names)?;
    d.set_item("output_names", m.output_names)?;
    d.set_item("about", m.about)?;
    Ok(d)
}

fn describe(obj: &Bound<'_, PyAny>) -> (String, String) {
    let dtype = obj
        .getattr("dtype")
        .map(|d| d.to_string())
        .unwrap_or_else(|_| obj.get_type().name().map(|n| n.to_string()).unwrap_or_default());
    let shape = obj.getattr("shape").map(|s| s.to_string()).unwrap_or_else(|_| "(no shape)".into());
    (dtype, format!("of shape {shape}"))
}

/// A `reset_mask` argument (anything numpy can cast to bool) as `n` flags, or an
/// `ActionError` saying what was expected.
pub fn reset_mask(m: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<bool>> {
    let v: Vec<bool> = m
        .call_method1("astype", ("bool",))
        .and_then(|a| a.call_method0("tolist"))
        .and_then(|l| l.extract())
        .map_err(|_| action_error(format!("reset_mask: expected a boolean array of shape ({n},)")))?;
    if v.len() != n {
        return Err(action_error(format!("reset_mask: expected shape ({n},), got {} entries", v.len())));
    }
    Ok(v)
}

/// `actions` as a float32 `[rows, cols]` array, or the `ActionError` saying what came instead.
pub fn check_actions<'a, 'py>(
    actions: &'a Bound<'py, PyAny>,
    rows: usize,
    cols: usize,
) -> PyResult<&'a Bound<'py, PyArray2<f32>>> {
    let arr = actions.cast::<PyArray2<f32>>().map_err(|_| {
        let (dtype, shape) = describe(actions);
        action_error(format!("actions: expected a float32 numpy array of shape ({rows}, {cols}), got {dtype} {shape}"))
    })?;
    if arr.shape() != [rows, cols] {
        return Err(action_error(format!("actions: expected shape ({rows}, {cols}), got {:?}", arr.shape())));
    }
    Ok(arr)
}

/// Reads env ids (any integer array or sequence) into `out`, checking they are in `0..n`;
/// an int64 array is read in place, anything else is converted by numpy first.
pub fn env_ids_into(obj: &Bound<'_, PyAny>, n: usize, out: &mut Vec<u32>) -> PyResult<()> {
    let bad = || action_error("env_ids: expected a 1-d array of env indices".into());
    let arr = match obj.cast::<PyArray1<i64>>() {
        Ok(a) => a.clone(),
        Err(_) => {
            let np = obj.py().import("numpy")?;
            let a = np.call_method1("asarray", (obj,)).map_err(|_| bad())?;
            let kind: String = a.getattr("dtype")?.getattr("kind")?.extract()?;
            if kind != "i" && kind != "u" {
                return Err(action_error(format!("env_ids: expected integers, got dtype {}", a.getattr("dtype")?)));
            }
            a.call_method1("astype", ("int64",))?
                .call_method0("ravel")?
                .cast_into::<PyArray1<i64>>()
                .map_err(|_| bad())?
        }
    };
    let ro = arr.try_readonly().map_err(|_| bad())?;
    let ids = ro.as_slice().map_err(|_| bad())?;
    if ids.is_empty() {
        return Err(action_error("env_ids: expected at least one env".into()));
    }
    out.clear();
    for &i in ids {
        match u32::try_from(i) {
            Ok(u) if (u as usize) < n => out.push(u),
            _ => return Err(action_error(format!("env_ids: index {i} out of range for {n} envs"))),
        }
    }
    Ok(())
}
