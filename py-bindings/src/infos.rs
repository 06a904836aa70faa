//! The vector env's episode infos, built in one pass over the step's episode outputs, and the
//! check and conversion of discrete actions.
//!
//! At N = 4096 with 1 % of envs ending per step, the numpy version (a masked `np.where` and a
//! cast per entry, an object array of end reasons) took 80–150 µs, a third of a LineFollow
//! step; here it is one loop and one allocation per entry ([`build_episode_infos`]), or, for
//! the in-process `step_vector`, a kept set of arrays refilled by the stepping threads
//! themselves, each chunk right after stepping it ([`InfoCache::prepare`], [`InfoFill::chunk`],
//! [`InfoCache::finish`]): the end reasons' objects as pointers, whose reference counts the
//! calling thread settles after the step (`NameSlots`).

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
    names: &InfoNames,
) -> PyResult<Bound<'py, PyDict>> {
    let at = ended_rows(rows, names)?;
    fresh_arrays(py, rows.reason.len(), rows, at, dt, names)?.dicts(py, names)
}

/// The rows where an episode ended, after checking the outputs' lengths and codes.
fn ended_rows(rows: &EpisodeRows<'_>, names: &InfoNames) -> PyResult<Vec<usize>> {
    let (n, m) = (rows.reason.len(), names.metrics.len());
    if rows.ret.len() != n || rows.len.len() != n || rows.metrics.len() != n * m {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "episode outputs: {n} end reasons but {} returns, {} lengths, {} metrics for {m} names",
            rows.ret.len(),
            rows.len.len(),
            rows.metrics.len()
        )));
    }
    let (mut at, mut bad) = (Vec::new(), 0);
    each_ended(rows.reason, |j, code| if code as usize >= names.reasons.len() { bad = code } else { at.push(j) });
    if bad != 0 {
        return Err(no_name(bad));
    }
    Ok(at)
}

/// `f(j, codes[j])` for every `j` whose code is not 0, in order. Eight codes at a time: a few
/// per cent of envs end per step, so most words are zero.
#[inline(always)]
fn each_ended(codes: &[u8], mut f: impl FnMut(usize, u8)) {
    let mut words = codes.chunks_exact(8);
    let mut base = 0;
    for w in &mut words {
        if u64::from_ne_bytes(w.try_into().expect("eight bytes")) != 0 {
            for (j, &code) in w.iter().enumerate() {
                if code != 0 {
                    f(base + j, code);
                }
            }
        }
        base += 8;
    }
    for (j, &code) in words.remainder().iter().enumerate() {
        if code != 0 {
            f(base + j, code);
        }
    }
}

/// The error of an end reason code that has no name.
fn no_name(code: u8) -> PyErr {
    pyo3::exceptions::PyValueError::new_err(format!("episode outputs: end reason code {code} has no name"))
}

