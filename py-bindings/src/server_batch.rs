//! `wheelgym._native.ServerBatch`: a session on an env server, with the same methods as
//! `wheelgym._native.Batch`; outputs are read-only numpy views of the shared-memory samples
//! the server wrote, each keeping its sample alive (zero copies).

use crate::batch::{EntryTuple, load_table, reset_mask};
use crate::errors::{action_error, config_message, raise_named, wheelgym_error};
use env_core::tasks::Evaluation;
use env_core::tasks::controllers::Controller;
use env_server::client::{Ask, ClientError, Session};
use env_server::ipc::{MAX_HELD_SAMPLES, ObsSample};
use env_server::protocol::{
    ActKind, ControlArgs, ErrorKind, Layout, OpenRequest, SpecInfo, page_capacity, page_layout,
};
use numpy::ndarray::{ArrayView1, ArrayView2};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use std::cell::Cell;
use std::rc::Rc;
use std::time::Duration;

/// A value carried into and out of `py.detach` on the same thread.
struct SameThread<T>(T);

// SAFETY: `detach` runs its closure on the calling thread (it only releases the GIL), so the
// iceoryx2 ports and samples inside never change thread.
unsafe impl<T> Send for SameThread<T> {}

impl<T> SameThread<T> {
    fn into_inner(self) -> T {
        self.0
    }
}

/// Runs `f` with the GIL released, on this thread.
fn detached<R>(py: Python<'_>, f: impl FnOnce() -> R) -> R {
    let f = SameThread(f);
    py.detach(move || SameThread(f.into_inner()())).into_inner()
}

/// The exception a signal handler raised while a wait was interrupted (Ctrl-C's
/// `KeyboardInterrupt`), kept for the call that waited.
type PendingSignal = Rc<std::cell::RefCell<Option<PyErr>>>;

/// `client_error`, except that an interrupted wait raises what the signal handler raised.
fn wait_error(e: ClientError, pending: &PendingSignal) -> PyErr {
    match e {
        ClientError::Interrupted => pending.borrow_mut().take().unwrap_or_else(|| {
            pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted while waiting for the server")
        }),
        other => client_error(other),
    }
}

/// A client error as the matching `wheelgym` exception.
pub fn client_error(e: ClientError) -> PyErr {
    match e {
        ClientError::Refused { kind: ErrorKind::Config, message } => config_message(message),
        ClientError::Refused { kind: ErrorKind::Action, message } => action_error(message),
        ClientError::Refused { kind: ErrorKind::Env, message } => wheelgym_error(message),
        ClientError::Refused { kind: ErrorKind::Memory, message } => pyo3::exceptions::PyMemoryError::new_err(message),
        ClientError::Usage(m) => wheelgym_error(m),
        other => raise_named("ServerError", other.to_string()),
    }
}

/// The memory behind some output views: a received sample (shared memory, held until every
/// view of it is gone), or a private copy of one when too many samples are held already.
enum Held {
    Sample(ObsSample),
    Copy(Vec<u64>),
}

/// The base object of output arrays: keeps their memory alive.
#[pyclass(module = "wheelgym._native", unsendable)]
pub struct SampleOwner {
    held: Option<Held>,
    counter: Rc<Cell<usize>>,
    fork_generation: u64,
}

impl SampleOwner {
    fn ptr(&self) -> *const u8 {
        match self.held.as_ref().expect("held until dropped") {
            Held::Sample(s) => s.payload().as_ptr(),
            Held::Copy(v) => v.as_ptr() as *const u8,
        }
    }
}

impl Drop for SampleOwner {
    fn drop(&mut self) {
        match self.held.take() {
            // In a forked child the sample belongs to the parent's port: leave it alone.
            Some(Held::Sample(s)) if crate::fork::generation() != self.fork_generation => std::mem::forget(s),
            Some(Held::Sample(_)) => self.counter.set(self.counter.get() - 1),
            _ => {}
        }
    }
}

#[pymethods]
impl SampleOwner {
    /// Whether the views are of the server's shared memory (True) or of a private copy.
    #[getter]
    fn shared(&self) -> bool {
        matches!(self.held, Some(Held::Sample(_)))
    }
}

/// A session on a wheelgym env server, stepping like `wheelgym._native.Batch`.
#[pyclass(module = "wheelgym._native", name = "ServerBatch", unsendable)]
pub struct ServerBatch {
    session: Option<Session>,
    spec: SpecInfo,
    layout: Layout,
    held: Rc<Cell<usize>>,
    /// The latest reply with every env's observation (for composing masked resets).
    last_obs: Option<Py<PyAny>>,
    /// The latest step reply (for `episode_outputs`).
    last_step: Option<Py<SampleOwner>>,
    last_rows: usize,
    ids: Vec<u32>,
    server: String,
    /// What a signal handler raised during a wait.
    pending_signal: PendingSignal,
    /// The process generation that opened the session (see `crate::fork`).
    fork_generation: u64,
    /// `step_vector`'s float32 rows of discrete actions (one per env), allocated once.
    discrete_rows: Vec<f32>,
    /// The episode infos of `step_vector`: the names, and recent steps' arrays to reuse.
    infos: crate::infos::InfoCache,
}

