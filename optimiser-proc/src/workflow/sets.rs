//! Helper process sets: with `optimiser-proc run --jobs N`, the set of `--prefix P` and N − 1 more (prefixes
//! `P-2` … `P-N`, each a robot-proc and a cutter-proc of its own, started by the launcher), each driven by a
//! thread of its own. The workflow gives them co-simulations it may need next while the first set runs the one
//! it needs now: the line search of the compensation stage's ILC tries its steps α = 1, ½, ¼ at once
//! ([`super::Workflow::line_search`]) and uses their results in the order the single set would have run them,
//! dropping (and cancelling) the ones the sequence never reaches. So the stages, their co-simulations, logs and
//! files are the same whatever N (`tests/tests/sets.rs`); only the wall time differs.
//!
//! On a machine with fewer cores than the sets' processes, a line search speculates only after an earlier one
//! rejected its α = 1 ([`HelperSets::speculate`]).
//!
//! A helper runs each co-simulation from the initial state to its end (it holds no checkpoint of the first set:
//! a checkpoint restored reproduces the unbroken run bit for bit, so its result is the first set's). While
//! several sets run, their peers wait without spinning (`Control::shared`): on a machine with as many cores as
//! sets, two spinning peers of one set would take the core of the other's computing one.
//!
//! A helper's failure (a dead or stalled peer, a refusal in its handshake) is named with its set and prefix and
//! ends the workflow as the first set's would; dropping [`HelperSets`] cancels what they run and shuts their
//! peers down.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Instant;

use crossbeam_channel::{bounded, Receiver, RecvTimeoutError, Sender};
use ipc_types::{CosimError, Transport};
use trajectory::Trajectory;

use crate::cosim::Cosim;
use crate::record::{RunFiles, RunSink};

use super::runs::RunOutput;
use super::StageError;

/// A co-simulation for a helper: the trajectory, where its records go and how they are kept.
struct Request {
    traj: Trajectory,
    files: RunFiles,
    dt: f64,
    record_every: usize,
    spindle_speed: f64,
}

/// A helper's answer: the run, `None` when it was cancelled.
type Reply = Result<Option<RunOutput>, StageError>;

struct Helper {
    /// "2 (prefix P-2)".
    name: String,
    tx: Option<Sender<Request>>,
    rx: Receiver<Reply>,
    cancel: Arc<AtomicBool>,
    /// A request was sent and its reply not taken yet.
    busy: bool,
    thread: Option<JoinHandle<()>>,
}

/// The helper sets of a workflow (module doc).
pub struct HelperSets {
    sets: Vec<Helper>,
    /// Whether the last line search that could try several steps rejected its α = 1: the next one then runs its
    /// α = ½ (and ¼) beside it ([`HelperSets::speculate`]).
    pub(super) last_rejected_first: bool,
    /// Whether every line search speculates: `--speculate always`, or `auto` on a machine with a core for every
    /// process of the sets (two a set) beside the optimiser's.
    always: bool,
}

/// When a line search gives its next steps to the helper sets (`--speculate`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Speculate {
    /// Always on a machine with more cores than twice the sets, else only after a line search rejected its
    /// α = 1 ([`HelperSets::speculate`]).
    #[default]
    Auto,
    /// Every line search.
    Always,
}

/// How a helper thread joins its set: called in the thread (a transport's ports need not leave it).
pub type Connect<T> = Box<dyn FnOnce() -> Result<Cosim<T>, CosimError> + Send>;

/// A helper left idle this long tells its peers it is still there ([`Cosim::keep_alive`]): less than their
/// idle deadline (300 s).
const KEEP_ALIVE: std::time::Duration = std::time::Duration::from_secs(120);

/// How often an idle helper looks at its peers' liveness.
const LIVENESS_EVERY: std::time::Duration = std::time::Duration::from_secs(1);

/// Pieces of a helper's run, between which it looks for a cancellation.
const PIECES: usize = 100;
const MIN_PIECE: usize = 500;