/// Fresh arrays of a step's infos, filled at the rows `at`.
fn fresh_arrays(
    py: Python<'_>,
    n: usize,
    rows: &EpisodeRows<'_>,
    at: Vec<usize>,
    dt: f64,
    names: &InfoNames,
) -> PyResult<InfoArrays> {
    let m = names.metrics.len();
    // The end reasons: an object array of None (numpy's `empty` fills object arrays with
    // None, faster than writing them one by one here), the names set at the ended rows.
    static EMPTY: pyo3::sync::PyOnceLock<Py<PyAny>> = pyo3::sync::PyOnceLock::new();
    let empty = EMPTY.get_or_try_init(py, || py.import("numpy")?.getattr("empty").map(Bound::unbind))?;
    let why = empty.bind(py).call1((n, numpy::PyArrayDescr::object(py)))?.cast_into::<PyArray1<Py<PyAny>>>()?;
    // SAFETY: the array was just created here and no other reference to it exists yet.
    let why_s = unsafe { why.as_slice_mut()? };
    for &i in &at {
        why_s[i] = names.reasons[rows.reason[i] as usize].clone_ref(py);
    }
    // `Py` is a transparent pointer to its object.
    let slots = RowsPtr(why_s.as_mut_ptr().cast::<*mut pyo3::ffi::PyObject>());
    let metrics: Vec<Py<PyArray1<f64>>> =
        (0..m).map(|k| Ok(scattered(py, n, &at, |i| rows.metrics[i * m + k])?.unbind())).collect::<PyResult<_>>()?;
    let (ended, r, l, t) = (
        scattered(py, n, &at, |_| true)?.unbind(),
        scattered(py, n, &at, |i| rows.ret[i])?.unbind(),
        scattered(py, n, &at, |i| i64::from(rows.len[i]))?.unbind(),
        scattered(py, n, &at, |i| f64::from(rows.len[i]) * dt)?.unbind(),
    );
    let ptrs = SetPtrs {
        names: NameSlots { slots },
        ended: RowsPtr::of(&ended, py),
        r: RowsPtr::of(&r, py),
        l: RowsPtr::of(&l, py),
        t: RowsPtr::of(&t, py),
        metrics: metrics.iter().map(|a| RowsPtr::of(a, py)).collect(),
    };
    let mut held = vec![0; names.objs.0.len()];
    held[usize::from(names.none_code())] = (n - at.len()) as isize;
    for &i in &at {
        held[usize::from(rows.reason[i])] += 1;
    }
    Ok(InfoArrays { why: why.unbind(), held, ended, r, l, t, metrics, rows: at, n, ptrs, pending: false })
}

/// A set of info arrays of `n` rows with no episode in them (0, false and None).
fn empty_arrays(py: Python<'_>, n: usize, names: &InfoNames) -> PyResult<InfoArrays> {
    let none = EpisodeRows { reason: &[], ret: &[], len: &[], metrics: &[] };
    fresh_arrays(py, n, &none, Vec::new(), 0.0, names)
}

/// The arrays' data pointers of a set, for the stepping threads.
struct SetPtrs {
    names: NameSlots,
    ended: RowsPtr<bool>,
    r: RowsPtr<f32>,
    l: RowsPtr<i64>,
    t: RowsPtr<f64>,
    metrics: Vec<RowsPtr<f64>>,
}

/// What a prepared step's fill leaves for [`InfoCache::finish`].
pub struct FillDone {
    set: usize,
    /// An end reason code without a name that a chunk met (0: none).
    bad: u8,
    /// A chunk met a row of the end reasons not holding what it should (a name at the rows
    /// of the set's previous step, None elsewhere).
    astray: bool,
}

/// A prepared set of info arrays ([`InfoCache::prepare`]) that the chunks of a step fill
/// from their own threads ([`InfoFill::chunk`]). Its pointers are to the set's arrays and the
/// cache's scratch, which nothing else reads or writes while the step runs: `prepare` checked
/// the arrays unshared under the GIL, and the fill borrows the cache.
pub struct InfoFill<'c> {
    set: usize,
    ptrs: &'c SetPtrs,
    /// The rows the set holds from its previous step (ascending), cleared by their chunks.
    old: &'c [usize],
    found: RowsPtr<u32>,
    marks: RowsPtr<u64>,
    reasons: usize,
    bad: std::sync::atomic::AtomicU8,
    /// The end-reason objects.
    objs: &'c NameObjs,
    /// A chunk met a row of the end reasons not holding what it should (never, by
    /// construction).
    astray: std::sync::atomic::AtomicBool,
    dt: f64,
    m: usize,
}