impl Drop for ServerBatch {
    fn drop(&mut self) {
        if crate::fork::generation() != self.fork_generation {
            // A forked child's copy: the session and its ports are the parent's; closing them
            // here would close the parent's session.
            self.last_obs = None;
            self.last_step = None;
            if let Some(s) = self.session.take() {
                std::mem::forget(s);
            }
        }
    }
}

fn view1<'py, T: numpy::Element>(
    _py: Python<'py>,
    owner: &Bound<'py, SampleOwner>,
    offset: usize,
    len: usize,
) -> Bound<'py, PyAny> {
    let p = owner.borrow().ptr();
    // SAFETY: the region is one of the layout's, written by the server for this reply, inside
    // the sample that `owner` keeps alive for as long as the array (its base) lives.
    let v = unsafe { ArrayView1::from_shape_ptr(len, p.add(offset) as *const T) };
    // SAFETY: as above; `owner` becomes the array's base.
    let a = unsafe { PyArray1::borrow_from_array(&v, owner.clone().into_any()) };
    a.readwrite().make_nonwriteable();
    a.into_any()
}

fn view2<'py, T: numpy::Element>(
    py: Python<'py>,
    owner: &Bound<'py, SampleOwner>,
    offset: usize,
    rows: usize,
    cols: usize,
) -> Bound<'py, PyAny> {
    let p = owner.borrow().ptr();
    // SAFETY: as in `view1`.
    let v = unsafe { ArrayView2::from_shape_ptr((rows, cols), p.add(offset) as *const T) };
    // SAFETY: as in `view1`.
    let a = unsafe { PyArray2::borrow_from_array(&v, owner.clone().into_any()) };
    a.readwrite().make_nonwriteable();
    let _ = py;
    a.into_any()
}

impl ServerBatch {
    fn session(&mut self) -> PyResult<&mut Session> {
        if crate::fork::generation() != self.fork_generation {
            return Err(raise_named(
                "ServerError",
                "this server env was opened before the process forked; its shared-memory ports belong to the parent: \
                 open a new env in the child"
                    .into(),
            ));
        }
        match self.session.as_mut() {
            Some(s) if !s.is_closed() => Ok(s),
            Some(_) => Err(raise_named("ServerError", "the server is gone; this env cannot be used any more".into())),
            None => Err(wheelgym_error("the environment is closed".into())),
        }
    }

    /// Sends and receives with the GIL released.
    fn call(&mut self, py: Python<'_>, ask: Ask<'_>) -> PyResult<ObsSample> {
        let pending = self.pending_signal.clone();
        let s = self.session()?;
        detached(py, || s.call(ask)).map_err(|e| wait_error(e, &pending))
    }

    /// [`ServerBatch::call`] waiting for as long as the server lives (an evaluation).
    fn call_patiently(&mut self, py: Python<'_>, ask: Ask<'_>) -> PyResult<ObsSample> {
        let pending = self.pending_signal.clone();
        let s = self.session()?;
        detached(py, || s.call_patiently(ask)).map_err(|e| wait_error(e, &pending))
    }

    /// Stages `values` on the server for the next controller request, in as many requests as
    /// the session's action region needs.
    fn stage(&mut self, py: Python<'_>, values: &[f64]) -> PyResult<()> {
        let total = u32::try_from(values.len())
            .map_err(|_| config_message(format!("{} gain values are too many for one request", values.len())))?;
        let per = (self.layout.act_ids_offset() / 8).max(1);
        let mut bytes = Vec::with_capacity(per * 8);
        for (c, chunk) in values.chunks(per).enumerate() {
            bytes.clear();
            bytes.extend(chunk.iter().flat_map(|v| v.to_le_bytes()));
            let ask = Ask { seed: Some((c * per) as u64), index: total, text: &bytes, ..Ask::of(ActKind::Stage) };
            self.call(py, ask)?;
        }
        Ok(())
    }

    /// The wire arguments of `controller`, its gains staged first.
    fn control_args(
        &mut self,
        py: Python<'_>,
        controller: &Controller<'_>,
        scenarios: Option<usize>,
    ) -> PyResult<ControlArgs> {
        let scenarios = match scenarios {
            Some(m) => u32::try_from(m).map_err(|_| config_message(format!("evaluate: scenarios {m} is too large")))?,
            None => 0,
        };
        Ok(match *controller {
            Controller::Baseline => ControlArgs { controller: ControlArgs::BASELINE, scenarios, ..Default::default() },
            Controller::Gains(g) => {
                self.stage(py, g)?;
                ControlArgs { controller: ControlArgs::GAINS, scenarios, ..Default::default() }
            }
            Controller::StateFeedback { gains, speed } => {
                self.stage(py, gains)?;
                ControlArgs {
                    controller: ControlArgs::STATE_FEEDBACK,
                    has_speed: speed.is_some() as u32,
                    speed: speed.unwrap_or(0.0),
                    scenarios,
                    reserved: 0,
                }
            }
        })
    }

