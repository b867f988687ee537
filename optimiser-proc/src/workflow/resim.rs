//! Local re-simulation from checkpoints (the contract's `Control::Save` / `Restore`, [`crate::cosim`]): a run
//! whose setpoints equal those of a reference run up to step k₀ has, up to k₀, the reference's state and
//! records — the co-simulation is deterministic. So it is started from the reference's last checkpoint at or
//! before k₀ (restored in both peers) and its records before that step are copied from the reference's: the
//! result is bit for bit that of a run from the initial state (`tests/tests/resimulation.rs`), at the cost of
//! the steps after the checkpoint only.
//!
//! The feedrate stage's evaluations change the trajectory only from a little before the first troubled area
//! (its level's blend, the re-compensated nodes), so the stage saves checkpoints on the compensated trajectory
//! just before each troubled area ([`Workflow::set_reference`]) and every evaluation starts at the last one
//! before its first changed setpoint; the initial run saves one before the first node a compensation may move.
//! A set whose peers do not declare checkpoints runs every co-simulation from the initial state.
//!
//! # Rejoining the reference
//! After its last changed setpoint a run's setpoints are the reference's again, shifted in time by the
//! difference of their durations (a feedrate level; none for a path change) ([`Join`]). Once its error has
//! stayed within a tolerance of the reference's at the same abscissa over [`REJOIN_WINDOW`], the run is stopped
//! and the reference's remaining records are spliced in, shifted ([`crate::record::RunSink::splice`]):
//! - where nothing is measured any more — neither run cuts from there and every station of Eq. 7 is passed —
//!   within [`AIR_TOLERANCE`]: the metrics are the whole run's exactly, only the air records after the splice
//!   differ, by at most that;
//! - before a later cut, within [`REJOIN_TOLERANCE`], only without a time shift (the cutter's spindle angle is
//!   Ω·t: a shifted reference meets the stock with its teeth at other angles), and only when the reference
//!   does not cut again within the tool's reach of the re-simulated part ([`Join::cuts_again`]: the stock
//!   there may differ).
//!
//! `tests/tests/splice.rs` compares spliced runs with full re-runs. The ILC's compensation runs are not
//! spliced: its identification uses the whole of every run's signals (a stopped ILC trial is completed when
//! they are needed, [`super::runs`]).

use std::path::PathBuf;
use std::sync::Arc;

use ipc_types::Transport;
use nalgebra::Vector3;
use trajectory::Trajectory;

use crate::metrics::ErrorSample;

use super::{io_err, Simulated, StageError, Workflow};

/// How far before the first node a later run may move the checkpoint is taken (m of s): before the spline
/// segments that node shapes, and before the blend of a feedrate overlay held outside a short troubled area.
pub const LEAD: f64 = 5e-3;

/// A run to re-simulate from: its trajectory, its samples and files, and the steps at which both peers hold
/// a checkpoint of its state (id = index + 1).
#[derive(Debug, Clone)]
pub struct Reference {
    /// The reference run.
    pub sim: Simulated,
    /// Steps (ascending) before which a checkpoint was saved: checkpoint `i + 1` holds the state that starts
    /// step `steps[i]`.
    pub steps: Vec<usize>,
    /// A checkpoint saved by a later run on its way (id [`LAZY_ID`]): the state that starts this step, where
    /// that run's first setpoint differed from the reference's — the reference's own state there, its
    /// setpoints being the same up to it. Later runs that differ no earlier start there; the next such save
    /// replaces it.
    pub lazy: Option<usize>,
    /// The reference run's number of steps: `sim.samples` may hold only its first ones ([`Self::trim`]).
    pub total: usize,
}

impl Reference {
    /// Keep only the samples a restart copies, those before its last checkpoint (the lazy one included,
    /// [`Self::extend`] when it moves on), for a stage whose runs never splice: the reference's whole samples
    /// are then freed with its run. A trimmed reference is never joined ([`Workflow::join_point`]).
    pub fn trim(&mut self) {
        let keep = self
            .steps
            .iter()
            .copied()
            .chain(self.lazy)
            .max()
            .unwrap_or(0);
        if keep < self.sim.samples.len() {
            self.sim.samples = Arc::new(self.sim.samples[..keep].to_vec());
        }
    }

    /// Whether it holds its whole samples (not [`Self::trim`]med).
    pub fn whole(&self) -> bool {
        self.sim.samples.len() == self.total
    }

    /// The lazy checkpoint moved to the end of `prefix`, the samples of a run that began as this reference up
    /// to there — the reference's own, bit for bit: same setpoints from the same state. A trimmed reference
    /// keeps them, so that a restart there can copy them.
    pub fn extend(&mut self, prefix: &[ErrorSample]) {
        self.lazy = Some(prefix.len());
        if self.sim.samples.len() < prefix.len() {
            self.sim.samples = Arc::new(prefix.to_vec());
        }
    }
}