impl HelperSets {
    /// Join the helper sets, one thread each: `sets` are their names (e.g. "2 (prefix P-2)") and how to
    /// connect. Returns once every one has answered its handshake, or the first failure named with its set.
    pub fn spawn<T: Transport + 'static>(
        sets: Vec<(String, Connect<T>)>,
        speculate: Speculate,
    ) -> Result<Self, StageError> {
        let mut helpers = Vec::new();
        let mut ready = Vec::new();
        for (name, connect) in sets {
            let (tx, requests) = bounded::<Request>(1);
            let (replies, rx) = bounded::<Reply>(1);
            let (up, is_up) = bounded::<Result<(), StageError>>(1);
            let cancel = Arc::new(AtomicBool::new(false));
            let flag = cancel.clone();
            let thread = std::thread::Builder::new()
                .name(format!("set-{name}"))
                .spawn(move || serve(connect, &up, &requests, &replies, &flag))
                .map_err(|e| StageError::Sets(format!("cannot start a helper thread: {e}")))?;
            ready.push(is_up);
            helpers.push(Helper {
                name,
                tx: Some(tx),
                rx,
                cancel,
                busy: false,
                thread: Some(thread),
            });
        }
        let n = helpers.len() + 1;
        let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
        let me = Self {
            sets: helpers,
            last_rejected_first: false,
            always: speculate == Speculate::Always || cores > 2 * n,
        };
        for (h, up) in ready.iter().enumerate() {
            let r = up.recv().unwrap_or_else(|_| {
                Err(StageError::Sets(
                    "the helper thread ended before its handshake".into(),
                ))
            });
            if let Err(e) = r {
                return Err(me.named(h, e));
            }
        }
        Ok(me)
    }

    /// Number of helper sets.
    pub fn len(&self) -> usize {
        self.sets.len()
    }

    /// How many helpers the next line search may give its next steps to. A speculative run costs nothing on a
    /// machine with a core for every process (always, then); on fewer cores the sets wait without spinning, about
    /// 1.5× slower a step (BENCHMARKS.md), so it pays only when it is used: then only after a line search of this
    /// workflow rejected its α = 1. Which runs go where changes only the wall time, never a result.
    pub fn speculate(&self) -> usize {
        if self.always || self.last_rejected_first {
            self.sets.len()
        } else {
            0
        }
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.sets.is_empty()
    }

    fn named(&self, h: usize, e: StageError) -> StageError {
        StageError::Set {
            set: self.sets[h].name.clone(),
            source: Box::new(e),
        }
    }

    /// Give helper `h` (idle) the co-simulation of `traj` into `files`.
    pub(super) fn submit(
        &mut self,
        h: usize,
        traj: &Trajectory,
        files: RunFiles,
        dt: f64,
        record_every: usize,
        spindle_speed: f64,
    ) -> Result<(), StageError> {
        let req = Request {
            traj: traj.clone(),
            files,
            dt,
            record_every,
            spindle_speed,
        };
        let set = &mut self.sets[h];
        set.cancel.store(false, Ordering::SeqCst);
        let sent = set.tx.as_ref().is_some_and(|tx| tx.send(req).is_ok());
        if !sent {
            return Err(self.stopped(h));
        }
        self.sets[h].busy = true;
        Ok(())
    }

    /// The run helper `h` was given, once it is done.
    pub(super) fn collect(&mut self, h: usize) -> Result<RunOutput, StageError> {
        match self.reply(h)? {
            Some(r) => Ok(r),
            None => Err(self.named(
                h,
                StageError::Sets("its run was cancelled and then asked for".into()),
            )),
        }
    }

    /// Cancel what helper `h` runs and wait for it (its run's files are removed).
    pub(super) fn cancel(&mut self, h: usize) -> Result<(), StageError> {
        if !self.sets[h].busy {
            return Ok(());
        }
        self.sets[h].cancel.store(true, Ordering::SeqCst);
        self.reply(h).map(|_| ())
    }

    fn reply(&mut self, h: usize) -> Result<Option<RunOutput>, StageError> {
        let got = self.sets[h].rx.recv();
        self.sets[h].busy = false;
        match got {
            Ok(Ok(r)) => Ok(r),
            Ok(Err(e)) => Err(self.named(h, e)),
            Err(_) => Err(self.stopped(h)),
        }
    }

    fn stopped(&self, h: usize) -> StageError {
        self.named(
            h,
            StageError::Sets("its thread has stopped after an earlier failure".into()),
        )
    }
}

impl Drop for HelperSets {
    fn drop(&mut self) {
        // Cancel what runs, then close the request channels: each thread shuts its peers down and ends.
        for h in &self.sets {
            h.cancel.store(true, Ordering::SeqCst);
        }
        for h in &mut self.sets {
            h.tx = None;
        }
        for h in &mut self.sets {
            if let Some(t) = h.thread.take() {
                let _ = t.join();
            }
        }
    }
}