    /// Wraps a reply: shared if fewer than the limit are held, else copied (`used` bytes).
    fn own<'py>(&self, py: Python<'py>, sample: ObsSample, used: usize) -> PyResult<Bound<'py, SampleOwner>> {
        let held = if self.held.get() < MAX_HELD_SAMPLES {
            self.held.set(self.held.get() + 1);
            Held::Sample(sample)
        } else {
            let bytes = &sample.payload()[..used.min(sample.payload().len())];
            let mut v = vec![0u64; bytes.len().div_ceil(8)];
            // SAFETY: `v` has at least `bytes.len()` bytes.
            unsafe { std::ptr::copy_nonoverlapping(bytes.as_ptr(), v.as_mut_ptr() as *mut u8, bytes.len()) };
            Held::Copy(v)
        };
        Bound::new(
            py,
            SampleOwner { held: Some(held), counter: self.held.clone(), fork_generation: self.fork_generation },
        )
    }

    fn step_used(&self, rows: usize) -> usize {
        self.layout.final_metrics + rows * self.layout.metric_dim * 8
    }

    /// The outputs of a step reply as (obs, rewards, terminated, truncated, any_ended).
    fn step_tuple<'py>(&mut self, py: Python<'py>, sample: ObsSample) -> PyResult<(Bound<'py, PyTuple>, usize)> {
        let h = *sample.user_header();
        let rows = h.count as usize;
        let l = self.layout;
        let owner = self.own(py, sample, self.step_used(rows))?;
        let t = PyTuple::new(
            py,
            [
                view2::<f32>(py, &owner, l.obs, rows, l.obs_dim),
                view1::<f32>(py, &owner, l.rewards, rows),
                view1::<bool>(py, &owner, l.terminated, rows),
                view1::<bool>(py, &owner, l.truncated, rows),
                pyo3::types::PyBool::new(py, h.any_ended != 0).to_owned().into_any(),
            ],
        )?;
        self.last_rows = rows;
        self.last_step = Some(owner.unbind());
        Ok((t, rows))
    }

    /// [`step_vector`](ServerBatch::step_vector) with the discrete rows taken out of `self`.
    fn step_vector_with<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        discrete: &mut [f32],
    ) -> PyResult<Option<Bound<'py, PyTuple>>> {
        let (n, ad) = (self.layout.num_envs, self.layout.act_dim);
        let Some(ready) = crate::batch::vector_actions(actions, self.spec.discrete_actions, n, ad, discrete)? else {
            return Ok(None);
        };
        let a = ready.slice(discrete)?;
        let sample = self.call(py, Ask { actions: a, ..Ask::of(ActKind::Step) })?;
        let (t, n_rows) = self.step_tuple(py, sample)?;
        let obs = t.get_item(0)?;
        self.last_obs = Some(obs.clone().unbind());
        let owner = self.last_step.as_ref().expect("set by step_tuple").bind(py);
        let (p, l) = (owner.borrow().ptr(), self.layout);
        // SAFETY: the regions are the layout's, written by the server for this reply, inside
        // the sample that `owner` keeps alive while these slices are read (here, under the
        // GIL); each offset is aligned for its type, as the views of the same regions need.
        let rows = || unsafe {
            crate::infos::EpisodeRows {
                reason: std::slice::from_raw_parts(p.add(l.end_reason), n_rows),
                ret: std::slice::from_raw_parts(p.add(l.episode_return).cast::<f32>(), n_rows),
                len: std::slice::from_raw_parts(p.add(l.episode_length).cast::<u32>(), n_rows),
                metrics: std::slice::from_raw_parts(p.add(l.final_metrics).cast::<f64>(), n_rows * l.metric_dim),
            }
        };
        let ended = t.get_item(4)?.is_truthy()?;
        let infos = self.infos.step_infos(py, ended, rows, self.spec.control_period)?;
        Ok(Some(PyTuple::new(py, [obs, t.get_item(1)?, t.get_item(2)?, t.get_item(3)?, infos])?))
    }

    fn env_ids_from(&mut self, env_ids: &Bound<'_, PyAny>) -> PyResult<()> {
        crate::batch::env_ids_into(env_ids, self.layout.num_envs, &mut self.ids)
    }

    fn readout<'py>(&mut self, py: Python<'py>, kind: ActKind, cols: usize) -> PyResult<Bound<'py, PyAny>> {
        let n = self.layout.num_envs;
        let sample = self.call(py, Ask::of(kind))?;
        // SAFETY: a read-out reply holds `n × cols` f64 at offset 0.
        let v: &[f64] = unsafe { env_server::client::view::slice(&sample, 0, n * cols) };
        Ok(PyArray1::from_slice(py, v).reshape([n, cols])?.into_any())
    }
}

fn entries(v: &[env_server::protocol::EntryInfo]) -> Vec<EntryTuple> {
    v.iter().map(|e| (e.name.clone(), leak_unit(&e.unit), e.low, e.high, e.doc.clone())).collect()
}

/// Units are a handful of short static strings in-process; here they come over the wire.
fn leak_unit(u: &str) -> &'static str {
    use std::sync::Mutex;
    static UNITS: Mutex<Vec<&'static str>> = Mutex::new(Vec::new());
    let mut g = UNITS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(s) = g.iter().find(|s| **s == u) {
        return s;
    }
    let s: &'static str = Box::leak(u.to_string().into_boxed_str());
    g.push(s);
    s
}