/// The first step whose setpoint differs between the two trajectories at `dt` (`None`: the same setpoints and
/// the same number of them).
pub fn first_difference(
    a: &Trajectory,
    b: &Trajectory,
    dt: f64,
) -> Result<Option<usize>, StageError> {
    let (sa, sb) = (crate::plan::stream(a, dt)?, crate::plan::stream(b, dt)?);
    let (na, nb) = (sa.len(), sb.len());
    let k = sa.zip(sb).position(|((x, _), (y, _))| x != y);
    Ok(k.or((na != nb).then_some(na.min(nb))))
}

impl<T: Transport> Workflow<'_, T> {
    /// Make `sim` the reference of the next co-simulations: run its trajectory from the initial state up to the
    /// last of `steps`, saving a checkpoint before each (steps outside 1..N−1 are left out). Without peers that
    /// keep checkpoints, there is no reference and every run starts from the initial state.
    pub fn set_reference(&mut self, sim: &Simulated, steps: &[usize]) -> Result<(), StageError> {
        self.reference = None;
        let n = sim.samples.len();
        let mut at: Vec<usize> = steps
            .iter()
            .copied()
            .filter(|k| *k > 0 && *k + 1 < n)
            .collect();
        at.sort_unstable();
        at.dedup();
        if at.is_empty() || !self.params.checkpoints || !self.cosim.checkpoints() {
            return Ok(());
        }
        let dt = self.job.dt();
        let mut setpoints = crate::plan::stream(&sim.trajectory, dt)?.map(|(sp, _)| sp);
        let mut from = 0;
        for (i, k) in at.iter().enumerate() {
            let part = setpoints.by_ref().take(k - from);
            self.cosim.run_from(
                from as u64,
                from == 0,
                (k - from) as u64,
                dt,
                part,
                |_, _, _| {},
            )?;
            self.cosim.save(i as u64 + 1)?;
            from = *k;
        }
        tracing::debug!("reference run: checkpoints before steps {at:?}");
        self.summary.other_steps += from;
        self.reference = Some(Reference {
            sim: sim.clone(),
            steps: at,
            lazy: None,
            total: n,
        });
        Ok(())
    }

    /// Where a run of `traj` becomes its reference's again ([`Join`]); `None` without a reference or when its
    /// last setpoint already differs.
    pub fn join_point(&self, traj: &Trajectory) -> Result<Option<Join>, StageError> {
        let Some(r) = self.reference.as_ref().filter(|r| r.whole()) else {
            return Ok(None);
        };
        let rt = &r.sim.trajectory;
        let shift = traj.duration() - rt.duration();
        // (Durations that differ by rounding only: no shift.)
        let shift = if shift.abs() <= 1e-12 { 0.0 } else { shift };
        let dt = self.job.dt();
        let mut last_diff = None;
        let mut n_steps = 0;
        for (n, x) in trajectory::setpoints(&traj.path, &traj.profile, dt)?.enumerate() {
            n_steps = n + 1;
            let t = x.t - shift;
            let same = t >= 0.0 && {
                let y = rt.setpoint_at(t);
                (x.s - y.s).abs() <= SAME
                    && (x.pose.translation.vector - y.pose.translation.vector).norm() <= SAME
                    && (x.linear_velocity - y.linear_velocity).norm() <= SAME
                    && x.pose.rotation.angle_to(&y.pose.rotation) <= SAME
            };
            if !same {
                last_diff = Some(n);
            }
        }
        let from = last_diff.map_or(0, |k| k + 1);
        Ok((from < n_steps).then(|| Join {
            reference: r.clone(),
            shift,
            from,
            last_cut: r.sim.samples.iter().rposition(|x| x.in_cut),
        }))
    }

    /// Where a run of `traj` may start instead of step 0: the last checkpoint of the reference at or before
    /// the first setpoint that differs from the reference's — its step, its id, the reference, and that first
    /// differing step (the reference's length when none differs).
    pub fn resume_point(
        &self,
        traj: &Trajectory,
    ) -> Result<Option<(usize, u64, Reference, usize)>, StageError> {
        let Some(r) = &self.reference else {
            return Ok(None);
        };
        let k0 = first_difference(&r.sim.trajectory, traj, self.job.dt())?.unwrap_or(r.total);
        let saved = r.steps.iter().enumerate().map(|(i, k)| (*k, i as u64 + 1));
        Ok(saved
            .chain(r.lazy.map(|k| (k, LAZY_ID)))
            // (A trimmed reference offers the checkpoints whose samples before it holds: all of them.)
            .filter(|(k, _)| *k <= k0 && *k <= r.sim.samples.len())
            .max_by_key(|(k, _)| *k)
            .map(|(k, id)| (k, id, r.clone(), k0)))
    }
}

/// The checkpoint id of [`Reference::lazy`] (the ids of [`Reference::steps`] count from 1).
pub const LAZY_ID: u64 = u64::MAX;

