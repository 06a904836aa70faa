//! Closed-loop episodes inside the batch: the paper controller's gains per env, state feedback,
//! and [`Batch::evaluate`], which runs whole episodes without leaving Rust.

use super::*;
use crate::tasks::Evaluation;
use crate::tasks::controllers::Baseline;

impl<T: Task> Batch<T> {
    /// Writes every env's paper-controller gains, `[N × k]` in the order of
    /// [`TaskSpec::controller`].
    pub fn gains(&self, out: &mut [Real]) -> Result<(), BatchError> {
        self.readout("gains", self.spec().controller.dim(), out, T::gains)
    }

    /// Sets every env's paper-controller gains from `gains` (`[N × k]`), each checked against
    /// its range first: on an error none is set. They stay across resets.
    pub fn set_gains(&mut self, gains: &[Real]) -> Result<(), BatchError> {
        let c = &self.task.spec().controller;
        let k = c.dim();
        Self::check("gains", gains.len(), self.num_envs() * k)?;
        for (i, row) in gains.chunks(k.max(1)).enumerate() {
            c.check(i, row).map_err(BatchError::Controller)?;
        }
        if k > 0 {
            for (slot, row) in self.slots.iter_mut().zip(gains.chunks(k)) {
                self.task.set_gains(&mut slot.env, row);
            }
        }
        Ok(())
    }

    /// Writes `policy`'s action for every env (`[N × action_dim]`) from its state now, in
    /// parallel: [`Batch::baseline_actions`] with [`Baseline`], state feedback with
    /// [`StateFeedback`](crate::tasks::controllers::StateFeedback).
    pub fn policy_actions<P: Policy<T>>(&self, policy: &P, out: &mut [f32]) -> Result<(), BatchError> {
        let ad = self.spec().action_dim();
        Self::check("actions", out.len(), self.num_envs() * ad)?;
        let (task, slots) = (&self.task, &self.slots);
        let chunk = |first: usize, (s, o): (&[Slot<T::Env>], &mut [f32])| {
            for (k, (slot, row)) in s.iter().zip(o.chunks_mut(ad)).enumerate() {
                policy.act(task, &slot.env, first + k, row);
            }
        };
        match &self.pool {
            Some(pool) => pool.run_split(
                (&slots[..], out),
                slots.len(),
                |(s, o), k| {
                    let ((s0, s1), (o0, o1)) = (s.split_at(k), o.split_at_mut(k * ad));
                    ((s0, o0), (s1, o1))
                },
                chunk,
            ),
            None => chunk(0, (slots, out)),
        }
        Ok(())
    }