impl InfoFill<'_> {
    /// One stepped chunk: clears its rows of the set's previous step, writes its ended
    /// episodes' values and lists their rows. Called once per chunk, chunks disjoint.
    pub fn chunk(&self, c: env_core::batch::ChunkEpisodes<'_>) {
        let (lo, len) = (c.first, c.end_reason.len());
        let p = self.ptrs;
        let old = &self.old[self.old.partition_point(|&i| i < lo)..self.old.partition_point(|&i| i < lo + len)];
        // SAFETY (every write): rows `lo..lo + len` are this chunk's alone, in bounds of the
        // arrays (n rows) and of the scratch (n entries); see `Sync` above.
        let none = self.reasons as u8;
        let rename = |i: usize, code: u8| {
            // SAFETY: as below.
            if !unsafe { p.names.swap(i, code, self.objs) } {
                self.astray.store(true, std::sync::atomic::Ordering::Relaxed);
            }
        };
        unsafe {
            for &i in old {
                rename(i, none);
                p.ended.set(i, false);
                p.r.set(i, 0.0);
                p.l.set(i, 0);
                p.t.set(i, 0.0);
                for a in &p.metrics {
                    a.set(i, 0.0);
                }
            }
            let mut count = 0;
            each_ended(c.end_reason, |j, code| {
                if code as usize >= self.reasons {
                    self.bad.store(code, std::sync::atomic::Ordering::Relaxed);
                    return;
                }
                let i = lo + j;
                let steps = c.episode_length[j];
                rename(i, code);
                p.ended.set(i, true);
                p.r.set(i, c.episode_return[j]);
                p.l.set(i, i64::from(steps));
                p.t.set(i, f64::from(steps) * self.dt);
                for (k, a) in p.metrics.iter().enumerate() {
                    a.set(i, c.final_metrics[j * self.m + k]);
                }
                self.found.set(lo + count, i as u32);
                count += 1;
            });
            self.marks.set(lo, ((count as u64) << 32) | len as u64);
        }
    }

    /// What [`InfoCache::finish`] needs once the step is over.
    pub fn done(self) -> FillDone {
        FillDone { set: self.set, bad: self.bad.into_inner(), astray: self.astray.into_inner() }
    }
}

/// A data pointer that the stepping threads may share (each writes only its own rows).
#[derive(Clone, Copy)]
struct RowsPtr<T>(*mut T);

// SAFETY: a `RowsPtr` is an address; it is written only through `set`, whose contract
// (each row written by one thread at a time, nothing reading it meanwhile) is what makes
// sharing it across the stepping threads sound. The arrays it points into are held by the
// set that holds the pointer, so it never dangles while the set lives.
unsafe impl<T> Send for RowsPtr<T> {}
// SAFETY: as for `Send`.
unsafe impl<T> Sync for RowsPtr<T> {}

impl<T> RowsPtr<T> {
    /// The first element of a numpy array this batch holds alone.
    fn of(a: &Py<PyArray1<T>>, py: Python<'_>) -> Self
    where
        T: numpy::Element,
    {
        RowsPtr(a.bind(py).data())
    }

    /// Writes `v` at row `i`.
    ///
    /// # Safety
    /// `i` is in bounds and no other thread reads or writes row `i` meanwhile.
    #[inline(always)]
    unsafe fn set(self, i: usize, v: T) {
        // SAFETY: per the contract.
        unsafe { self.0.add(i).write(v) }
    }
}

/// The arrays of one step's episode infos, kept by a batch to be filled again for a later
/// step once nobody else holds them.
struct InfoArrays {
    why: Py<PyArray1<Py<PyAny>>>,
    /// The references `why` owns to each object by code ([`NameObjs`]): as many as rows
    /// hold it, once settled.
    held: Vec<isize>,
    ended: Py<PyArray1<bool>>,
    r: Py<PyArray1<f32>>,
    l: Py<PyArray1<i64>>,
    t: Py<PyArray1<f64>>,
    metrics: Vec<Py<PyArray1<f64>>>,
    /// The rows that hold an ended episode's values (the rest are 0, None and false).
    rows: Vec<usize>,
    /// Rows per array.
    n: usize,
    /// The arrays' data, for the stepping threads.
    ptrs: SetPtrs,
    /// Handed to a step's threads by [`InfoCache::prepare`] and not yet finished: if that step
    /// never returned (a panic), what its rows hold is unknown and the set is not reused.
    pending: bool,
}

impl InfoArrays {
    /// Whether this batch's reference is the only one left to every array: the step that
    /// returned them is over for its caller (no dict, view, buffer or tensor of them lives).
    fn unshared(&self, _gil: Python<'_>) -> bool {
        // SAFETY: the GIL is held and each pointer is a live object's (this batch holds it).
        let one = |a: &Py<PyAny>| unsafe { pyo3::ffi::Py_REFCNT(a.as_ptr()) } == 1;
        one(self.why.as_any())
            && one(self.ended.as_any())
            && one(self.r.as_any())
            && one(self.l.as_any())
            && one(self.t.as_any())
            && self.metrics.iter().all(|m| one(m.as_any()))
    }