/// The rejoin tolerance (m) where a cut remains after the splice: a run has rejoined its reference when its
/// error stays this close to the reference's over [`REJOIN_WINDOW`], and the reference does not cut again near
/// the part the run re-simulated ([`Join::cuts_again`]). Only a run without a time shift (a path change, no
/// feedrate level) is spliced before a later cut: the cutter's spindle angle is Ω·t, so a shifted reference
/// meets the stock with its teeth at other angles (a few µm of difference at the tooth frequency).
pub const REJOIN_TOLERANCE: f64 = 1e-7;

/// The rejoin tolerance (m) where nothing is measured after the splice (neither run cuts from there on and
/// every station of Eq. 7 is passed): the metrics are those of the whole run exactly, only the records of the
/// air moves after the splice may differ, by at most this.
pub const AIR_TOLERANCE: f64 = 5e-6;

/// The window (s) over which a rejoined run stays within [`REJOIN_TOLERANCE`]: two periods of a 6.6 Hz mode
/// (the soft robot model's lowest), so that a residual vibration of the robot shows in it.
pub const REJOIN_WINDOW: f64 = 0.3;

/// Where a run's setpoints become its reference's again, shifted in time (a feedrate level changes the time at
/// which every later abscissa is reached; a node displacement nothing): from step `from` on, the run's setpoint
/// at t is the reference's at t − `shift`.
#[derive(Debug, Clone)]
pub struct Join {
    /// The reference.
    pub reference: Reference,
    /// Time shift (s): the run's duration less the reference's.
    pub shift: f64,
    /// First step of the run from which every setpoint is the reference's, shifted.
    pub from: usize,
    /// The reference's last in-cut step.
    pub last_cut: Option<usize>,
}

/// Setpoints closer than this (m, m/s, rad) are the same (the shifted reference is sampled at other times than
/// the run's grid, so equal setpoints differ by rounding).
const SAME: f64 = 1e-9;

/// The error of a reference's samples (on their own time grid) at time `t`, linearly interpolated.
fn error_at(samples: &[ErrorSample], t: f64) -> Vector3<f64> {
    let j = samples.partition_point(|r| r.t <= t);
    match j {
        0 => samples[0].error,
        j if j >= samples.len() => samples[samples.len() - 1].error,
        j => {
            let (a, b) = (&samples[j - 1], &samples[j]);
            let w = (t - a.t) / (b.t - a.t);
            a.error + (b.error - a.error) * w
        }
    }
}

impl Join {
    /// Whether `recent` (the run's last samples, [`REJOIN_WINDOW`] of them, all from step `from` on) stay within
    /// `tolerance` (m) of the reference's error at the same abscissa.
    pub fn rejoined(&self, recent: &[ErrorSample], tolerance: f64) -> bool {
        let r = &self.reference.sim.samples;
        recent
            .iter()
            .all(|x| (x.error - error_at(r, x.t - self.shift)).norm() <= tolerance)
    }

    /// The first step of the reference to splice after a run whose last sample is at `t` (s).
    pub fn splice_from(&self, t: f64) -> usize {
        self.reference
            .sim
            .samples
            .partition_point(|r| r.t + self.shift <= t)
    }

    /// Whether the rest of the reference, from step `j0`, cuts where the run left a different stock: any of its
    /// in-cut tool tips closer to the box of the run's nominal tool tips over `changed` (its re-simulated
    /// samples) than `radius` twice across its tool axis and `length` along it (m, the largest tool radius and
    /// flute length), 1 mm of margin on each. A conservative test: the stock the re-simulated part left may
    /// differ anywhere its tool went, and a later cut through it would see that. Gives the last such step of
    /// the reference.
    pub fn cuts_again(
        &self,
        changed: &[ErrorSample],
        j0: usize,
        radius: f64,
        length: f64,
    ) -> Option<usize> {
        let traj = &self.reference.sim.trajectory;
        let (mut lo, mut hi) = (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        );
        for x in changed.iter().step_by(4).chain(changed.last()) {
            let p = traj.nominal_position_at(x.s);
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
        let r = &self.reference.sim.samples;
        let j0 = j0.min(r.len());
        r[j0..]
            .iter()
            .rposition(|x| {
                x.in_cut && {
                    let p = traj.nominal_position_at(x.s);
                    let d = p - p.sup(&lo).inf(&hi);
                    let axis = traj.path.orientation(x.s) * Vector3::z();
                    let along = d.dot(&axis);
                    let across = (d - axis * along).norm();
                    across < 2.0 * radius + 1e-3 && along.abs() < length + 1e-3
                }
            })
            .map(|k| j0 + k)
    }
}

/// The error of copying a reference's files.
pub(super) fn copy_err((path, e): (PathBuf, std::io::Error)) -> StageError {
    io_err(&path, e)
}
