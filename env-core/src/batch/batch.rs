//! N envs of one task, stepped in parallel into caller-provided flat buffers.

use super::pool::{MAX_THREADS, SpinPool};
use super::{AutoresetMode, BatchError};
use crate::math::Real;
use crate::tasks::controllers::Policy;
use crate::tasks::{ActionKind, EndCode, EnvRng, STEP_GROUP, StepItem, Task, TaskSpec, Transition};
use rand::SeedableRng;
use std::mem::MaybeUninit;
use std::sync::Arc;

/// Bookkeeping of one env beside the task's own state.
#[derive(Clone)]
struct Slot<E> {
    env: E,
    /// Boxed: the generator (320 bytes) is touched only when a step draws (noise) or an
    /// episode starts, so it stays out of the cache lines every step reads.
    rng: Box<EnvRng>,
    ep: RunningEpisode,
}

/// The running episode's figures: together, so that a step's bookkeeping holds one reference
/// to them.
#[derive(Clone, Copy, Default)]
struct RunningEpisode {
    elapsed: u64,
    episode_return: f64,
    /// The episode ended; under `next_step` the next step resets, under `disabled` stepping
    /// is refused until a reset.
    finished: bool,
}

/// The rows of every output buffer for one chunk of envs.
type OutRows<'a> = (
    &'a mut [f32],
    &'a mut [f32],
    &'a mut [bool],
    &'a mut [bool],
    &'a mut [f32],
    &'a mut [u8],
    &'a mut [f32],
    &'a mut [u32],
    &'a mut [Real],
);

/// Where a step writes its results: flat row-major buffers the caller owns (numpy arrays in
/// the Python package), each with one row per env. Nothing is allocated per step.
pub struct StepBuffers<'a> {
    /// `[N × obs_dim]` observations after the step (under `same_step`, the new episode's first
    /// observation for envs that finished).
    pub obs: &'a mut [f32],
    /// `[N]` rewards.
    pub rewards: &'a mut [f32],
    /// `[N]` gymnasium `terminated` flags.
    pub terminated: &'a mut [bool],
    /// `[N]` gymnasium `truncated` flags.
    pub truncated: &'a mut [bool],
    /// `[N × obs_dim]` final observations: written, under `same_step`, for the envs that
    /// finished at this step; untouched otherwise.
    pub final_obs: &'a mut [f32],
    /// `[N]` how the episode that ended at this step ended, 0 for none: code `k` of
    /// [`TaskSpec::end_reason_names`] (the task's terminations, then the time limit).
    pub end_reason: &'a mut [u8],
    /// `[N]` the return of the episode that ended at this step (untouched for the others).
    pub episode_return: &'a mut [f32],
    /// `[N]` the length in steps of the episode that ended (untouched for the others).
    pub episode_length: &'a mut [u32],
    /// `[N × metric_count]` the metrics of the episode that ended (untouched for the others).
    pub final_metrics: &'a mut [Real],
}

/// N envs of one [`Task`], stepped in parallel on a thread pool of the batch's own (the calling
/// thread takes a share; see [`SpinPool`]).
///
/// Env `i` of a batch seeded `s` draws from stream `i` of a ChaCha8 generator keyed by `s`,
/// and every env is stepped independently of the others, so results are bit-identical for
/// any thread count and any chunking.
pub struct Batch<T: Task> {
    task: T,
    slots: Vec<Slot<T::Env>>,
    mode: AutoresetMode,
    pool: Option<Arc<SpinPool>>,
    threads: usize,
    /// Scratch bitset for checking that a subset's env ids are distinct (allocated once).
    seen: Vec<u64>,
    /// A `Discrete` task's choices as the float rows its steps read ([`Batch::step_choices`];
    /// one per env, allocated once; empty for other tasks).
    choice_rows: Vec<f32>,
}

/// Most envs one batch may hold (2^24, about 16.8 million): a documented limit, refused as a
/// bad argument; below it, a batch that would not fit in memory is refused as
/// [`BatchError::OutOfMemory`].
pub const MAX_ENVS: usize = 1 << 24;

/// The request of [`BatchError::OutOfMemory`].
fn size_request(num_envs: usize, per_env: u64) -> String {
    format!("a batch of {num_envs} envs of about {per_env} B each (with their buffers)")
}

/// Refuses `num_envs` beyond [`MAX_ENVS`] (a bad argument), or needing more than `available`
/// bytes at `per_env` each.
fn check_size(num_envs: usize, per_env: u64, available: Option<u64>) -> Result<(), BatchError> {
    if num_envs > MAX_ENVS {
        return Err(BatchError::Invalid(format!("num_envs must be at most {MAX_ENVS}, got {num_envs}")));
    }
    let needed = per_env.saturating_mul(num_envs as u64);
    match available {
        Some(available) if needed > available => {
            Err(BatchError::OutOfMemory { what: size_request(num_envs, per_env), needed, available })
        }
        _ => Ok(()),
    }
}

/// Most terminations a task may declare (their codes, the running code and the time limit's
/// fit a byte).
pub const MAX_TERMINATIONS: usize = 250;

/// Below this many envs per thread the batch steps in the calling thread: the work is too
/// small to pay for the pool's hand-off (on the 2-core development VM, 64 envs step faster on
/// one thread than on two; 128 envs faster on two).
pub const MIN_ENVS_PER_THREAD: usize = 64;

/// The pool of a batch stepping on `threads` threads: `threads − 1` workers, since the calling
/// thread steps a share itself.
fn build_pool(threads: usize) -> Result<SpinPool, BatchError> {
    SpinPool::new(threads).map_err(|e| BatchError::Invalid(format!("could not start {threads} threads: {e}")))
}

/// The rows of a chunk, borrowed again (to read them after stepping into them).
#[inline(always)]
fn reborrow<'b>(r: &'b mut OutRows<'_>) -> OutRows<'b> {
    (&mut *r.0, &mut *r.1, &mut *r.2, &mut *r.3, &mut *r.4, &mut *r.5, &mut *r.6, &mut *r.7, &mut *r.8)
}

/// A stepped chunk's episode outputs, as [`Batch::step_observed`] hands them over: the rows
/// of the envs `first..first + end_reason.len()` of the step's [`StepBuffers`].
#[derive(Clone, Copy, Debug)]
pub struct ChunkEpisodes<'a> {
    /// The chunk's first env.
    pub first: usize,
    /// Per env, 0 while its episode runs, else the code of how it ended
    /// ([`StepBuffers::end_reason`]).
    pub end_reason: &'a [u8],
    /// The ended episodes' returns ([`StepBuffers::episode_return`]; other rows unspecified).
    pub episode_return: &'a [f32],
    /// The ended episodes' lengths in steps ([`StepBuffers::episode_length`]).
    pub episode_length: &'a [u32],
    /// The ended episodes' final metrics, `[envs × metrics]` row-major
    /// ([`StepBuffers::final_metrics`]).
    pub final_metrics: &'a [Real],
}