#[pymethods]
impl ServerBatch {
    /// Opens a session on the server `server`: a batch of `num_envs` envs of `env_id` living
    /// in the server process. `max_in_flight`: most `send`s before a `recv` (asynchronous
    /// stepping); `timeout`: seconds to wait for any reply while the server is alive.
    #[new]
    #[allow(clippy::too_many_arguments)] // the Python constructor's keyword arguments
    #[pyo3(signature = (env_id, num_envs, server, config=None, overrides=None, seed=0, autoreset_mode="next_step", max_in_flight=1, timeout=60.0))]
    fn new(
        py: Python<'_>,
        env_id: &str,
        num_envs: usize,
        server: &str,
        config: Option<&Bound<'_, PyAny>>,
        overrides: Option<&Bound<'_, PyDict>>,
        seed: u64,
        autoreset_mode: &str,
        max_in_flight: usize,
        timeout: f64,
    ) -> PyResult<Self> {
        env_server::quiet_iceoryx_logs();
        let table = load_table(config, overrides)?;
        if !(timeout > 0.0) {
            return Err(config_message(format!("timeout: expected seconds > 0, got {timeout}")));
        }
        let req = OpenRequest {
            env_id: env_id.into(),
            config_toml: toml::to_string(&table).unwrap_or_default(),
            num_envs,
            seed,
            autoreset_mode: autoreset_mode.into(),
            max_in_flight,
        };
        let server_name = server.to_string();
        let session = detached(py, || Session::open(&server_name, req, Duration::from_secs_f64(timeout)))
            .map_err(client_error)?;
        let mut session = session;
        // Ctrl-C while waiting for the server: checked every wait slice (100 ms) with the GIL
        // taken back for a moment; the KeyboardInterrupt is raised by the call that waited.
        let pending_signal: PendingSignal = Rc::new(std::cell::RefCell::new(None));
        let slot = pending_signal.clone();
        session.set_interrupt_check(Box::new(move || {
            Python::attach(|py| match py.check_signals() {
                Ok(()) => false,
                Err(e) => {
                    *slot.borrow_mut() = Some(e);
                    true
                }
            })
        }));
        let spec: SpecInfo = session.info().spec.clone();
        let layout = session.info().layout;
        let name = |s: &str| pyo3::types::PyString::new(py, s).into_any().unbind();
        let infos = crate::infos::InfoCache::new(
            spec.end_reasons.iter().map(|r| name(&r.0)).collect(),
            spec.metric_names.iter().map(|m| name(m)).collect(),
        );
        let discrete_rows = if spec.discrete_actions.is_some() { vec![0.0; layout.num_envs] } else { Vec::new() };
        Ok(ServerBatch {
            discrete_rows,
            infos,
            session: Some(session),
            spec,
            layout,
            held: Rc::new(Cell::new(0)),
            last_obs: None,
            last_step: None,
            last_rows: 0,
            ids: Vec::with_capacity(num_envs),
            server: server.into(),
            pending_signal,
            fork_generation: crate::fork::generation(),
        })
    }

    /// The environment id.
    #[getter]
    fn env_id(&self) -> String {
        self.spec.env_id.clone()
    }

    /// The server's name.
    #[getter]
    fn server(&self) -> String {
        self.server.clone()
    }

    /// The session id on the server.
    #[getter]
    fn session_id(&self) -> Option<u64> {
        self.session.as_ref().map(|s| s.info().session)
    }

    /// The server's process id.
    #[getter]
    fn server_pid(&self) -> Option<u32> {
        self.session.as_ref().map(|s| s.info().server_pid)
    }

    /// The effective config as TOML text.
    #[getter]
    fn config_toml(&self) -> String {
        self.spec.config_toml.clone()
    }

    /// Number of envs.
    #[getter]
    fn num_envs(&self) -> usize {
        self.spec.num_envs
    }

    /// Threads stepping the batch on the server.
    #[getter]
    fn num_threads(&self) -> usize {
        self.spec.num_threads
    }

    /// `next_step`, `same_step` or `disabled`.
    #[getter]
    fn autoreset_mode(&self) -> String {
        self.spec.autoreset_mode.clone()
    }

    /// Steps after which an episode is truncated.
    #[getter]
    fn max_episode_steps(&self) -> u64 {
        self.spec.max_episode_steps
    }

    /// Simulated seconds per step.
    #[getter]
    fn control_period(&self) -> f64 {
        self.spec.control_period
    }

    /// Observation entries: (name, unit, low, high, description).
    #[getter]
    fn observation_entries(&self) -> Vec<EntryTuple> {
        entries(&self.spec.observation)
    }

    /// Action entries: (name, unit, low, high, description).
    #[getter]
    fn action_entries(&self) -> Vec<EntryTuple> {
        entries(&self.spec.action)
    }

    /// Names of the `state()` columns.
    #[getter]
    fn state_names(&self) -> Vec<String> {
        self.spec.state_names.clone()
    }