    /// Clears the rows of the step they last held and writes this step's.
    fn refill(
        &mut self,
        py: Python<'_>,
        rows: &EpisodeRows<'_>,
        at: &[usize],
        dt: f64,
        names: &InfoNames,
    ) -> PyResult<()> {
        let m = names.metrics.len();
        // SAFETY (every slice): the arrays are unshared (checked by the caller under the GIL,
        // which is held throughout), so no other reference reads them while they are written;
        // no Python code runs before the names' counts are settled.
        unsafe {
            for (k, a) in self.metrics.iter().enumerate() {
                let a = a.bind(py).as_slice_mut()?;
                for &i in &self.rows {
                    a[i] = 0.0;
                }
                for &i in at {
                    a[i] = rows.metrics[i * m + k];
                }
            }
            let ended = self.ended.bind(py).as_slice_mut()?;
            let (r, l, t) =
                (self.r.bind(py).as_slice_mut()?, self.l.bind(py).as_slice_mut()?, self.t.bind(py).as_slice_mut()?);
            // From here to the settling of the names' counts nothing returns early.
            let slots = self.ptrs.names;
            let mut astray = false;
            for &i in &self.rows {
                astray |= !slots.swap(i, names.none_code(), &names.objs);
                (ended[i], r[i], l[i], t[i]) = (false, 0.0, 0, 0.0);
            }
            for &i in at {
                astray |= !slots.swap(i, rows.reason[i], &names.objs);
                (ended[i], r[i], l[i], t[i]) = (true, rows.ret[i], i64::from(rows.len[i]), f64::from(rows.len[i]) * dt);
            }
            self.rows.clear();
            self.rows.extend_from_slice(at);
            if astray {
                self.recount_names(py, names);
                return Err(pyo3::exceptions::PyRuntimeError::new_err(
                    "episode infos: a row of the end reasons did not hold what was written there",
                ));
            }
            self.settle_names(py, names, |i| rows.reason[i]);
        }
        Ok(())
    }

    /// Settles the references of the end-reason array after its rows were rewritten without
    /// counts ([`NameSlots::swap`]): `rows` hold the names of their end reasons `code(row)`,
    /// every other row None.
    fn settle_names(&mut self, _gil: Python<'_>, names: &InfoNames, code: impl Fn(usize) -> u8) {
        let mut now = [0isize; 256];
        for &i in &self.rows {
            now[usize::from(code(i))] += 1;
        }
        now[usize::from(names.none_code())] = (self.n - self.rows.len()) as isize;
        self.settle_to(names, &now);
    }

    /// Settles the references of the end-reason array from what every row holds, whatever
    /// was rewritten (the way back from a step that did not end as it should).
    fn recount_names(&mut self, _gil: Python<'_>, names: &InfoNames) {
        let mut now = [0isize; 256];
        let slots = self.ptrs.names.slots;
        for i in 0..self.n {
            // SAFETY: `i` is a row, and no step runs.
            if let Some(k) = names.objs.0.iter().position(|&o| o == unsafe { *slots.0.add(i) }) {
                now[k] += 1;
            }
        }
        self.settle_to(names, &now);
    }

    /// Takes or gives back references until the array owns `now[k]` of object `k`.
    fn settle_to(&mut self, names: &InfoNames, now: &[isize; 256]) {
        // SAFETY: the GIL is held (the callers' token); the counts are of this array's rows.
        unsafe { settle(&names.objs, |k| now[k] - self.held[k]) };
        let k = self.held.len();
        self.held.copy_from_slice(&now[..k]);
    }