impl<'a> ChunkEpisodes<'a> {
    #[inline(always)]
    fn of(first: usize, r: &'a OutRows<'_>) -> Self {
        ChunkEpisodes { first, end_reason: r.5, episode_return: r.6, episode_length: r.7, final_metrics: r.8 }
    }
}

/// Splits the rows of a chunk after its first `k` envs.
fn split_rows(r: OutRows<'_>, k: usize, od: usize, md: usize) -> (OutRows<'_>, OutRows<'_>) {
    let (o0, o1) = r.0.split_at_mut(k * od);
    let (w0, w1) = r.1.split_at_mut(k);
    let (t0, t1) = r.2.split_at_mut(k);
    let (u0, u1) = r.3.split_at_mut(k);
    let (f0, f1) = r.4.split_at_mut(k * od);
    let (e0, e1) = r.5.split_at_mut(k);
    let (g0, g1) = r.6.split_at_mut(k);
    let (l0, l1) = r.7.split_at_mut(k);
    let (m0, m1) = r.8.split_at_mut(k * md);
    ((o0, w0, t0, u0, f0, e0, g0, l0, m0), (o1, w1, t1, u1, f1, e1, g1, l1, m1))
}

/// Where a stepping env's action comes from: a row of the caller's actions, or a policy
/// computing it into a scratch row from the env just before its step.
trait ActionRow<'a, T: Task> {
    /// The env's action.
    fn get(self, task: &T, env: &T::Env) -> &'a [f32];
}

impl<'a, T: Task> ActionRow<'a, T> for &'a [f32] {
    #[inline(always)]
    fn get(self, _: &T, _: &T::Env) -> &'a [f32] {
        self
    }
}

/// Env `id`'s action computed by `policy` into `row`.
struct Computed<'a, 'p, P> {
    row: &'a mut [f32],
    policy: &'p P,
    id: usize,
}

#[path = "evaluate.rs"]
mod evaluate;

impl<'a, T: Task, P: Policy<T>> ActionRow<'a, T> for Computed<'a, '_, P> {
    #[inline(always)]
    fn get(self, task: &T, env: &T::Env) -> &'a [f32] {
        self.policy.act(task, env, self.id, self.row);
        self.row
    }
}

/// A step's actions as the batch steps them: float rows, or a `Discrete` task's checked
/// integer choices with the rows they are converted into, chunk by chunk, by the thread that
/// steps the chunk ([`Batch::step_choices`]).
enum StepActions<'a> {
    Rows(&'a [f32]),
    Choices(&'a [i64], u32, &'a mut [f32]),
}

impl<'a> StepActions<'a> {
    /// Action values in all (one per env for choices).
    fn len(&self) -> usize {
        match self {
            StepActions::Rows(a) => a.len(),
            StepActions::Choices(c, ..) => c.len(),
        }
    }

    /// The first `k` envs' actions and the rest's (`ad` values per env).
    fn split_at(self, k: usize, ad: usize) -> (Self, Self) {
        match self {
            StepActions::Rows(a) => {
                let (a0, a1) = a.split_at(k * ad);
                (StepActions::Rows(a0), StepActions::Rows(a1))
            }
            StepActions::Choices(c, n, r) => {
                let ((c0, c1), (r0, r1)) = (c.split_at(k), r.split_at_mut(k));
                (StepActions::Choices(c0, n, r0), StepActions::Choices(c1, n, r1))
            }
        }
    }

    /// The rows to step with: the choices written into their rows first
    /// ([`choices_into_rows`]).
    #[inline(always)]
    fn rows(self) -> &'a [f32] {
        match self {
            StepActions::Rows(a) => a,
            StepActions::Choices(c, n, r) => {
                choices_into_rows(c, n, r);
                r
            }
        }
    }
}

/// Checks `Discrete(n)` choices, one per env: an [`BatchError::InvalidChoice`] for the first
/// env whose choice is outside `0..n`.
///
/// Every choice (as unsigned, so a negative one is huge) is at most the bitwise or of them
/// all, so an or below `n` clears them all in one pass that vectorizes (a 64-bit comparison
/// does not, before AVX-512); an or at or past `n` is looked into choice by choice.
pub fn check_choices(choices: &[i64], n: u32) -> Result<(), BatchError> {
    let limit = u64::from(n);
    let or = choices.iter().fold(0u64, |acc, &v| acc | v as u64);
    match if or < limit { None } else { choices.iter().position(|&v| v as u64 >= limit) } {
        None => Ok(()),
        Some(env) => Err(BatchError::InvalidChoice { env, n, value: choices[env] }),
    }
}

/// Writes checked `Discrete(n)` choices (each in `0..n`, [`check_choices`]) into `rows` as
/// floats, the float rows the batch steps. Below 2²⁴ (every task's `n`) through i32, which
/// vectorizes where i64 to f32 does not; the values are the same.
#[inline(always)]
pub fn choices_into_rows(choices: &[i64], n: u32, rows: &mut [f32]) {
    if n <= 1 << 24 {
        for (o, &v) in rows.iter_mut().zip(choices) {
            *o = v as i32 as f32;
        }
    } else {
        for (o, &v) in rows.iter_mut().zip(choices) {
            *o = v as f32;
        }
    }
}

/// The error for the first bad entry of `actions` (the slow path, only taken when the fast
/// check failed): not finite or outside the action space, skipping envs whose action is
/// ignored because they reset at this step (then there may be none).
fn describe_bad_action<E>(
    spec: &TaskSpec,
    slots: &[Slot<E>],
    mode: AutoresetMode,
    actions: &[f32],
    env_of_row: impl Fn(usize) -> usize,
) -> Option<BatchError> {
    let ad = spec.action_dim();
    for (r, row) in actions.chunks(ad).enumerate() {
        let env = env_of_row(r);
        if mode == AutoresetMode::NextStep && slots[env].ep.finished {
            continue;
        }
        for (index, (v, e)) in row.iter().zip(&spec.action).enumerate() {
            if let ActionKind::Discrete(n) = spec.action_kind
                && !(*v >= e.low && *v <= e.high && v.fract() == 0.0)
            {
                let reason = format!("expected an integer in [0, {}] (a Discrete({n}) action)", n.saturating_sub(1));
                return Some(BatchError::InvalidAction { env, index, name: e.name.clone(), value: *v, reason });
            }
            if !(*v >= e.low && *v <= e.high) {
                let reason = if v.is_nan() {
                    "expected a number, got NaN".to_string()
                } else if v.is_infinite() {
                    format!("expected a finite number in [{}, {}]", e.low, e.high)
                } else {
                    format!("expected a number in [{}, {}]", e.low, e.high)
                };
                return Some(BatchError::InvalidAction { env, index, name: e.name.clone(), value: *v, reason });
            }
        }
    }
    None
}