    /// Names of the `params()` columns.
    #[getter]
    fn param_names(&self) -> Vec<String> {
        self.spec.param_names.clone()
    }

    /// Names of the `metrics()` columns.
    #[getter]
    fn metric_names(&self) -> Vec<String> {
        self.spec.metric_names.clone()
    }

    /// Names of the `end_reason` codes.
    #[getter]
    fn end_reason_names(&self) -> Vec<String> {
        self.spec.end_reasons.iter().map(|r| r.0.clone()).collect()
    }

    /// The end reasons by code: (name, kind, meaning).
    #[getter]
    fn end_reasons(&self) -> Vec<(String, String, String)> {
        self.spec.end_reasons.clone()
    }

    /// Output samples currently held by live views (at most 4 are shared; further replies
    /// are copied).
    #[getter]
    fn held_samples(&self) -> usize {
        self.held.get()
    }

    /// Resets every env (or those where `mask` is true), re-seeding them first when `seed` is
    /// given; returns the observations `[N, obs_dim]` (read-only).
    #[pyo3(signature = (seed=None, mask=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        mask: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.layout.num_envs;
        let od = self.layout.obs_dim;
        let mask = mask.filter(|m| !m.is_none());
        match mask {
            None => {
                let sample = self.call(py, Ask { seed, ..Ask::of(ActKind::Reset) })?;
                let owner = self.own(py, sample, self.layout.obs + n * od * 4)?;
                let obs = view2::<f32>(py, &owner, self.layout.obs, n, od);
                self.last_obs = Some(obs.clone().unbind());
                Ok(obs)
            }
            Some(m) => {
                let v = reset_mask(m, n)?;
                let full = PyArray2::<f32>::zeros(py, [n, od], false);
                if let Some(last) = &self.last_obs {
                    let last = last.bind(py).cast::<PyArray2<f32>>()?.try_readonly()?;
                    full.try_readwrite()?.as_slice_mut()?.copy_from_slice(last.as_slice()?);
                }
                self.ids.clear();
                self.ids.extend((0..n as u32).filter(|&i| v[i as usize]));
                if !self.ids.is_empty() {
                    let ids = std::mem::take(&mut self.ids);
                    let r = self.call(py, Ask { seed, env_ids: Some(&ids), ..Ask::of(ActKind::Reset) });
                    self.ids = ids;
                    let sample = r?;
                    // SAFETY: a reset reply holds K observation rows.
                    let rows: &[f32] =
                        unsafe { env_server::client::view::slice(&sample, self.layout.obs, self.ids.len() * od) };
                    let mut w = full.try_readwrite()?;
                    let dst = w.as_slice_mut()?;
                    for (k, &i) in self.ids.iter().enumerate() {
                        let i = i as usize;
                        dst[i * od..(i + 1) * od].copy_from_slice(&rows[k * od..(k + 1) * od]);
                    }
                }
                full.readwrite().make_nonwriteable();
                let full = full.into_any();
                self.last_obs = Some(full.clone().unbind());
                Ok(full)
            }
        }
    }

    /// Steps every env with `actions` (float32 `[N, action_dim]`); returns `(obs, rewards,
    /// terminated, truncated, any_ended)`, read-only views of the server's reply.
    fn step<'py>(&mut self, py: Python<'py>, actions: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyTuple>> {
        let (n, ad) = (self.layout.num_envs, self.layout.act_dim);
        let arr = crate::batch::check_actions(actions, n, ad)?;
        let ro = arr.try_readonly().map_err(|e| action_error(format!("actions: {e}")))?;
        let a = ro.as_slice().map_err(|_| action_error("actions: expected a C-contiguous array".into()))?;
        let sample = self.call(py, Ask { actions: a, ..Ask::of(ActKind::Step) })?;
        let (t, _) = self.step_tuple(py, sample)?;
        self.last_obs = Some(t.get_item(0)?.unbind());
        Ok(t)
    }

    /// `Batch.step_vector` on the server: the vector env's `step` in one call for the usual
    /// actions (a C-contiguous float32 `[N, A]` array, or int64 `[N]` Discrete choices),
    /// returning `(obs, rewards, terminated, truncated, infos)`, or None, sending nothing, for
    /// any other actions.
    fn step_vector<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<Option<Bound<'py, PyTuple>>> {
        let mut discrete = std::mem::take(&mut self.discrete_rows);
        let r = self.step_vector_with(py, actions, &mut discrete);
        self.discrete_rows = discrete;
        r
    }

    /// The episode outputs of the latest step: `final_obs`, `end_reason`, `episode_return`,
    /// `episode_length`, `final_metrics` (rows of envs whose episode ended are meaningful).
    fn episode_outputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let owner = self.last_step.as_ref().ok_or_else(|| wheelgym_error("no step yet".into()))?.bind(py);
        let (l, rows) = (self.layout, self.last_rows);
        let d = PyDict::new(py);
        d.set_item("final_obs", view2::<f32>(py, owner, l.final_obs, rows, l.obs_dim))?;
        d.set_item("end_reason", view1::<u8>(py, owner, l.end_reason, rows))?;
        d.set_item("episode_return", view1::<f32>(py, owner, l.episode_return, rows))?;
        d.set_item("episode_length", view1::<u32>(py, owner, l.episode_length, rows))?;
        d.set_item("final_metrics", view2::<f64>(py, owner, l.final_metrics, rows, l.metric_dim))?;
        Ok(d)
    }

    /// Sends a step of the envs `env_ids` (all when None) with `actions` (float32
    /// `[len(env_ids), action_dim]`) without waiting; `recv()` returns its outputs.
    #[pyo3(signature = (actions, env_ids=None))]
    fn send(&mut self, py: Python<'_>, actions: &Bound<'_, PyAny>, env_ids: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let ad = self.layout.act_dim;
        let env_ids = env_ids.filter(|e| !e.is_none());
        let k = match env_ids {
            Some(e) => {
                self.env_ids_from(e)?;
                self.ids.len()
            }
            None => self.layout.num_envs,
        };
        let arr = crate::batch::check_actions(actions, k, ad)?;
        let ro = arr.try_readonly().map_err(|e| action_error(format!("actions: {e}")))?;
        let a = ro.as_slice().map_err(|_| action_error("actions: expected a C-contiguous array".into()))?;
        let ids = std::mem::take(&mut self.ids);
        let ask = Ask { actions: a, env_ids: env_ids.map(|_| &ids[..]), ..Ask::of(ActKind::Step) };
        let pending = self.pending_signal.clone();
        let s = self.session();
        let r = s.and_then(|s| detached(py, || s.send(ask)).map_err(|e| wait_error(e, &pending)));
        self.ids = ids;
        r.map(|_| ())
    }

    /// Sends a reset of the envs `env_ids` (all when None) without waiting; `recv()` returns
    /// their first observations (rewards 0, flags false).
    #[pyo3(signature = (env_ids=None, seed=None))]
    fn send_reset(&mut self, py: Python<'_>, env_ids: Option<&Bound<'_, PyAny>>, seed: Option<u64>) -> PyResult<()> {
        let env_ids = env_ids.filter(|e| !e.is_none());
        if let Some(e) = env_ids {
            self.env_ids_from(e)?;
        }
        let ids = std::mem::take(&mut self.ids);
        let ask = Ask { seed, env_ids: env_ids.map(|_| &ids[..]), ..Ask::of(ActKind::Reset) };
        let pending = self.pending_signal.clone();
        let s = self.session();
        let r = s.and_then(|s| detached(py, || s.send(ask)).map_err(|e| wait_error(e, &pending)));
        self.ids = ids;
        r.map(|_| ())
    }

    /// Waits for the oldest reply in flight: `(env_ids, obs, rewards, terminated, truncated,
    /// any_ended)`, read-only views; for a reset reply rewards are 0 and flags false.
    fn recv<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let pending = self.pending_signal.clone();
        let s = self.session()?;
        let sample = detached(py, || s.recv()).map_err(|e| wait_error(e, &pending))?;
        let h = *sample.user_header();
        let rows = h.count as usize;
        let l = self.layout;
        let is_reset = h.kind == ActKind::Reset as u32;
        let owner = self.own(py, sample, self.step_used(rows))?;
        let ids = if h.all_envs == 1 {
            numpy::PyArray1::<u32>::arange(py, 0, rows as u32, 1).into_any()
        } else {
            view1::<u32>(py, &owner, l.env_ids, rows)
        };
        let (rew, term, trunc) = if is_reset {
            (
                PyArray1::<f32>::zeros(py, [rows], false).into_any(),
                PyArray1::<bool>::zeros(py, [rows], false).into_any(),
                PyArray1::<bool>::zeros(py, [rows], false).into_any(),
            )
        } else {
            (
                view1::<f32>(py, &owner, l.rewards, rows),
                view1::<bool>(py, &owner, l.terminated, rows),
                view1::<bool>(py, &owner, l.truncated, rows),
            )
        };
        let obs = view2::<f32>(py, &owner, l.obs, rows, l.obs_dim);
        let ended = pyo3::types::PyBool::new(py, !is_reset && h.any_ended != 0).to_owned().into_any();
        self.last_rows = rows;
        self.last_step = Some(owner.unbind());
        PyTuple::new(py, [ids, obs, rew, term, trunc, ended])
    }

    /// Requests sent and not yet received.
    #[getter]
    fn in_flight(&self) -> usize {
        self.session.as_ref().map_or(0, |s| s.in_flight())
    }

    /// The baseline controller's actions for the envs' current sensor readings, `[N, A]`.
    fn baseline_actions<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (n, ad) = (self.layout.num_envs, self.layout.act_dim);
        let sample = self.call(py, Ask::of(ActKind::Baseline))?;
        // SAFETY: a baseline reply holds `n × ad` f32 at offset 0.
        let v: &[f32] = unsafe { env_server::client::view::slice(&sample, 0, n * ad) };
        Ok(PyArray1::from_slice(py, v).reshape([n, ad])?.into_any())
    }

    /// The physical state, `[N, len(state_names)]`, SI units.
    fn state<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let c = self.spec.state_names.len();
        self.readout(py, ActKind::State, c)
    }

    /// The parameters in use, `[N, len(param_names)]`.
    fn params<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let c = self.spec.param_names.len();
        self.readout(py, ActKind::Params, c)
    }

    /// The running episodes' metrics, `[N, len(metric_names)]`.
    fn metrics<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let c = self.spec.metric_names.len();
        self.readout(py, ActKind::Metrics, c)
    }

    /// What to draw of env `index` now: its scene as JSON text, as the server sent it.
    fn scene_json(&mut self, py: Python<'_>, index: usize) -> PyResult<String> {
        let n = self.layout.num_envs;
        if index >= n {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "env index {index} out of range for {n} envs"
            )));
        }
        let sample = self.call(py, Ask { index: index as u32, ..Ask::of(ActKind::Scene) })?;
        let len = sample.user_header().text_len as usize;
        String::from_utf8(sample.payload()[..len].to_vec())
            .map_err(|e| raise_named("ServerError", format!("malformed scene: {e}")))
    }

    /// Every env's linear model (or those of `envs`) about `about` at `speed`, as
    /// `Batch.linearize` (one request per env: the server's batch answers from the env's state
    /// there). A bad operating point or env index is a `ValueError`.
    #[pyo3(signature = (about="current", speed=None, envs=None))]
    fn linearize<'py>(
        &mut self,
        py: Python<'py>,
        about: &str,
        speed: Option<f64>,
        envs: Option<Vec<usize>>,
    ) -> PyResult<Bound<'py, PyList>> {
        let n = self.layout.num_envs;
        let envs = envs.unwrap_or_else(|| (0..n).collect());
        if let Some(&bad) = envs.iter().find(|&&i| i >= n) {
            return Err(pyo3::exceptions::PyValueError::new_err(format!("env index {bad} out of range for {n} envs")));
        }
        let out = PyList::empty(py);
        for index in envs {
            let (_, model) = self.linear_reply(py, index, about, speed)?;
            out.append(crate::batch::model_dict(py, model)?)?;
        }
        Ok(out)
    }

    /// The named equilibria `linearize` accepts besides `"current"`.
    #[getter]
    fn equilibria(&mut self, py: Python<'_>) -> PyResult<Vec<String>> {
        Ok(self.linear_reply(py, 0, "current", None)?.0)
    }

    /// `n` for one discrete choice in `0..n`, as `Batch.discrete_actions`.
    #[getter]
    fn discrete_actions(&self) -> Option<u32> {
        self.spec.discrete_actions
    }

    /// The paper controller and the state feedback, as `Batch.controller`.
    #[getter]
    fn controller<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        crate::control::controller_dict(py, &self.spec.controller)
    }

    /// Every env's paper-controller gains, `[N, k]` float64, from the server's batch.
    fn gains<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let k = self.spec.controller.gains.len();
        self.readout(py, ActKind::Gains, k)
    }

    /// Sets every env's paper-controller gains on the server, as `Batch.set_gains`.
    fn set_gains(&mut self, py: Python<'_>, gains: numpy::PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        let g = gains.as_slice()?.to_vec();
        self.stage(py, &g)?;
        self.call(py, Ask::of(ActKind::SetGains))?;
        Ok(())
    }

    /// Every env's action under `controller` now, computed by the server's batch, as
    /// `Batch.controller_actions`.
    #[pyo3(signature = (controller, gains=None, speed=None))]
    fn controller_actions<'py>(
        &mut self,
        py: Python<'py>,
        controller: &str,
        gains: Option<numpy::PyReadonlyArray1<'_, f64>>,
        speed: Option<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let g = gains.as_ref().map(|g| g.as_slice()).transpose()?.map(<[f64]>::to_vec);
        let info = self.spec.controller.clone();
        let c = crate::control::controller_of(&info, controller, g.as_deref(), speed)?;
        if matches!(c, Controller::Gains(_)) {
            return Err(config_message(
                "controller actions: the paper controller acts with the envs' own gains; set them with set_gains"
                    .into(),
            ));
        }
        let args = self.control_args(py, &c, None)?.to_bytes();
        let (n, ad) = (self.layout.num_envs, self.layout.act_dim);
        let sample = self.call(py, Ask { text: &args, ..Ask::of(ActKind::ControllerActions) })?;
        // SAFETY: a controller-actions reply holds `n × ad` f32 at offset 0.
        let v: &[f32] = unsafe { env_server::client::view::slice(&sample, 0, n * ad) };
        Ok(PyArray1::from_slice(py, v).reshape([n, ad])?.into_any())
    }

    /// Env `env`'s open-loop program-motion actions from its state on the server, `[steps, A]`
    /// float32, as `Batch.program_actions` (the same values: the server's batch computes
    /// them), in pages of what a reply holds. Why there are none is a `ConfigError`.
    fn program_actions<'py>(
        &mut self,
        py: Python<'py>,
        env: usize,
        speed: f64,
        steps: usize,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let most = env_server::server::MAX_PROGRAM_STEPS;
        if steps == 0 || steps > most {
            return Err(config_message(format!("program: steps must be in 1..={most} on an env server, got {steps}")));
        }
        let n = self.layout.num_envs;
        if env >= n {
            return Err(config_message(format!("env index {env} out of range for {n} envs")));
        }
        let ad = self.layout.act_dim;
        let mut v: Vec<f32> = Vec::with_capacity(steps * ad);
        while v.len() < steps * ad {
            let first = v.len() / ad;
            let mut text = [0u8; 16];
            text[..8].copy_from_slice(&(steps as u64).to_le_bytes());
            text[8..].copy_from_slice(&(first as u64).to_le_bytes());
            let ask = Ask { index: env as u32, seed: Some(speed.to_bits()), text: &text, ..Ask::of(ActKind::Program) };
            let sample = self.call(py, ask)?;
            let count = (sample.user_header().count as usize).min(steps - first);
            if count == 0 {
                return Err(raise_named("ServerError", "program: the server sent an empty page".into()));
            }
            // SAFETY: a program reply holds `count × ad` f32 at offset 0.
            let page: &[f32] = unsafe { env_server::client::view::slice(&sample, 0, count * ad) };
            v.extend_from_slice(page);
        }
        PyArray1::from_vec(py, v).reshape([steps, ad])
    }

    /// Closed-loop episodes run by the server's batch, as `Batch.evaluate` (the same episodes,
    /// bit for bit); the reply waits for as long as the server lives, and the episodes come in
    /// pages.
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
        let g = gains.as_ref().map(|g| g.as_slice()).transpose()?.map(<[f64]>::to_vec);
        let info = self.spec.controller.clone();
        let c = crate::control::controller_of(&info, controller, g.as_deref(), speed)?;
        let e32 = u32::try_from(episodes)
            .map_err(|_| config_message(format!("evaluate: {episodes} episodes is too many")))?;
        let args = self.control_args(py, &c, scenarios)?.to_bytes();
        let ask = Ask { seed: Some(seed), index: e32, text: &args, ..Ask::of(ActKind::Evaluate) };
        let sample = self.call_patiently(py, ask)?;
        // SAFETY: an evaluate reply holds two u64 at offset 0.
        let head: &[u64] = unsafe { env_server::client::view::slice(&sample, 0, 2) };
        let (env_steps, records) = (head[0], head[1] as usize);
        drop(sample);
        let (n, md) = (self.layout.num_envs, self.layout.metric_dim);
        let mut e = Evaluation {
            episodes,
            returns: Vec::with_capacity(records),
            lengths: Vec::with_capacity(records),
            end_reasons: Vec::with_capacity(records),
            metrics: Vec::with_capacity(records * md),
            env_steps,
        };
        let cap = page_capacity(self.layout.total, md);
        let mut first = 0;
        while first < records {
            let r = cap.min(records - first);
            let ask = Ask { seed: Some(first as u64), index: r as u32, ..Ask::of(ActKind::EvaluationPage) };
            let sample = self.call(py, ask)?;
            let ([r0, l0, e0, m0], _) = page_layout(r, md);
            // SAFETY: a page reply holds its arrays where `page_layout` puts them.
            unsafe {
                use env_server::client::view::slice;
                e.returns.extend_from_slice(slice::<f32>(&sample, r0, r));
                e.lengths.extend_from_slice(slice::<u32>(&sample, l0, r));
                e.end_reasons.extend_from_slice(slice::<u8>(&sample, e0, r));
                e.metrics.extend_from_slice(slice::<f64>(&sample, m0, r * md));
            }
            first += r;
        }
        crate::control::evaluation_dict(py, e, n, md)
    }

    /// Closes the session on the server; any later use raises. Idempotent.
    fn close(&mut self, py: Python<'_>) {
        if crate::fork::generation() != self.fork_generation {
            return; // see Drop
        }
        if let Some(mut s) = self.session.take() {
            detached(py, || {
                let _ = s.close();
            });
        }
        self.last_obs = None;
        self.last_step = None;
    }

    /// Whether `close()` was called.
    #[getter]
    fn closed(&self) -> bool {
        self.session.is_none()
    }
}

impl ServerBatch {
    /// Env `index`'s linear model and the task's equilibria, from the server.
    fn linear_reply(
        &mut self,
        py: Python<'_>,
        index: usize,
        about: &str,
        speed: Option<f64>,
    ) -> PyResult<(Vec<String>, env_core::tasks::LinearModel)> {
        let ask = Ask {
            index: index as u32,
            seed: speed.map(f64::to_bits),
            text: about.as_bytes(),
            ..Ask::of(ActKind::Linearize)
        };
        let sample = match self.call(py, ask) {
            Ok(s) => s,
            Err(e) if e.get_type(py).name().is_ok_and(|n| n == "ConfigError") => {
                return Err(pyo3::exceptions::PyValueError::new_err(e.value(py).to_string()));
            }
            Err(e) => return Err(e),
        };
        let len = sample.user_header().text_len as usize;
        #[derive(serde::Deserialize)]
        struct Reply {
            equilibria: Vec<String>,
            model: env_core::tasks::LinearModel,
        }
        let reply: Reply = serde_json::from_slice(&sample.payload()[..len])
            .map_err(|e| raise_named("ServerError", format!("malformed linear model: {e}")))?;
        Ok((reply.equilibria, reply.model))
    }
}