    /// Runs `episodes` whole episodes in every env under `policy`, in closed loop inside the
    /// batch (no caller code per step): every env is reset with `seed` first (env `i` on
    /// stream `i`, as [`Batch::reset`]; with `scenarios = Some(m)` on stream `i mod m`, so that
    /// envs `i`, `i + m`, `i + 2m`... draw the same parameters and starts: candidates of a
    /// gain search compared on common scenarios), then stepped, the policy computing each env's action
    /// from its state just before its step, until each has finished `episodes` episodes; an
    /// env that has stops stepping. Returns each episode's return, length, end reason and
    /// metrics, env by env in the order they ended.
    ///
    /// Each env's episodes are exactly those of stepping the batch with
    /// [`Batch::policy_actions`] of the same policy after `reset(Some(seed))`, whatever the
    /// autoreset mode and thread count. Afterwards every env's episode has ended: the next
    /// step starts new ones (under `disabled`, call a reset first).
    pub fn evaluate<P: Policy<T>>(
        &mut self,
        policy: &P,
        episodes: usize,
        seed: u64,
        scenarios: Option<usize>,
    ) -> Result<Evaluation, BatchError> {
        let n = self.num_envs();
        let spec = self.task.spec();
        let (od, ad, md) = (spec.obs_dim(), spec.action_dim(), spec.metric_names.len());
        if episodes == 0 {
            return Err(BatchError::Controller("evaluate: episodes must be at least 1".into()));
        }
        if scenarios == Some(0) {
            return Err(BatchError::Controller("evaluate: scenarios must be at least 1".into()));
        }
        let records = n.checked_mul(episodes).filter(|r| r.checked_mul(md.max(1) * 8 + 16).is_some());
        let Some(records) = records else {
            return Err(BatchError::Controller(format!("evaluate: {n} envs x {episodes} episodes is too many")));
        };
        // The results and the buffers are allocated once; refused, not aborted, when they would
        // not fit in memory (a client's typo in `episodes` must not take a server down).
        let per_record = (4 + 4 + 1 + 8 * md) as u64;
        let needed = (records as u64).saturating_mul(per_record);
        if let Some(available) = crate::batch::memory::available_memory()
            && needed > available / 2
        {
            return Err(BatchError::OutOfMemory {
                what: format!("evaluate: the results of {n} envs x {episodes} episodes"),
                needed,
                available,
            });
        }
        let mut out = Evaluation { episodes, env_steps: 0, ..Default::default() };
        let oom = |_| BatchError::OutOfMemory {
            what: format!("evaluate: the results of {n} envs x {episodes} episodes"),
            needed,
            available: crate::batch::memory::available_memory().unwrap_or(0),
        };
        out.returns.try_reserve_exact(records).map_err(oom)?;
        out.lengths.try_reserve_exact(records).map_err(oom)?;
        out.end_reasons.try_reserve_exact(records).map_err(oom)?;
        out.metrics.try_reserve_exact(records * md).map_err(oom)?;
        out.returns.resize(records, 0.0);
        out.lengths.resize(records, 0);
        out.end_reasons.resize(records, 0);
        out.metrics.resize(records * md, 0.0);
        let mut bufs = OwnedBuffers::new(n, spec);
        let mut actions = vec![0.0f32; n * ad];
        let mut active: Vec<u32> = (0..n as u32).collect();
        let mut done = vec![0usize; n];
        match scenarios {
            None => self.reset(Some(seed), &mut bufs.obs)?,
            Some(m) => {
                for (i, slot) in self.slots.iter_mut().enumerate() {
                    *slot.rng = env_rng(seed, i % m);
                }
                self.reset(None, &mut bufs.obs)?
            }
        }
        let ctx = StepContext::new(&self.task, AutoresetMode::SameStep);
        let base = SlotsPtr(self.slots.as_mut_ptr());
        while !active.is_empty() {
            let k = active.len();
            let ids = &active[..];
            let rows = view_rows(&mut bufs, k, od, md);
            let acts = &mut actions[..k * ad];
            let step = |ids: &[u32], a: &mut [f32], r: OutRows<'_>| {
                let acts = a.chunks_exact_mut(ad).zip(ids).map(|(row, &id)| Computed { row, policy, id: id as usize });
                // SAFETY: `active` holds distinct ids below N, and the parts split it.
                ctx.step_chunk(unsafe { base.pick(ids) }, acts, r)
            };
            match &self.pool {
                Some(pool) if k >= 2 * MIN_ENVS_PER_THREAD => pool.run_split(
                    (ids, acts, rows),
                    k,
                    |(ids, a, r), j| {
                        let (i0, i1) = ids.split_at(j);
                        let (a0, a1) = a.split_at_mut(j * ad);
                        let (r0, r1) = split_rows(r, j, od, md);
                        ((i0, a0, r0), (i1, a1, r1))
                    },
                    |_, (ids, a, r)| step(ids, a, r),
                ),
                _ => step(ids, acts, rows),
            }
            out.env_steps += k as u64;
            let mut finished_any = false;
            for (j, &id) in active.iter().enumerate() {
                if !(bufs.terminated[j] || bufs.truncated[j]) {
                    continue;
                }
                let id = id as usize;
                let at = id * episodes + done[id];
                out.returns[at] = bufs.episode_return[j];
                out.lengths[at] = bufs.episode_length[j];
                out.end_reasons[at] = bufs.end_reason[j];
                out.metrics[at * md..(at + 1) * md].copy_from_slice(&bufs.final_metrics[j * md..(j + 1) * md]);
                done[id] += 1;
                finished_any |= done[id] == episodes;
            }
            if finished_any {
                active.retain(|&id| done[id as usize] < episodes);
            }
        }
        for slot in &mut self.slots {
            slot.ep.finished = true;
        }
        Ok(out)
    }

    /// [`Batch::evaluate`] of the paper controller with gains `gains` (`[N × k]`, checked as
    /// [`Batch::set_gains`]); the envs' own gains are restored afterwards.
    pub fn evaluate_gains(
        &mut self,
        gains: &[Real],
        episodes: usize,
        seed: u64,
        scenarios: Option<usize>,
    ) -> Result<Evaluation, BatchError> {
        let k = self.spec().controller.dim();
        let mut saved = vec![0.0; self.num_envs() * k];
        self.gains(&mut saved)?;
        self.set_gains(gains)?;
        let result = self.evaluate(&Baseline, episodes, seed, scenarios);
        self.set_gains(&saved).expect("the envs' own gains are in range");
        result
    }
}

/// The first `k` rows of every output buffer.
fn view_rows(b: &mut OwnedBuffers, k: usize, od: usize, md: usize) -> OutRows<'_> {
    (
        &mut b.obs[..k * od],
        &mut b.rewards[..k],
        &mut b.terminated[..k],
        &mut b.truncated[..k],
        &mut b.final_obs[..k * od],
        &mut b.end_reason[..k],
        &mut b.episode_return[..k],
        &mut b.episode_length[..k],
        &mut b.final_metrics[..k * md],
    )
}