/// The random stream of env `env` of a batch seeded `seed`: what the batch gives that env, for
/// reproducing one env of a batch on its own.
pub fn env_rng(seed: u64, env: usize) -> EnvRng {
    let mut rng = EnvRng::seed_from_u64(seed);
    rng.set_stream(env as u64);
    rng
}

/// The slots of a batch as a raw pointer, for stepping a subset of envs in parallel.
struct SlotsPtr<E>(*mut Slot<E>);

impl<E> Clone for SlotsPtr<E> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<E> Copy for SlotsPtr<E> {}

impl<E> SlotsPtr<E> {
    /// The slots `ids`, in order.
    ///
    /// # Safety
    /// The ids are in range and distinct, and no other reference to these slots is alive.
    unsafe fn pick<'s>(self, ids: &'s [u32]) -> impl Iterator<Item = &'s mut Slot<E>> + 's
    where
        E: 's,
    {
        // SAFETY: the caller's contract.
        ids.iter().map(move |&i| unsafe { &mut *self.0.add(i as usize) })
    }
}

// SAFETY: used only by `Batch::step_subset`, where each part dereferences distinct slots.
unsafe impl<E: Send> Send for SlotsPtr<E> {}
unsafe impl<E: Send> Sync for SlotsPtr<E> {}

/// What stepping one env needs beside the env.
struct StepContext<'t, T> {
    task: &'t T,
    mode: AutoresetMode,
    max_steps: u64,
    od: usize,
    md: usize,
    time_limit_code: u8,
}

impl<'t, T: Task> StepContext<'t, T> {
    fn new(task: &'t T, mode: AutoresetMode) -> Self {
        let spec = task.spec();
        StepContext {
            task,
            mode,
            max_steps: spec.max_episode_steps,
            od: spec.obs_dim(),
            md: spec.metric_names.len(),
            time_limit_code: spec.time_limit_code(),
        }
    }