    /// The infos' dicts around the arrays.
    fn dicts<'py>(&self, py: Python<'py>, names: &InfoNames) -> PyResult<Bound<'py, PyDict>> {
        let episode = PyDict::new(py);
        episode.set_item(pyo3::intern!(py, "r"), self.r.bind(py))?;
        episode.set_item(pyo3::intern!(py, "l"), self.l.bind(py))?;
        episode.set_item(pyo3::intern!(py, "t"), self.t.bind(py))?;
        episode.set_item(pyo3::intern!(py, "end_reason"), self.why.bind(py))?;
        for (name, a) in names.metrics.iter().zip(&self.metrics) {
            episode.set_item(name, a.bind(py))?;
        }
        let info = PyDict::new(py);
        info.set_item(pyo3::intern!(py, "episode"), episode)?;
        info.set_item(pyo3::intern!(py, "_episode"), self.ended.bind(py))?;
        Ok(info)
    }
}

/// The end reasons' and the metrics' names, as Python strings.
pub struct InfoNames {
    reasons: Vec<Py<PyAny>>,
    metrics: Vec<Py<PyAny>>,
    /// The reasons' objects by code, then None.
    objs: NameObjs,
}

impl InfoNames {
    /// The names of the end reasons (by code) and of the metrics.
    fn new(reasons: Vec<Py<PyAny>>, metrics: Vec<Py<PyAny>>) -> Self {
        assert!(reasons.len() < usize::from(u8::MAX), "end reason codes are bytes");
        // SAFETY: `Py_None` is the address of the None singleton.
        let none = unsafe { pyo3::ffi::Py_None() };
        let objs = NameObjs(reasons.iter().map(|r| r.as_ptr()).chain([none]).collect());
        InfoNames { reasons, metrics, objs }
    }

    /// None's code among the objects a set's end-reason array may hold (after every reason's).
    fn none_code(&self) -> u8 {
        self.reasons.len() as u8
    }
}

/// The objects a set's end-reason array may hold, by code: the end reasons' names (at their
/// end reason codes), and None (at [`InfoNames::none_code`]).
struct NameObjs(Vec<*mut pyo3::ffi::PyObject>);

// SAFETY: the addresses of the batch's names (held by its `InfoNames` for as long as the
// batch lives) and of None (never freed); only compared and written into arrays, never
// dereferenced, off the GIL.
unsafe impl Send for NameObjs {}
// SAFETY: as for `Send`.
unsafe impl Sync for NameObjs {}

/// A set's end-reason array (the name of its end reason at each row where an episode ended,
/// None elsewhere) as the pointers in its data.
///
/// Rows are rewritten without touching reference counts ([`NameSlots::swap`]); once per step
/// the array's counts are settled under the GIL from the end reasons of the rows that now
/// hold names (`InfoArrays::settle_names`): one net change per object, by how many rows hold
/// it now against before (each row not holding a name holds None). At N = 4096 a
/// step's few hundred ended rows otherwise each changed the count of the same few objects
/// under the GIL, a chain of dependent read-modify-writes that was most of
/// [`InfoCache::finish`]; this way the stepping threads rewrite their own chunks' rows, with
/// nothing shared between them. Until the counts are settled they do not match the array, so
/// nothing else may read it: the array is the batch's alone (a set is reused only when nobody
/// else holds it, and numpy arrays are not tracked by the garbage collector).
#[derive(Clone, Copy)]
struct NameSlots {
    slots: RowsPtr<*mut pyo3::ffi::PyObject>,
}

impl NameSlots {
    /// Row `i` set to the object of code `new`, without counting the reference it takes or
    /// the one it gives back (the array's counts are settled later); false (nothing written)
    /// when the row does not hold what it should before (a name when `new` is None's code,
    /// else None; no writer of these arrays leaves one otherwise).
    ///
    /// # Safety
    /// Row `i` is in bounds and no other thread touches it meanwhile; `new` is a code of
    /// `objs`.
    unsafe fn swap(&self, i: usize, new: u8, objs: &NameObjs) -> bool {
        let none = objs.0[objs.0.len() - 1];
        let to = objs.0[usize::from(new)];
        // SAFETY: see above.
        let slot = unsafe { &mut *self.slots.0.add(i) };
        if (*slot == none) == (to == none) {
            return false;
        }
        *slot = to;
        true
    }
}