/// A helper thread: connect, answer `up`, then run each request until the channel closes (then shut the peers
/// down) or a run fails (then tell the peers, unless they told first).
fn serve<T: Transport>(
    connect: Connect<T>,
    up: &Sender<Result<(), StageError>>,
    requests: &Receiver<Request>,
    replies: &Sender<Reply>,
    cancel: &AtomicBool,
) {
    let mut cosim = match connect() {
        Ok(c) => c,
        Err(e) => {
            let _ = up.send(Err(StageError::Cosim(e)));
            return;
        }
    };
    let _ = up.send(Ok(()));
    cosim.set_shared(true);
    let mut idle_failure = None;
    let mut idle = Instant::now();
    loop {
        let req = match requests.recv_timeout(LIVENESS_EVERY) {
            Ok(r) => r,
            Err(RecvTimeoutError::Timeout) => {
                // While idle: a peer that died is found within a second (and its partner told), and the peers
                // hear from the optimiser before their idle deadline.
                if idle_failure.is_none() {
                    idle_failure = idle_check(&mut cosim, &mut idle);
                    if let Some(e) = &idle_failure {
                        if !matches!(e, CosimError::PeerAborted { .. }) {
                            cosim
                                .endpoint()
                                .send_abort(e.exit_code(), &format!("optimiser: {e}"));
                        }
                    }
                }
                continue;
            }
            Err(RecvTimeoutError::Disconnected) => break,
        };
        idle = Instant::now();
        let r = match idle_failure.take() {
            Some(e) => Err(StageError::Cosim(e)),
            None => run(&mut cosim, req, cancel),
        };
        let failed = match &r {
            Err(e) => Some((
                e.exit_code(),
                e.to_string(),
                matches!(e, StageError::Cosim(CosimError::PeerAborted { .. })),
            )),
            Ok(_) => None,
        };
        let _ = replies.send(r);
        if let Some((code, reason, aborted)) = failed {
            if !aborted {
                cosim
                    .endpoint()
                    .send_abort(code, &format!("optimiser: {reason}"));
            }
            return;
        }
    }
    let _ = cosim.shutdown();
}

/// Between runs: the peers' liveness, and a keep-alive every [`KEEP_ALIVE`] since `idle`.
fn idle_check<T: Transport>(cosim: &mut Cosim<T>, idle: &mut Instant) -> Option<CosimError> {
    for peer in [ipc_types::Role::Robot, ipc_types::Role::Cutter] {
        let l = cosim.endpoint().peer_liveness(peer);
        if l != ipc_types::PeerLiveness::Alive {
            return Some(CosimError::PeerDied {
                peer,
                what: "its next run",
                step: None,
                liveness: ipc_types::liveness_txt(l),
            });
        }
    }
    if idle.elapsed() >= KEEP_ALIVE {
        *idle = Instant::now();
        return cosim.keep_alive().err();
    }
    None
}

/// One whole co-simulation of `req.traj` from the initial state, in pieces between which a cancellation is
/// seen (consecutive RunStarts continuing the state: the unbroken run, bit for bit).
fn run<T: Transport>(
    cosim: &mut Cosim<T>,
    req: Request,
    cancel: &AtomicBool,
) -> Result<Option<RunOutput>, StageError> {
    let mut setpoints = crate::plan::stream(&req.traj, req.dt)?;
    let steps = setpoints.len();
    let io = |(path, e): (PathBuf, std::io::Error)| super::io_err(&path, e);
    let mut sink =
        RunSink::create(req.files, steps, req.record_every, req.spindle_speed).map_err(io)?;
    let piece = (steps / PIECES).max(MIN_PIECE);
    let ahead: super::runs::Ahead =
        std::cell::RefCell::new(std::collections::VecDeque::with_capacity(512));
    let t0 = Instant::now();
    let mut at = 0;
    while at < steps {
        if cancel.load(Ordering::SeqCst) {
            return Ok(None);
        }
        let end = (at + piece).min(steps);
        super::runs::run_piece(cosim, at, end, req.dt, &mut setpoints, &ahead, &mut sink)?;
        at = end;
    }
    let wall_s = t0.elapsed().as_secs_f64();
    let (samples, files) = sink.finish().map_err(io)?;
    Ok(Some(RunOutput {
        samples,
        files,
        steps,
        wall_s,
        steps_run: steps,
        stopped: None,
        joined: None,
    }))
}

impl<T: Transport> super::Workflow<'_, T> {
    /// Give helper `h` the co-simulation of `traj` (a whole run: [`HelperSets`]).
    pub(super) fn submit(&mut self, h: usize, traj: &Trajectory) -> Result<(), StageError> {
        let files = RunFiles::new(&self.out.join(super::SCRATCH), self.next_run);
        self.next_run += 1;
        let (dt, every, speed) = (
            self.job.dt(),
            self.params.record_every,
            self.job.spindle_speed(),
        );
        match &mut self.helpers {
            Some(s) => s.submit(h, traj, files, dt, every, speed),
            None => Err(StageError::Sets(format!("no helper set {h}"))),
        }
    }

    /// The run helper `h` was given.
    pub(super) fn collect(&mut self, h: usize) -> Result<RunOutput, StageError> {
        match &mut self.helpers {
            Some(s) => s.collect(h),
            None => Err(StageError::Sets(format!("no helper set {h}"))),
        }
    }

    /// Cancel the run of helper `h`.
    pub(super) fn cancel(&mut self, h: usize) -> Result<(), StageError> {
        match &mut self.helpers {
            Some(s) => s.cancel(h),
            None => Ok(()),
        }
    }
}