    /// Steps the envs `slots`, the `k`-th with row `k` of the actions, into row `k` of every
    /// output.
    ///
    /// Running envs are gathered into groups of [`STEP_GROUP`] consecutive ones and stepped
    /// by [`Task::step_group`] (which may advance them together, SIMD across envs); the last
    /// partial group of the chunk is stepped env by env. Envs due to reset reset at once.
    /// Every env's results are those of [`Task::step`] on it alone, so neither the grouping
    /// nor the chunking changes them.
    #[inline]
    fn step_chunk<'s, 'a, A: ActionRow<'a, T>>(
        &self,
        slots: impl Iterator<Item = &'s mut Slot<T::Env>>,
        acts: impl Iterator<Item = A>,
        rows: OutRows<'_>,
    ) where
        T::Env: 's,
    {
        let (od, task) = (self.od, self.task);
        let (obs, mut ends) = Outputs::split(rows, od);
        // A chunk too small for a group (a batch of a few envs) skips the grouping machinery.
        let grouped = obs.len() / od >= STEP_GROUP;
        let mut gathered = Gathered::new();
        for (k, ((slot, action), row)) in slots.zip(acts).zip(obs.chunks_exact_mut(od)).enumerate() {
            let Slot { env, rng, ep } = slot;
            let rng = &mut **rng;
            if ep.finished {
                self.restart(env, rng, ep, row, k, &mut ends);
                continue;
            }
            let action = action.get(task, env);
            let item = StepItem { env, rng, action, obs: row };
            if grouped {
                self.gather(&mut gathered, item, Meta { k, ep }, &mut ends);
            } else {
                let mut item = item;
                let tr = task.step(item.env, item.rng, item.action, item.obs);
                self.finish(&mut item, &mut Meta { k, ep }, tr, &mut ends);
            }
        }
        self.flush(&mut gathered, &mut ends);
    }

    /// [`step_chunk`](StepContext::step_chunk) of a run of consecutive slots with their rows
    /// of `actions` (`ad` values per env), what every full step runs.
    ///
    /// The same envs step in the same groups' way, but a block of [`STEP_GROUP`] slots whose
    /// envs all run (the usual case) is handed to [`Task::step_group`] as it is: its items are
    /// made in straight-line code from the block's slots and rows, not gathered one by one
    /// (CartPole-v1 ends about one episode in 22 per step under random actions, so seven
    /// blocks in ten are whole). Envs of the other blocks are gathered as `step_chunk` does.
    #[inline]
    fn step_run(&self, slots: &mut [Slot<T::Env>], actions: &[f32], ad: usize, rows: OutRows<'_>) {
        let od = self.od;
        let n = slots.len();
        if n < STEP_GROUP {
            return self.step_chunk(slots.iter_mut(), actions.chunks_exact(ad), rows);
        }
        let (obs, mut ends) = Outputs::split(rows, od);
        assert!(obs.len() == n * od && actions.len() == n * ad, "a run's rows match its slots");
        let mut gathered = Gathered::new();
        let blocks =
            slots.chunks_mut(STEP_GROUP).zip(actions.chunks(STEP_GROUP * ad)).zip(obs.chunks_mut(STEP_GROUP * od));
        for (b, ((block, acts), rows)) in blocks.enumerate() {
            let first = b * STEP_GROUP;
            if let Ok(block) = <&mut [Slot<T::Env>; STEP_GROUP]>::try_from(&mut *block)
                && !block.iter().fold(false, |any, s| any | s.ep.finished)
            {
                let mut whole = Gathered::new();
                let (acts, rows) = (acts.as_ptr(), rows.as_mut_ptr());
                for (j, Slot { env, rng, ep }) in block.iter_mut().enumerate() {
                    // SAFETY: the block has STEP_GROUP rows of `ad` action and `od` observation
                    // values (asserted above for the run, whose blocks all hold STEP_GROUP
                    // envs but the last, which has fewer); row `j` is the `j`-th slot's alone.
                    let (action, obs) = unsafe {
                        (
                            std::slice::from_raw_parts(acts.add(j * ad), ad),
                            std::slice::from_raw_parts_mut(rows.add(j * od), od),
                        )
                    };
                    whole.items[j].write(StepItem { env, rng, action, obs });
                    whole.metas[j].write(Meta { k: first + j, ep });
                }
                // SAFETY: all STEP_GROUP entries were written just now (see `Gathered`).
                let (items, metas) = unsafe { whole.full() };
                self.step_group(items, metas, &mut ends);
                continue;
            }
            let rows = rows.chunks_exact_mut(od);
            for (j, ((slot, action), row)) in block.iter_mut().zip(acts.chunks_exact(ad)).zip(rows).enumerate() {
                let Slot { env, rng, ep } = slot;
                let rng = &mut **rng;
                let k = first + j;
                if ep.finished {
                    self.restart(env, rng, ep, row, k, &mut ends);
                    continue;
                }
                self.gather(&mut gathered, StepItem { env, rng, action, obs: row }, Meta { k, ep }, &mut ends);
            }
        }
        self.flush(&mut gathered, &mut ends);
    }

    /// An env whose episode ended the step before (only under next_step): this step resets it
    /// into its row `k` and starts the next episode.
    #[inline(always)]
    fn restart(
        &self,
        env: &mut T::Env,
        rng: &mut EnvRng,
        ep: &mut RunningEpisode,
        row: &mut [f32],
        k: usize,
        ends: &mut Outputs<'_>,
    ) {
        self.task.reset(env, rng, row);
        *ep = RunningEpisode::default();
        // SAFETY: `k` is a row of the chunk, which has as many one-value rows as observation
        // rows (`Outputs::split` asserts the one-value rows' count).
        unsafe { ends.set_flags(k, 0.0, false, false) };
    }

    /// Adds a running env to the group being gathered, and steps the group once it is full.
    #[inline(always)]
    fn gather<'e>(
        &self,
        g: &mut Gathered<'e, T::Env>,
        item: StepItem<'e, T::Env>,
        meta: Meta<'e>,
        ends: &mut Outputs<'_>,
    ) {
        g.items[g.n].write(item);
        g.metas[g.n].write(meta);
        g.n += 1;
        if g.n == STEP_GROUP {
            g.n = 0;
            // SAFETY: all STEP_GROUP entries have been written since the last full group.
            let (items, metas) = unsafe { g.full() };
            self.step_group(items, metas, ends);
        }
    }

    /// Steps the envs still gathered (fewer than a group) one by one.
    #[inline(always)]
    fn flush(&self, g: &mut Gathered<'_, T::Env>, ends: &mut Outputs<'_>) {
        for (item, meta) in g.items[..g.n].iter_mut().zip(&mut g.metas[..g.n]) {
            // SAFETY: entries `..n` have been written since the last full group.
            let (item, meta) = unsafe { (item.assume_init_mut(), meta.assume_init_mut()) };
            let tr = self.task.step(item.env, item.rng, item.action, item.obs);
            self.finish(item, meta, tr, ends);
        }
        g.n = 0;
    }

    /// One full group stepped by [`Task::step_group`], then each env's bookkeeping.
    #[inline(always)]
    fn step_group(
        &self,
        items: &mut [StepItem<'_, T::Env>; STEP_GROUP],
        metas: &mut [Meta<'_>; STEP_GROUP],
        ends: &mut Outputs<'_>,
    ) {
        let mut out = [Transition { reward: 0.0, end: EndCode::RUNNING }; STEP_GROUP];
        self.task.step_group(items, &mut out);
        // `out` by reference, each transition read as it was written: moving the array into
        // the iterator copied it with wide loads of narrow stores, which stalled on store
        // forwarding (a tenth of this loop's time in CartPole-v1).
        for ((item, meta), tr) in items.iter_mut().zip(metas.iter_mut()).zip(out.iter()) {
            self.finish(item, meta, *tr, ends);
        }
    }

    /// The batch's part of an env's step after the task's: the flags, the episode's return and
    /// length, and at an episode's end its figures and the autoreset.
    #[inline(always)]
    fn finish(&self, item: &mut StepItem<'_, T::Env>, m: &mut Meta<'_>, tr: Transition, ends: &mut Outputs<'_>) {
        let (od, md, k) = (self.od, self.md, m.k);
        let ep = &mut *m.ep;
        ep.elapsed += 1;
        ep.episode_return += tr.reward as f64;
        let terminal = tr.end.is_termination();
        let timeout = !terminal && ep.elapsed >= self.max_steps;
        // SAFETY: `k` is the row of a stepped env of this chunk (`step_chunk` and `step_run`
        // enumerate them), and the chunk has as many one-value rows as observation rows
        // (`Outputs::split` asserts it).
        unsafe { ends.set_flags(k, tr.reward, terminal, timeout) };
        if terminal || timeout {
            ends.reason[k] = if terminal { tr.end.0 } else { self.time_limit_code };
            ends.ret[k] = ep.episode_return as f32;
            ends.len[k] = ep.elapsed.min(u32::MAX as u64) as u32;
            self.task.metrics(item.env, &mut ends.fmet[k * md..(k + 1) * md]);
            if self.mode == AutoresetMode::SameStep {
                ends.fobs[k * od..(k + 1) * od].copy_from_slice(item.obs);
                self.task.reset(item.env, item.rng, item.obs);
                ep.elapsed = 0;
                ep.episode_return = 0.0;
            } else {
                ep.finished = true;
                // The next step resets this env from its generator, which lies apart from the
                // slot and is read by nothing else: fetched now, it is in this core's cache by
                // then (each thread steps the same envs step after step).
                super::prefetch::lines_of(&*item.rng);
            }
        }
    }
}

/// Running envs waiting to step as a group of [`STEP_GROUP`]: entries `..n` are written. In
/// place, not as `Option`s moved into a fresh array when the group is full: that copy loaded
/// wide what had just been stored narrow, and stalled on store forwarding.
struct Gathered<'e, E> {
    items: [MaybeUninit<StepItem<'e, E>>; STEP_GROUP],
    metas: [MaybeUninit<Meta<'e>>; STEP_GROUP],
    n: usize,
}

impl<'e, E> Gathered<'e, E> {
    fn new() -> Self {
        Gathered {
            items: [const { MaybeUninit::uninit() }; STEP_GROUP],
            metas: [const { MaybeUninit::uninit() }; STEP_GROUP],
            n: 0,
        }
    }

    /// The full group.
    ///
    /// # Safety
    /// All STEP_GROUP entries have been written. (`MaybeUninit<X>` has the layout of `X`, so
    /// the arrays are then initialized `[X; STEP_GROUP]`; both types hold only references,
    /// nothing to drop, so the entries may be overwritten afterwards.)
    #[inline(always)]
    unsafe fn full(&mut self) -> (&mut [StepItem<'e, E>; STEP_GROUP], &mut [Meta<'e>; STEP_GROUP]) {
        // SAFETY: per the contract.
        unsafe {
            (
                &mut *self.items.as_mut_ptr().cast::<[StepItem<'e, E>; STEP_GROUP]>(),
                &mut *self.metas.as_mut_ptr().cast::<[Meta<'e>; STEP_GROUP]>(),
            )
        }
    }
}

/// A stepping env's row in the chunk and its slot's bookkeeping, while its group waits to
/// step.
struct Meta<'a> {
    k: usize,
    ep: &'a mut RunningEpisode,
}

/// A chunk's output rows besides the observations, indexed by the env's row in the chunk:
/// those every step writes, then those written at an episode's end.
struct Outputs<'a> {
    rew: &'a mut [f32],
    term: &'a mut [bool],
    trunc: &'a mut [bool],
    reason: &'a mut [u8],
    fobs: &'a mut [f32],
    ret: &'a mut [f32],
    len: &'a mut [u32],
    fmet: &'a mut [Real],
}

impl<'a> Outputs<'a> {
    /// A chunk's observation rows (`od` values per env) and its other outputs, checked to hold
    /// as many one-value rows as observation rows.
    fn split(rows: OutRows<'a>, od: usize) -> (&'a mut [f32], Self) {
        let (obs, rew, term, trunc, fobs, reason, ret, len, fmet) = rows;
        let n = obs.len() / od;
        assert!(
            [rew.len(), term.len(), trunc.len(), reason.len()].iter().all(|&l| l == n),
            "a chunk's one-value rows match its observation rows"
        );
        (obs, Outputs { rew, term, trunc, reason, fobs, ret, len, fmet })
    }

    /// Row `k`'s reward and flags, its end reason cleared, without bounds checks (four per
    /// env, in the hottest loop of every step).
    ///
    /// # Safety
    /// `k` must be below the length of `rew`, `term`, `trunc` and `reason`.
    #[inline(always)]
    unsafe fn set_flags(&mut self, k: usize, reward: f32, terminated: bool, truncated: bool) {
        debug_assert!(k < self.rew.len() && k < self.term.len() && k < self.trunc.len() && k < self.reason.len());
        // SAFETY: by the caller's promise.
        unsafe {
            *self.rew.get_unchecked_mut(k) = reward;
            *self.term.get_unchecked_mut(k) = terminated;
            *self.trunc.get_unchecked_mut(k) = truncated;
            *self.reason.get_unchecked_mut(k) = 0;
        }
    }
}

impl<'a> StepBuffers<'a> {
    fn into_rows(self) -> OutRows<'a> {
        let StepBuffers {
            obs,
            rewards,
            terminated,
            truncated,
            final_obs,
            end_reason,
            episode_return,
            episode_length,
            final_metrics,
        } = self;
        (obs, rewards, terminated, truncated, final_obs, end_reason, episode_return, episode_length, final_metrics)
    }
}

impl<T: Task> Batch<T> {
    /// A batch of `num_envs` envs of `task`, seeded `seed`, stepping on `num_threads` threads
    /// (`None`: one per available core). Envs are reset before the first step by
    /// [`Batch::reset`].
    pub fn new(
        task: T,
        num_envs: usize,
        seed: u64,
        mode: AutoresetMode,
        num_threads: Option<usize>,
    ) -> Result<Self, BatchError> {
        if num_envs == 0 {
            return Err(BatchError::Invalid("num_envs must be at least 1".into()));
        }
        let threads = match num_threads {
            Some(0) => return Err(BatchError::Invalid("num_threads must be at least 1".into())),
            Some(n) if n > MAX_THREADS => {
                return Err(BatchError::Invalid(format!("num_threads must be at most {MAX_THREADS}, got {n}")));
            }
            Some(n) => n,
            None => std::thread::available_parallelism().map_or(1, |n| n.get()).min(MAX_THREADS),
        };
        let pool = if threads > 1 && num_envs >= 2 * MIN_ENVS_PER_THREAD {
            Some(Arc::new(build_pool(threads)?))
        } else {
            None
        };
        Self::build(task, num_envs, seed, mode, pool, threads)
    }

    /// A batch like [`Batch::new`] stepping on a pool that other batches may share (the env
    /// server's sessions share one): see [`SpinPool::run`].
    pub fn with_pool(
        task: T,
        num_envs: usize,
        seed: u64,
        mode: AutoresetMode,
        pool: Arc<SpinPool>,
    ) -> Result<Self, BatchError> {
        if num_envs == 0 {
            return Err(BatchError::Invalid("num_envs must be at least 1".into()));
        }
        let threads = pool.threads();
        let pool = (num_envs >= 2 * MIN_ENVS_PER_THREAD).then_some(pool);
        Self::build(task, num_envs, seed, mode, pool, threads)
    }

    fn build(
        task: T,
        num_envs: usize,
        seed: u64,
        mode: AutoresetMode,
        pool: Option<Arc<SpinPool>>,
        threads: usize,
    ) -> Result<Self, BatchError> {
        let spec = task.spec();
        if spec.metric_names.is_empty() || spec.obs_dim() == 0 || spec.action_dim() == 0 {
            return Err(BatchError::Invalid(
                "a task must declare observations, actions and at least one metric".into(),
            ));
        }
        if let ActionKind::Discrete(n) = spec.action_kind
            && (n == 0
                || n > 1 << 24
                || spec.action.len() != 1
                || spec.action[0].low != 0.0
                || spec.action[0].high != (n - 1) as f32)
        {
            return Err(BatchError::Invalid(format!(
                "a Discrete({n}) task declares one action entry with bounds 0 and {}",
                n.saturating_sub(1)
            )));
        }
        if spec.terminations.len() > MAX_TERMINATIONS {
            return Err(BatchError::Invalid(format!(
                "a task may declare at most {MAX_TERMINATIONS} terminations, got {}",
                spec.terminations.len()
            )));
        }
        let mut slots = Vec::new();
        Self::reserve(&task, num_envs, &mut slots)?;
        slots.extend((0..num_envs).map(|i| Slot {
            env: task.make_env(),
            rng: Box::new(env_rng(seed, i)),
            ep: RunningEpisode { finished: true, ..RunningEpisode::default() },
        }));
        let choice_rows =
            if matches!(spec.action_kind, ActionKind::Discrete(_)) { vec![0.0; num_envs] } else { Vec::new() };
        Ok(Batch { task, slots, mode, pool, threads, seen: vec![0; num_envs.div_ceil(64)], choice_rows })
    }

    /// Bytes one env of `task` takes with its output buffers: its slot, its random stream
    /// (with the allocator's overhead), what the task says its env owns on the heap, and one
    /// row of every step buffer.
    pub fn bytes_per_env(task: &T) -> u64 {
        let s = task.spec();
        let buffers = 2 * 4 * s.obs_dim() + 4 * 3 + 3 + 8 * s.metric_names.len() + 4 * s.action_dim();
        let rng = std::mem::size_of::<EnvRng>() + 16;
        (std::mem::size_of::<Slot<T::Env>>() + rng + task.env_heap_bytes() + buffers) as u64
    }

    /// Refuses a batch beyond [`MAX_ENVS`] or beyond the memory available, then reserves
    /// its slots (an allocation failure is refused the same way, not an abort).
    fn reserve(task: &T, num_envs: usize, slots: &mut Vec<Slot<T::Env>>) -> Result<(), BatchError> {
        let per_env = Self::bytes_per_env(task);
        let available = super::memory::available_memory();
        check_size(num_envs, per_env, available)?;
        slots.try_reserve_exact(num_envs).map_err(|_| BatchError::OutOfMemory {
            what: size_request(num_envs, per_env),
            needed: per_env.saturating_mul(num_envs as u64),
            available: available.unwrap_or(0),
        })
    }

    /// Replaces the thread pool by a new one with the same number of threads, abandoning the
    /// old one without touching it. For a process that forked: its child inherits the pool's
    /// memory but not its threads, so any use of the old pool would wait forever.
    pub fn rebuild_thread_pool(&mut self) -> Result<(), BatchError> {
        if let Some(old) = self.pool.take() {
            // Dropping would signal threads that do not exist in this process.
            std::mem::forget(old);
            self.pool = Some(Arc::new(build_pool(self.threads)?));
        }
        Ok(())
    }

    /// The task.
    pub fn task(&self) -> &T {
        &self.task
    }

    /// The task's spaces and names.
    pub fn spec(&self) -> &TaskSpec {
        self.task.spec()
    }

    /// Number of envs.
    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }

    /// The autoreset mode.
    pub fn autoreset_mode(&self) -> AutoresetMode {
        self.mode
    }

    /// Threads used for stepping.
    pub fn num_threads(&self) -> usize {
        if self.pool.is_some() { self.threads } else { 1 }
    }

    fn check(buffer: &'static str, got: usize, expected: usize) -> Result<(), BatchError> {
        if got == expected { Ok(()) } else { Err(BatchError::BufferSize { buffer, expected, got }) }
    }

    /// Resets every env; with `seed`, first re-seeds env `i` to stream `i` of `seed`.
    /// Writes the first observations into `obs` (`[N × obs_dim]`).
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), BatchError> {
        self.reset_where(None, seed, obs)
    }

    /// Resets the envs whose `mask` entry is true (re-seeding them first when `seed` is given)
    /// and writes their observation rows; the other rows of `obs` are left untouched.
    pub fn reset_masked(&mut self, mask: &[bool], seed: Option<u64>, obs: &mut [f32]) -> Result<(), BatchError> {
        Self::check("reset_mask", mask.len(), self.num_envs())?;
        self.reset_where(Some(mask), seed, obs)
    }

    fn reset_where(&mut self, mask: Option<&[bool]>, seed: Option<u64>, obs: &mut [f32]) -> Result<(), BatchError> {
        let od = self.spec().obs_dim();
        let n = self.num_envs();
        Self::check("obs", obs.len(), n * od)?;
        let task = &self.task;
        let slots = &mut self.slots;
        let reset_one = |(i, (slot, row)): (usize, (&mut Slot<T::Env>, &mut [f32]))| {
            if mask.is_some_and(|m| !m[i]) {
                return;
            }
            if let Some(s) = seed {
                *slot.rng = env_rng(s, i);
            }
            task.reset(&mut slot.env, &mut slot.rng, row);
            slot.ep = RunningEpisode::default();
        };
        let reset_part = |first: usize, (slots, obs): (&mut [Slot<T::Env>], &mut [f32])| {
            for (k, pair) in slots.iter_mut().zip(obs.chunks_mut(od)).enumerate() {
                reset_one((first + k, pair));
            }
        };
        match &self.pool {
            Some(pool) => pool.run_split(
                (slots.as_mut_slice(), obs),
                n,
                |(s, o), k| {
                    let ((s0, s1), (o0, o1)) = (s.split_at_mut(k), o.split_at_mut(k * od));
                    ((s0, o0), (s1, o1))
                },
                reset_part,
            ),
            None => reset_part(0, (slots.as_mut_slice(), obs)),
        }
        Ok(())
    }

    /// Steps every env with its row of `actions` (`[N × action_dim]`), writing into `out`.
    ///
    /// Every action is checked first (finite and inside the action space); on an error nothing
    /// is stepped. Allocation-free.
    pub fn step(&mut self, actions: &[f32], out: StepBuffers<'_>) -> Result<(), BatchError> {
        self.step_then(StepActions::Rows(actions), out, |_: ChunkEpisodes<'_>| {})
    }

    /// [`Batch::step`], handing each chunk's episode outputs to `observe` as soon as the chunk
    /// is stepped, on the thread that stepped it (while other chunks may still be stepping):
    /// a caller that gathers what ended (the Python vector env's episode infos) reads them
    /// where they were just written, in that core's cache, and on every stepping thread at
    /// once instead of after the step on one. The chunks cover the batch, each once, in no
    /// particular order; nothing is observed when the step is refused.
    pub fn step_observed(
        &mut self,
        actions: &[f32],
        out: StepBuffers<'_>,
        observe: &(dyn Fn(ChunkEpisodes<'_>) + Sync),
    ) -> Result<(), BatchError> {
        self.step_then(StepActions::Rows(actions), out, observe)
    }

    /// Steps every env of a `Discrete(n)` task with its integer choice (`choices[i]` in
    /// `0..n` for env `i`), as [`Batch::step`] does with the choices as float rows. The
    /// choices are checked first, all of them (an [`BatchError::InvalidChoice`] steps
    /// nothing); each chunk's are then converted by the thread that steps it, into rows the
    /// batch keeps, so the calling thread does no pass over the actions but the check.
    /// Allocation-free.
    pub fn step_choices(&mut self, choices: &[i64], out: StepBuffers<'_>) -> Result<(), BatchError> {
        self.step_choices_then(choices, out, |_: ChunkEpisodes<'_>| {})
    }

    /// [`Batch::step_choices`] with each chunk's episode outputs handed to `observe` as in
    /// [`Batch::step_observed`].
    pub fn step_choices_observed(
        &mut self,
        choices: &[i64],
        out: StepBuffers<'_>,
        observe: &(dyn Fn(ChunkEpisodes<'_>) + Sync),
    ) -> Result<(), BatchError> {
        self.step_choices_then(choices, out, observe)
    }

    #[inline(always)]
    fn step_choices_then(
        &mut self,
        choices: &[i64],
        out: StepBuffers<'_>,
        observe: impl Fn(ChunkEpisodes<'_>) + Sync,
    ) -> Result<(), BatchError> {
        let ActionKind::Discrete(n) = self.task.spec().action_kind else {
            return Err(BatchError::Invalid(
                "step_choices: this task's actions are continuous; step it with float rows".into(),
            ));
        };
        let mut rows = std::mem::take(&mut self.choice_rows);
        let stepped = self.step_then(StepActions::Choices(choices, n, &mut rows), out, observe);
        self.choice_rows = rows;
        stepped
    }

    /// [`Batch::step`] with `observe` called after each chunk ([`Batch::step_observed`]).
    #[inline(always)]
    fn step_then(
        &mut self,
        actions: StepActions<'_>,
        out: StepBuffers<'_>,
        observe: impl Fn(ChunkEpisodes<'_>) + Sync,
    ) -> Result<(), BatchError> {
        let n = self.num_envs();
        self.check_step(n, actions.len(), &out)?;
        if self.mode == AutoresetMode::Disabled
            && let Some(env) = self.slots.iter().position(|s| s.ep.finished)
        {
            return Err(BatchError::NeedsReset { env });
        }
        let spec = self.task.spec();
        let (od, ad, md) = (spec.obs_dim(), spec.action_dim(), spec.metric_names.len());
        match &actions {
            StepActions::Rows(a) => {
                if !Self::actions_in_space(spec, a)
                    && let Some(e) = describe_bad_action(spec, &self.slots, self.mode, a, |k| k)
                {
                    return Err(e);
                }
            }
            StepActions::Choices(c, n, _) => check_choices(c, *n)?,
        }
        let ctx = StepContext::new(&self.task, self.mode);
        let rows = out.into_rows();
        let slots = self.slots.as_mut_slice();
        match &self.pool {
            // The calling thread steps one share itself and the pool's workers the others: no
            // hand-off to the pool and back, which costs two thread wake-ups per step.
            Some(pool) => pool.run_split(
                (slots, actions, rows),
                n,
                |(s, a, r), k| {
                    let (s0, s1) = s.split_at_mut(k);
                    let (a0, a1) = a.split_at(k, ad);
                    let (r0, r1) = split_rows(r, k, od, md);
                    ((s0, a0, r0), (s1, a1, r1))
                },
                |first, (s, a, mut r)| {
                    ctx.step_run(s, a.rows(), ad, reborrow(&mut r));
                    observe(ChunkEpisodes::of(first, &r));
                },
            ),
            // Small batches step in the calling thread, without touching any pool.
            None => {
                let mut rows = rows;
                ctx.step_run(slots, actions.rows(), ad, reborrow(&mut rows));
                observe(ChunkEpisodes::of(0, &rows));
            }
        }
        Ok(())
    }

    /// Steps only the envs `env_ids` (distinct, in any order), env `env_ids[k]` with row `k` of
    /// `actions` (`[K × action_dim]`), writing row `k` of every buffer of `out` (each sized
    /// for K envs). The other envs are untouched. This is what asynchronous stepping (the env
    /// server's `send(actions, env_ids)`) runs; results per env are the same as with
    /// [`Batch::step`], whatever the subsets. Allocation-free; on an error nothing is stepped.
    pub fn step_subset(&mut self, env_ids: &[u32], actions: &[f32], out: StepBuffers<'_>) -> Result<(), BatchError> {
        self.check_ids(env_ids)?;
        let k = env_ids.len();
        self.check_step(k, actions.len(), &out)?;
        if self.mode == AutoresetMode::Disabled
            && let Some(&env) = env_ids.iter().find(|&&i| self.slots[i as usize].ep.finished)
        {
            return Err(BatchError::NeedsReset { env: env as usize });
        }
        let spec = self.task.spec();
        let (od, ad, md) = (spec.obs_dim(), spec.action_dim(), spec.metric_names.len());
        if !Self::actions_in_space(spec, actions)
            && let Some(e) = describe_bad_action(spec, &self.slots, self.mode, actions, |r| env_ids[r] as usize)
        {
            return Err(e);
        }
        let ctx = StepContext::new(&self.task, self.mode);
        let rows = out.into_rows();
        let base = SlotsPtr(self.slots.as_mut_ptr());
        // The ids are distinct and in range (checked above), so every slot is borrowed mutably
        // at most once, by the one part that holds its id.
        match &self.pool {
            Some(pool) if k >= 2 * MIN_ENVS_PER_THREAD => pool.run_split(
                (env_ids, actions, rows),
                k,
                |(ids, a, r), j| {
                    let (i0, i1) = ids.split_at(j);
                    let (a0, a1) = a.split_at(j * ad);
                    let (r0, r1) = split_rows(r, j, od, md);
                    ((i0, a0, r0), (i1, a1, r1))
                },
                |_, (ids, a, r)| ctx.step_chunk(unsafe { base.pick(ids) }, a.chunks_exact(ad), r),
            ),
            _ => ctx.step_chunk(unsafe { base.pick(env_ids) }, actions.chunks_exact(ad), rows),
        }
        Ok(())
    }

    /// Resets only the envs `env_ids` (distinct), re-seeding env `i` to stream `i` of `seed`
    /// first when given, and writes env `env_ids[k]`'s first observation into row `k` of
    /// `obs` (`[K × obs_dim]`).
    pub fn reset_subset(&mut self, env_ids: &[u32], seed: Option<u64>, obs: &mut [f32]) -> Result<(), BatchError> {
        self.check_ids(env_ids)?;
        let od = self.spec().obs_dim();
        Self::check("obs", obs.len(), env_ids.len() * od)?;
        for (&i, row) in env_ids.iter().zip(obs.chunks_mut(od)) {
            let i = i as usize;
            let slot = &mut self.slots[i];
            if let Some(s) = seed {
                *slot.rng = env_rng(s, i);
            }
            self.task.reset(&mut slot.env, &mut slot.rng, row);
            slot.ep = RunningEpisode::default();
        }
        Ok(())
    }

    /// Checks that `env_ids` are in range and distinct, with the scratch bitset.
    fn check_ids(&mut self, env_ids: &[u32]) -> Result<(), BatchError> {
        let n = self.num_envs();
        self.seen.fill(0);
        for &i in env_ids {
            let i = i as usize;
            if i >= n {
                return Err(BatchError::EnvIds(format!("env id {i} out of range for {n} envs")));
            }
            let (w, b) = (i / 64, 1u64 << (i % 64));
            if self.seen[w] & b != 0 {
                return Err(BatchError::EnvIds(format!("env id {i} appears twice")));
            }
            self.seen[w] |= b;
        }
        Ok(())
    }

    fn check_step(&self, k: usize, actions: usize, out: &StepBuffers<'_>) -> Result<(), BatchError> {
        let spec = self.task.spec();
        let (od, ad, md) = (spec.obs_dim(), spec.action_dim(), spec.metric_names.len());
        Self::check("actions", actions, k * ad)?;
        Self::check("obs", out.obs.len(), k * od)?;
        Self::check("rewards", out.rewards.len(), k)?;
        Self::check("terminated", out.terminated.len(), k)?;
        Self::check("truncated", out.truncated.len(), k)?;
        Self::check("final_obs", out.final_obs.len(), k * od)?;
        Self::check("end_reason", out.end_reason.len(), k)?;
        Self::check("episode_return", out.episode_return.len(), k)?;
        Self::check("episode_length", out.episode_length.len(), k)?;
        Self::check("final_metrics", out.final_metrics.len(), k * md)
    }

    /// The fast check of every action against the action space (no NaN passes).
    fn actions_in_space(spec: &TaskSpec, actions: &[f32]) -> bool {
        let ad = spec.action_dim();
        if let ActionKind::Discrete(n) = spec.action_kind {
            // One entry, an integer in 0..n: the same branch-free scan, plus integrality by
            // rounding with 2²³ (exact for 0 ≤ v < 2²³, where the sum keeps no fraction bits;
            // `fract` would be a libm call per value, and a round trip through an integer does
            // not vectorize). NaN fails the comparisons. Beyond 2²³ an odd integer fails it
            // too; that only sends the batch to the exact check, which passes it.
            const ROUND: f32 = 8_388_608.0;
            let hi = n.saturating_sub(1) as f32;
            let mut ok = true;
            for v in actions {
                ok &= (*v >= 0.0) & (*v <= hi) & ((*v + ROUND) - ROUND == *v);
            }
            return ok;
        }
        // The check runs on the calling thread before the pool starts, so it is written to
        // vectorize: the bounds repeated over eight values (when the action dimension divides
        // eight) and compared without short-circuits (NaN fails both comparisons).
        if ad > 0 && 8 % ad == 0 {
            let lo: [f32; 8] = std::array::from_fn(|j| spec.action[j % ad].low);
            let hi: [f32; 8] = std::array::from_fn(|j| spec.action[j % ad].high);
            let mut blocks = actions.chunks_exact(8);
            let mut ok = true;
            for b in &mut blocks {
                for j in 0..8 {
                    ok &= (b[j] >= lo[j]) & (b[j] <= hi[j]);
                }
            }
            let tail = blocks.remainder();
            return ok && tail.iter().enumerate().all(|(j, v)| *v >= lo[j] && *v <= hi[j]);
        }
        actions.chunks(ad).all(|row| row.iter().zip(&spec.action).all(|(v, e)| *v >= e.low && *v <= e.high))
    }

    /// Writes the paper's baseline controller's action for every env (`[N × action_dim]`),
    /// computed in parallel from each env's latest sensor readings with its own gains
    /// ([`Batch::set_gains`]): feed it to [`Batch::step`] to run the baseline.
    pub fn baseline_actions(&self, out: &mut [f32]) -> Result<(), BatchError> {
        self.policy_actions(&crate::tasks::controllers::Baseline, out)
    }

    /// Writes the physical state of every env, `[N × state_dim]` in the order of
    /// [`TaskSpec::state_names`].
    pub fn state(&self, out: &mut [Real]) -> Result<(), BatchError> {
        self.readout("state", self.spec().state_names.len(), out, T::state)
    }

    /// Writes the parameters in use by every env, `[N × param_dim]` in the order of
    /// [`TaskSpec::param_names`].
    pub fn params(&self, out: &mut [Real]) -> Result<(), BatchError> {
        self.readout("params", self.spec().param_names.len(), out, T::params)
    }

    /// Writes the running episode's metrics of every env, `[N × metric_count]`.
    pub fn metrics(&self, out: &mut [Real]) -> Result<(), BatchError> {
        self.readout("metrics", self.spec().metric_names.len(), out, T::metrics)
    }

    fn readout(
        &self,
        buffer: &'static str,
        d: usize,
        out: &mut [Real],
        f: fn(&T, &T::Env, &mut [Real]),
    ) -> Result<(), BatchError> {
        Self::check(buffer, out.len(), self.num_envs() * d)?;
        for (slot, row) in self.slots.iter().zip(out.chunks_mut(d)) {
            f(&self.task, &slot.env, row);
        }
        Ok(())
    }

    /// Steps elapsed in each env's running episode.
    pub fn elapsed_steps(&self) -> impl Iterator<Item = u64> + '_ {
        self.slots.iter().map(|s| s.ep.elapsed)
    }

    /// The env `i`'s task state, for inspection (rendering, tests).
    pub fn env(&self, i: usize) -> &T::Env {
        &self.slots[i].env
    }
}

/// Owned buffers of the right sizes for a batch: a convenience for Rust users, tests and
/// benches (the Python package allocates numpy arrays instead).
#[derive(Clone, Debug, Default)]
pub struct OwnedBuffers {
    /// See [`StepBuffers::obs`].
    pub obs: Vec<f32>,
    /// See [`StepBuffers::rewards`].
    pub rewards: Vec<f32>,
    /// See [`StepBuffers::terminated`].
    pub terminated: Vec<bool>,
    /// See [`StepBuffers::truncated`].
    pub truncated: Vec<bool>,
    /// See [`StepBuffers::final_obs`].
    pub final_obs: Vec<f32>,
    /// See [`StepBuffers::end_reason`].
    pub end_reason: Vec<u8>,
    /// See [`StepBuffers::episode_return`].
    pub episode_return: Vec<f32>,
    /// See [`StepBuffers::episode_length`].
    pub episode_length: Vec<u32>,
    /// See [`StepBuffers::final_metrics`].
    pub final_metrics: Vec<Real>,
}

impl OwnedBuffers {
    /// Buffers sized for `batch`.
    pub fn for_batch<T: Task>(batch: &Batch<T>) -> Self {
        Self::new(batch.num_envs(), batch.spec())
    }

    /// Buffers sized for `n` envs of a task with this spec.
    pub fn new(n: usize, s: &TaskSpec) -> Self {
        OwnedBuffers {
            obs: vec![0.0; n * s.obs_dim()],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            final_obs: vec![0.0; n * s.obs_dim()],
            end_reason: vec![0; n],
            episode_return: vec![0.0; n],
            episode_length: vec![0; n],
            final_metrics: vec![0.0; n * s.metric_names.len()],
        }
    }

    /// Borrows every buffer except `obs` as [`StepBuffers`] writing observations into `obs`.
    pub fn view(&mut self) -> StepBuffers<'_> {
        StepBuffers {
            obs: &mut self.obs,
            rewards: &mut self.rewards,
            terminated: &mut self.terminated,
            truncated: &mut self.truncated,
            final_obs: &mut self.final_obs,
            end_reason: &mut self.end_reason,
            episode_return: &mut self.episode_return,
            episode_length: &mut self.episode_length,
            final_metrics: &mut self.final_metrics,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_beyond_the_limit_or_the_memory_are_refused() {
        let e = check_size(MAX_ENVS + 1, 100, None).unwrap_err();
        assert!(matches!(e, BatchError::Invalid(ref m) if m.contains("at most 16777216")), "{e}");
        let e = check_size(1_000_000, 456, Some(100_000_000)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "a batch of 1000000 envs of about 456 B each (with their buffers): needs about 456.0 MB of memory, \
             and 100.0 MB are available"
        );
        check_size(1_000_000, 456, Some(456_000_000)).unwrap();
        check_size(MAX_ENVS, 456, None).unwrap();
    }
}