/// Takes `owed(k)` more references to the object of code `k` (gives back as many when
/// negative).
///
/// # Safety
/// The GIL is held, and what is given back was owned (by an array whose rows now hold fewer).
unsafe fn settle(objs: &NameObjs, mut owed: impl FnMut(usize) -> isize) {
    for (k, &p) in objs.0.iter().enumerate() {
        let d = owed(k);
        // SAFETY: the GIL is held; a decrement only takes back references an array held (each
        // name is also held by the batch, and None forever, so none reaches 0).
        unsafe {
            if d > 0 {
                for _ in 0..d {
                    pyo3::ffi::Py_INCREF(p);
                }
            } else {
                for _ in 0..-d {
                    pyo3::ffi::Py_DECREF(p);
                }
            }
        }
    }
}

/// How many sets of info arrays a batch keeps: a training loop still holds the last step's
/// infos while it steps again, so the set of the step before is the one free.
const KEPT: usize = 3;

/// A batch's episode infos for `step_vector`: the names, and the arrays of recent steps.
///
/// At N = 4096, making eight fresh arrays per step where an episode ended (zeroing them, and
/// filling and later freeing an object array of None) cost about 20 µs, a fifth of a
/// CartPole-v1 step. A kept set whose arrays nobody else references any more is filled
/// again instead: only the rows of its last step are cleared and this step's written. A
/// caller never sees arrays it still holds change: a held array (in the infos dict, a view,
/// a buffer, a tensor) is never reused.
pub struct InfoCache {
    names: InfoNames,
    kept: Vec<InfoArrays>,
    next: usize,
    /// [`InfoCache::prepare`]'s scratch, one entry per env: each chunk lists the rows that
    /// ended from its first env on (`found`), and its count and length at its first env
    /// (`marks`).
    found: Vec<u32>,
    marks: Vec<u64>,
}

impl InfoCache {
    /// No arrays yet.
    pub fn new(reasons: Vec<Py<PyAny>>, metrics: Vec<Py<PyAny>>) -> Self {
        let names = InfoNames::new(reasons, metrics);
        InfoCache { names, kept: Vec::with_capacity(KEPT), next: 0, found: Vec::new(), marks: Vec::new() }
    }

    /// Readies a set of info arrays of `n` rows for a step whose chunks fill it as they are
    /// stepped ([`InfoFill::chunk`], given to `Batch::step_observed`): a kept set that nobody
    /// else holds, else a new one. Then [`InfoCache::finish`] (or [`InfoCache::release`] if
    /// the step was refused).
    pub fn prepare(&mut self, py: Python<'_>, n: usize, dt: f64) -> PyResult<InfoFill<'_>> {
        let m = self.names.metrics.len();
        if self.found.len() != n {
            self.found = vec![0; n];
            self.marks = vec![0; n];
        }
        let set = match self.kept.iter().position(|s| s.n == n && !s.pending && s.unshared(py)) {
            Some(k) => k,
            None => {
                let fresh = empty_arrays(py, n, &self.names)?;
                // A set left pending by a step that never returned goes first, then the oldest.
                if let Some(k) = self.kept.iter().position(|s| s.pending) {
                    // Its end reasons may have been rewritten without their counts settled.
                    self.kept[k].recount_names(py, &self.names);
                    self.kept[k] = fresh;
                    k
                } else if self.kept.len() < KEPT {
                    self.kept.push(fresh);
                    self.kept.len() - 1
                } else {
                    let k = self.next;
                    self.next = (self.next + 1) % KEPT;
                    self.kept[k] = fresh;
                    k
                }
            }
        };
        let a = &mut self.kept[set];
        a.pending = true;
        Ok(InfoFill {
            set,
            ptrs: &a.ptrs,
            old: &a.rows,
            found: RowsPtr(self.found.as_mut_ptr()),
            marks: RowsPtr(self.marks.as_mut_ptr()),
            reasons: self.names.reasons.len(),
            bad: std::sync::atomic::AtomicU8::new(0),
            objs: &self.names.objs,
            astray: std::sync::atomic::AtomicBool::new(false),
            dt,
            m,
        })
    }

    /// Ends a prepared set's step: the rows this step's chunks found listed, the counts of the
    /// end reasons they wrote settled, and gymnasium's infos dict around the set, or an empty
    /// dict when no episode ended (the set then stays free). `reason` is the step's
    /// `end_reason` buffer, which the chunks read.
    pub fn finish<'py>(&mut self, py: Python<'py>, done: FillDone, reason: &[u8]) -> PyResult<Bound<'py, PyAny>> {
        let set = &mut self.kept[done.set];
        let n = set.n;
        set.rows.clear();
        let mut first = 0;
        while first < n {
            let mark = self.marks[first];
            let (count, len) = ((mark >> 32) as usize, (mark & 0xffff_ffff) as usize);
            if len == 0 || first + len > n {
                set.recount_names(py, &self.names);
                return Err(pyo3::exceptions::PyRuntimeError::new_err(format!(
                    "episode infos: the step's chunks did not cover its {n} envs (none at env {first})"
                )));
            }
            set.rows.extend(self.found[first..first + count].iter().map(|&i| i as usize));
            first += len;
        }
        if done.astray {
            set.recount_names(py, &self.names);
            return Err(pyo3::exceptions::PyRuntimeError::new_err(
                "episode infos: a row of the end reasons did not hold what was written there",
            ));
        }
        set.settle_names(py, &self.names, |i| reason[i]);
        set.pending = false;
        let bad = done.bad;
        if bad != 0 {
            return Err(no_name(bad));
        }
        if set.rows.is_empty() {
            return Ok(PyDict::new(py).into_any());
        }
        Ok(set.dicts(py, &self.names)?.into_any())
    }

    /// Ends a prepared set's step that was refused (nothing stepped, so nothing written).
    pub fn release(&mut self, done: FillDone) {
        self.kept[done.set].pending = false;
    }

    /// What `step_vector` returns as its infos: those of `rows()` ([`build_episode_infos`])
    /// when an episode ended, else an empty dict; in kept arrays when a set is free.
    pub fn step_infos<'a, 'py>(
        &mut self,
        py: Python<'py>,
        ended: bool,
        rows: impl FnOnce() -> EpisodeRows<'a>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        if !ended {
            return Ok(PyDict::new(py).into_any());
        }
        let rows = rows();
        let n = rows.reason.len();
        let at = ended_rows(&rows, &self.names)?;
        if let Some(set) = self.kept.iter_mut().find(|s| s.n == n && !s.pending && s.unshared(py)) {
            set.refill(py, &rows, &at, dt, &self.names)?;
            return Ok(set.dicts(py, &self.names)?.into_any());
        }
        let set = fresh_arrays(py, n, &rows, at, dt, &self.names)?;
        let info = set.dicts(py, &self.names)?;
        if self.kept.len() < KEPT {
            self.kept.push(set);
        } else {
            self.kept[self.next] = set;
            self.next = (self.next + 1) % KEPT;
        }
        Ok(info.into_any())
    }
}

impl Drop for InfoCache {
    fn drop(&mut self) {
        // A set left pending by a step that never returned (a panic) may hold end reasons
        // rewritten without their counts settled: settled before numpy releases them.
        if self.kept.iter().any(|s| s.pending) {
            Python::attach(|py| {
                for s in self.kept.iter_mut().filter(|s| s.pending) {
                    s.recount_names(py, &self.names);
                }
            });
        }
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
    if reason_names.len() >= usize::from(u8::MAX) {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "episode infos: at most {} end reason names (codes are bytes), got {}",
            u8::MAX - 1,
            reason_names.len()
        )));
    }
    let names = InfoNames::new(
        reason_names.iter().map(Bound::unbind).collect(),
        metric_names.iter().map(Bound::unbind).collect(),
    );
    build_episode_infos(py, &EpisodeRows { reason: &reason, ret: &ret, len: &len, metrics: &metrics }, dt, &names)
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
