//! One process's view of the co-simulation: typed, validated, deadline-bounded receives over any
//! [`Transport`].
//!
//! Waiting = poll, spin for [`WaitConfig::spin`], then block on the transport's wake event in slices of
//! [`WaitConfig::slice`] until [`WaitConfig::deadline`]; between slices the peer's liveness and the interrupt
//! flag are checked. A receive never spins forever and never blocks forever.
//!
//! Every received message is validated: schema version, sender role, run id, step index, finiteness. A
//! violation is a [`CosimError::Protocol`] naming the peer and the step.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::messages::*;
use crate::names::{Channel, Role};
use crate::transport::{Message, PeerLiveness, Transport, TransportError};

/// Exit codes shared by the binaries.
pub mod exit_code {
    /// Success.
    pub const OK: i32 = 0;
    /// The run failed (physics, peer failure, protocol error).
    pub const RUN_FAILED: i32 = 1;
    /// Bad input (job file, CLI, model file).
    pub const BAD_INPUT: i32 = 2;
    /// Interrupted (SIGINT / SIGTERM, here or in a peer).
    pub const INTERRUPTED: i32 = 130;
}

/// The optimiser is woken by the cutter every this many steps (at most half the setpoint window, so that the
/// robot does not run out of setpoints while the optimiser is being scheduled).
pub const OPTIMISER_WAKE_STRIDE: u64 = 64;

/// While spinning for one message kind, every this many rounds poll every channel (aborts first) instead of
/// the expected one only.
const FULL_POLL_EVERY: u32 = 64;

/// While spinning, read the clock every this many rounds.
const CLOCK_EVERY: u32 = 8;

/// Timing of receives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaitConfig {
    /// Busy-poll time before blocking (default 100 µs: longer than a step of the dexel cutter or the flexible
    /// robot, so that the lock-step partner does not block at every step).
    pub spin: Duration,
    /// Longest blocking slice between liveness / interrupt checks (default 100 ms).
    pub slice: Duration,
    /// Deadline for a message during a run (default 5 s).
    pub deadline: Duration,
    /// Deadline for the handshake, while peers start (default 30 s).
    pub startup_deadline: Duration,
    /// Deadline for the next command between runs (default 300 s); a dead optimiser is detected at once.
    pub idle_deadline: Duration,
}

impl Default for WaitConfig {
    fn default() -> Self {
        Self {
            spin: Duration::from_micros(100),
            slice: Duration::from_millis(100),
            deadline: Duration::from_secs(5),
            startup_deadline: Duration::from_secs(30),
            idle_deadline: Duration::from_secs(300),
        }
    }
}

/// Failures of a co-simulation process, each naming the peer involved.
#[derive(Debug, thiserror::Error)]
pub enum CosimError {
    /// A peer did not send the expected message in time.
    #[error("{peer} did not send {what}{} within {waited_s:.1} s (its node is {liveness})", step_txt(*step))]
    PeerTimeout {
        peer: Role,
        what: &'static str,
        step: Option<u64>,
        waited_s: f64,
        liveness: &'static str,
    },
    /// A peer process died or exited while we waited for it.
    #[error("{peer} died ({liveness}) while we waited for {what}{}", step_txt(*step))]
    PeerDied {
        peer: Role,
        what: &'static str,
        step: Option<u64>,
        liveness: &'static str,
    },
    /// A peer announced that it gave up.
    #[error("{peer} aborted (exit code {exit_code}): {reason}")]
    PeerAborted {
        peer: Role,
        exit_code: u32,
        reason: String,
    },
    /// A peer refused the job in the handshake: one of the checks it owns failed (exit code 2).
    #[error("{} refused the job: {reason}", peer.process_name())]
    PeerRejected { peer: Role, reason: String },
    /// A message broke the contract.
    #[error("protocol error from {peer} at step {step}: {reason}")]
    Protocol {
        peer: Role,
        step: u64,
        reason: String,
    },
    /// This process was interrupted (SIGINT / SIGTERM).
    #[error("interrupted")]
    Interrupted,
    /// The transport failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
}

fn step_txt(step: Option<u64>) -> String {
    step.map(|s| format!(" for step {s}")).unwrap_or_default()
}

/// How a peer's liveness reads in an error message.
pub fn liveness_txt(l: PeerLiveness) -> &'static str {
    match l {
        PeerLiveness::Alive => "alive",
        PeerLiveness::Dead => "dead: process gone without cleanup",
        PeerLiveness::Absent => "absent: process exited or never started",
    }
}

impl CosimError {
    /// The exit code a process should use after this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            CosimError::Interrupted => exit_code::INTERRUPTED,
            CosimError::PeerAborted { exit_code: 130, .. } => exit_code::INTERRUPTED,
            // A peer that found bad input: the whole set exits as it does.
            CosimError::PeerAborted { exit_code: 2, .. } | CosimError::PeerRejected { .. } => {
                exit_code::BAD_INPUT
            }
            _ => exit_code::RUN_FAILED,
        }
    }
}

/// Which deadline a receive uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Handshake: peers may not exist yet.
    Startup,
    /// During a run.
    Run,
    /// Between runs, waiting for the next command.
    Idle,
}

/// A typed, validating endpoint over a transport.
pub struct Endpoint<T: Transport> {
    transport: T,
    /// Receive timing.
    pub wait: WaitConfig,
    interrupt: Option<Arc<AtomicBool>>,
    run_id: u64,
    setpoints: VecDeque<Setpoint>,
    tcp: VecDeque<TcpState>,
    force: VecDeque<MillingForce>,
    control: VecDeque<Control>,
    status: VecDeque<Status>,
}

impl<T: Transport> Endpoint<T> {
    /// Wrap a transport.
    pub fn new(transport: T, wait: WaitConfig) -> Self {
        Self {
            transport,
            wait,
            interrupt: None,
            run_id: 0,
            setpoints: VecDeque::with_capacity(512),
            tcp: VecDeque::with_capacity(512),
            force: VecDeque::with_capacity(512),
            control: VecDeque::with_capacity(16),
            status: VecDeque::with_capacity(16),
        }
    }

    /// Watch this flag (set by a signal handler): receives fail with [`CosimError::Interrupted`] once it is set.
    pub fn with_interrupt(mut self, flag: Arc<AtomicBool>) -> Self {
        self.interrupt = Some(flag);
        self
    }

    /// This endpoint's role.
    pub fn role(&self) -> Role {
        self.transport.role()
    }

    /// Current run id (set by [`Self::begin_run`]).
    pub fn run_id(&self) -> u64 {
        self.run_id
    }

    /// Enter run `run_id`: data messages of older runs still queued are dropped.
    pub fn begin_run(&mut self, run_id: u64) {
        self.run_id = run_id;
        self.setpoints.retain(|m| m.header.run_id >= run_id);
        self.tcp.retain(|m| m.header.run_id >= run_id);
        self.force.retain(|m| m.header.run_id >= run_id);
    }

    /// A header for a message of this endpoint in the current run.
    pub fn header(&self, step: u64, time: f64) -> Header {
        Header::new(self.role(), self.run_id, step, time)
    }

    /// Publish a message and wake every receiver of its channel.
    pub fn send(&mut self, msg: &Message) -> Result<(), CosimError> {
        self.transport.send(msg)?;
        let me = self.role();
        for r in msg.channel().subscribers().iter().filter(|r| **r != me) {
            self.transport.wake(*r)?;
        }
        Ok(())
    }

    /// Publish a message and wake only `wake` (the others find it when they next poll or are woken).
    pub fn send_waking(&mut self, msg: &Message, wake: &[Role]) -> Result<(), CosimError> {
        self.transport.send(msg)?;
        for r in wake {
            self.transport.wake(*r)?;
        }
        Ok(())
    }

    /// Publish a step's data message (TcpState, MillingForce) from the critical path: wake the critical peer
    /// always; wake the optimiser (which only needs to keep its setpoint window full) with the message that
    /// closes a step, the milling force, every [`OPTIMISER_WAKE_STRIDE`] steps and at the last step: it then
    /// finds both messages of every step up to that one.
    pub fn send_step(
        &mut self,
        msg: &Message,
        critical_peer: Role,
        step: u64,
        last: bool,
    ) -> Result<(), CosimError> {
        self.transport.send(msg)?;
        self.transport.wake(critical_peer)?;
        if matches!(msg, Message::Force(_)) && (last || step.is_multiple_of(OPTIMISER_WAKE_STRIDE))
        {
            self.transport.wake(Role::Optimiser)?;
        }
        Ok(())
    }

    /// Wake a peer explicitly (after a burst of [`Self::send_waking`] with no one to wake).
    pub fn wake(&mut self, peer: Role) -> Result<(), CosimError> {
        self.transport.wake(peer).map_err(CosimError::from)
    }

    /// Tell every peer that this process gives up with `exit_code` (best effort).
    pub fn send_abort(&mut self, exit_code: i32, reason: &str) {
        let h = self.header(0, 0.0);
        let _ = self.send(&Message::Abort(Box::new(Abort::new(
            h,
            exit_code as u32,
            reason,
        ))));
    }

    /// Liveness of a peer.
    pub fn peer_liveness(&mut self, peer: Role) -> PeerLiveness {
        self.transport.peer_liveness(peer)
    }

    fn interrupted(&self) -> bool {
        self.interrupt
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed))
    }

    /// Move every available message into the per-kind queues. An abort notice becomes an error.
    fn pump(&mut self) -> Result<(), CosimError> {
        while let Some(m) = self.transport.try_recv()? {
            self.route(m)?;
        }
        Ok(())
    }

    /// Queue one received message by kind. An abort notice becomes an error.
    fn route(&mut self, m: Message) -> Result<(), CosimError> {
        match m {
            Message::Abort(a) => {
                let peer = Role::from_u32(a.header.sender).unwrap_or(Role::Optimiser);
                return Err(CosimError::PeerAborted {
                    peer,
                    exit_code: a.exit_code,
                    reason: a.reason().to_string(),
                });
            }
            Message::Setpoint(x) => self.setpoints.push_back(x),
            Message::Tcp(x) => self.tcp.push_back(x),
            Message::Force(x) => self.force.push_back(x),
            Message::Control(x) => self.control.push_back(x),
            Message::Status(x) => self.status.push_back(x),
        }
        Ok(())
    }

    /// Wait until `take` yields a message from `peer`.
    fn wait_for<M>(
        &mut self,
        ch: Channel,
        peer: Role,
        what: &'static str,
        step: Option<u64>,
        phase: Phase,
        mut take: impl FnMut(&mut Self) -> Result<Option<M>, CosimError>,
    ) -> Result<M, CosimError> {
        let deadline = match phase {
            Phase::Startup => self.wait.startup_deadline,
            Phase::Run => self.wait.deadline,
            Phase::Idle => self.wait.idle_deadline,
        };
        // Fastest path: already queued.
        if let Some(m) = take(self)? {
            return Ok(m);
        }
        let start = Instant::now();
        // Fast path: spin on the one channel expected (a poll of every channel, aborts first, every
        // FULL_POLL_EVERY rounds and always before blocking).
        let mut round = 1u32;
        loop {
            if round.is_multiple_of(FULL_POLL_EVERY) {
                self.pump()?;
            } else {
                while let Some(m) = self.transport.try_recv_on(ch)? {
                    self.route(m)?;
                    if let Some(m) = take(self)? {
                        return Ok(m);
                    }
                }
            }
            if let Some(m) = take(self)? {
                return Ok(m);
            }
            round = round.wrapping_add(1);
            if round.is_multiple_of(CLOCK_EVERY) && start.elapsed() >= self.wait.spin {
                break;
            }
            std::hint::spin_loop();
        }
        // Slow path: block on the wake event in slices.
        loop {
            if self.interrupted() {
                return Err(CosimError::Interrupted);
            }
            let elapsed = start.elapsed();
            if elapsed >= deadline {
                let l = self.transport.peer_liveness(peer);
                return Err(match l {
                    PeerLiveness::Alive => CosimError::PeerTimeout {
                        peer,
                        what,
                        step,
                        waited_s: elapsed.as_secs_f64(),
                        liveness: liveness_txt(l),
                    },
                    _ => CosimError::PeerDied {
                        peer,
                        what,
                        step,
                        liveness: liveness_txt(l),
                    },
                });
            }
            let slice = self.wait.slice.min(deadline - elapsed);
            self.transport.wait(slice)?;
            self.pump()?;
            if let Some(m) = take(self)? {
                return Ok(m);
            }
            // Only check liveness when a whole slice passed without news (cheap enough at 10 Hz).
            if phase != Phase::Startup && start.elapsed() >= self.wait.slice {
                let l = self.transport.peer_liveness(peer);
                if l != PeerLiveness::Alive {
                    // Last chance: the peer may have sent before exiting.
                    self.pump()?;
                    if let Some(m) = take(self)? {
                        return Ok(m);
                    }
                    return Err(CosimError::PeerDied {
                        peer,
                        what,
                        step,
                        liveness: liveness_txt(l),
                    });
                }
            }
        }
    }

    /// Receive the setpoint of `step` of the current run (robot side).
    pub fn recv_setpoint(&mut self, step: u64) -> Result<Setpoint, CosimError> {
        self.wait_for(
            Channel::Setpoint,
            Role::Optimiser,
            "setpoint",
            Some(step),
            Phase::Run,
            |e| take_data(&mut e.setpoints, Role::Optimiser, e.run_id, step),
        )
    }

    /// Receive the TCP state of `step` (cutter and optimiser side).
    pub fn recv_tcp(&mut self, step: u64) -> Result<TcpState, CosimError> {
        self.wait_for(
            Channel::Tcp,
            Role::Robot,
            "TCP state",
            Some(step),
            Phase::Run,
            |e| take_data(&mut e.tcp, Role::Robot, e.run_id, step),
        )
    }

    /// Receive the milling force of `step` (robot and optimiser side).
    pub fn recv_force(&mut self, step: u64) -> Result<MillingForce, CosimError> {
        self.wait_for(
            Channel::Force,
            Role::Cutter,
            "milling force",
            Some(step),
            Phase::Run,
            |e| take_data(&mut e.force, Role::Cutter, e.run_id, step),
        )
    }

    /// Receive the next control message (robot and cutter side).
    pub fn recv_control(&mut self, phase: Phase) -> Result<Control, CosimError> {
        self.wait_for(
            Channel::Control,
            Role::Optimiser,
            "a control message",
            None,
            phase,
            |e| {
                let Some(m) = e.control.pop_front() else {
                    return Ok(None);
                };
                check_header(&m.header, Role::Optimiser)?;
                if let Some(f) = m.first_non_finite() {
                    return Err(proto(
                        Role::Optimiser,
                        m.header.step,
                        format!("control field {f} is not finite"),
                    ));
                }
                if m.kind().is_none() {
                    return Err(proto(
                        Role::Optimiser,
                        m.header.step,
                        format!("unknown control kind {}", m.kind),
                    ));
                }
                Ok(Some(m))
            },
        )
    }

    /// Receive a status of `kind` from `peer` (optimiser side); statuses of another kind are discarded
    /// (duplicate handshake answers).
    pub fn recv_status(
        &mut self,
        peer: Role,
        kind: StatusKind,
        phase: Phase,
    ) -> Result<Status, CosimError> {
        let what = match kind {
            StatusKind::Ready => "a handshake answer",
            StatusKind::RunDone => "the end-of-run acknowledgement",
            StatusKind::Saved => "the acknowledgement of a checkpoint save",
            StatusKind::Restored => "the acknowledgement of a checkpoint restore",
        };
        let run_id = self.run_id;
        self.wait_for(Channel::Status, peer, what, None, phase, move |e| {
            let mut i = 0;
            while i < e.status.len() {
                let m = e.status[i];
                if m.header.sender == peer as u32 {
                    check_header(&m.header, peer)?;
                    if m.kind() == Some(kind)
                        && (kind == StatusKind::Ready || m.header.run_id == run_id)
                    {
                        e.status.remove(i);
                        return Ok(Some(m));
                    }
                    if m.kind().is_none() {
                        return Err(proto(
                            peer,
                            m.header.step,
                            format!("unknown status kind {}", m.kind),
                        ));
                    }
                    e.status.remove(i);
                    continue;
                }
                i += 1;
            }
            Ok(None)
        })
    }

    /// Handshake, optimiser side: send Hello every `every` until both peers answered Ready; returns their
    /// reports (robot, cutter). A peer that answers with an abort of exit code 2 refused the job
    /// ([`CosimError::PeerRejected`], its reason the located error of its own check).
    pub fn handshake(&mut self, every: Duration) -> Result<[ReadyReport; 2], CosimError> {
        let start = Instant::now();
        let mut ready = [false; 2];
        let mut reports = [ReadyReport::default(); 2];
        let peers = [Role::Robot, Role::Cutter];
        loop {
            let h = self.header(0, 0.0);
            let hello = Control {
                header: h,
                kind: ControlKind::Hello as u32,
                ..Default::default()
            };
            self.send(&Message::Control(hello))?;
            let t0 = Instant::now();
            while t0.elapsed() < every {
                if self.interrupted() {
                    return Err(CosimError::Interrupted);
                }
                self.pump().map_err(|e| match e {
                    CosimError::PeerAborted {
                        peer,
                        exit_code: 2,
                        reason,
                    } => CosimError::PeerRejected { peer, reason },
                    e => e,
                })?;
                let mut i = 0;
                while i < self.status.len() {
                    let m = self.status[i];
                    if let Some(k) = peers.iter().position(|p| *p as u32 == m.header.sender) {
                        check_header(&m.header, peers[k])?;
                        if m.kind() == Some(StatusKind::Ready) {
                            if let Some(f) = m.first_non_finite() {
                                return Err(proto(
                                    peers[k],
                                    0,
                                    format!("status field {f} is not finite"),
                                ));
                            }
                            ready[k] = true;
                            reports[k] = ReadyReport {
                                checked_samples: m.checked_samples,
                                engagement: m.engagement(),
                                gravity_sag: m.gravity_sag(),
                                checkpoints: m.checkpoints == 1,
                            };
                        }
                        self.status.remove(i);
                        continue;
                    }
                    i += 1;
                }
                if ready.iter().all(|r| *r) {
                    return Ok(reports);
                }
                self.transport.wait(every.min(Duration::from_millis(10)))?;
            }
            if start.elapsed() >= self.wait.startup_deadline {
                let k = ready.iter().position(|r| !*r).unwrap_or(0);
                let l = self.transport.peer_liveness(peers[k]);
                return Err(CosimError::PeerTimeout {
                    peer: peers[k],
                    what: "a handshake answer",
                    step: None,
                    waited_s: start.elapsed().as_secs_f64(),
                    liveness: liveness_txt(l),
                });
            }
        }
    }
}

fn proto(peer: Role, step: u64, reason: String) -> CosimError {
    CosimError::Protocol { peer, step, reason }
}

fn check_header(h: &Header, peer: Role) -> Result<(), CosimError> {
    if h.schema_version != SCHEMA_VERSION {
        return Err(proto(
            peer,
            h.step,
            format!(
                "schema version {} but this process speaks {SCHEMA_VERSION}",
                h.schema_version
            ),
        ));
    }
    if h.sender != peer as u32 {
        return Err(proto(
            peer,
            h.step,
            format!("message sent by role {} instead of {peer}", h.sender),
        ));
    }
    Ok(())
}

trait DataMsg: Finite + Copy {
    fn header(&self) -> &Header;
}
impl DataMsg for Setpoint {
    fn header(&self) -> &Header {
        &self.header
    }
}
impl DataMsg for TcpState {
    fn header(&self) -> &Header {
        &self.header
    }
}
impl DataMsg for MillingForce {
    fn header(&self) -> &Header {
        &self.header
    }
}

fn take_data<M: DataMsg>(
    q: &mut VecDeque<M>,
    peer: Role,
    run_id: u64,
    step: u64,
) -> Result<Option<M>, CosimError> {
    while let Some(m) = q.front().copied() {
        let h = *m.header();
        check_header(&h, peer)?;
        if h.run_id < run_id {
            q.pop_front(); // stale message of a finished run
            continue;
        }
        if h.run_id != run_id {
            return Err(proto(
                peer,
                h.step,
                format!("message of run {} during run {run_id}", h.run_id),
            ));
        }
        if h.step != step {
            return Err(proto(
                peer,
                h.step,
                format!("expected step {step}, received step {}", h.step),
            ));
        }
        if let Some(f) = m.first_non_finite() {
            return Err(proto(peer, step, format!("field {f} is not finite")));
        }
        q.pop_front();
        return Ok(Some(m));
    }
    Ok(None)
}

/// The per-run work of a peer process (robot or cutter), driven by [`serve`].
pub trait StepLoop {
    /// Error of the process; protocol and peer failures convert into it.
    type Error: From<CosimError>;
    /// Run the steps of one run announced by `start` (a RunStart control); returns the steps processed.
    fn run<T: Transport>(
        &mut self,
        ep: &mut Endpoint<T>,
        start: &Control,
    ) -> Result<u64, Self::Error>;

    /// The report of the checks this process ran on the job, sent with Ready (default: none). A process that
    /// implements [`StepLoop::save`] and [`StepLoop::restore`] sets its `checkpoints`.
    fn ready_report(&self) -> ReadyReport {
        ReadyReport::default()
    }

    /// Keep a copy of the complete state under `id` (between runs; [`ControlKind::Save`]). Default: no
    /// checkpoints (the optimiser does not ask a process whose Ready report does not declare them).
    fn save(&mut self, id: u64) -> Result<(), String> {
        Err(format!(
            "cannot save checkpoint {id}: this process keeps no checkpoints"
        ))
    }

    /// Make the state the copy saved under `id` ([`ControlKind::Restore`]); the next run continues from it.
    fn restore(&mut self, id: u64) -> Result<(), String> {
        Err(format!(
            "cannot restore checkpoint {id}: this process keeps no checkpoints"
        ))
    }
}

/// A peer whose checks refused the job: wait for the optimiser's first command (the handshake) and answer it
/// with an abort of exit code 2 carrying `reason` (the located error); the optimiser reports it to the user as
/// [`CosimError::PeerRejected`]. `Err`: no optimiser asked before the startup deadline (or an interrupt): the
/// refusal reached nobody (it is still published, for whoever listens).
pub fn refuse<T: Transport>(ep: &mut Endpoint<T>, reason: &str) -> Result<(), CosimError> {
    // Waiting first makes sure the optimiser listens: an abort published before it subscribed would be lost.
    let r = ep.recv_control(Phase::Startup);
    ep.send_abort(exit_code::BAD_INPUT, reason);
    r.map(|_| ())
}

/// The control loop of a peer process: answer the handshake, run each announced run, acknowledge its end,
/// exit on Shutdown. The first command may take [`WaitConfig::startup_deadline`]; later ones
/// [`WaitConfig::idle_deadline`] (a dead optimiser is detected at once).
pub fn serve<T: Transport, L: StepLoop>(ep: &mut Endpoint<T>, l: &mut L) -> Result<(), L::Error> {
    let mut phase = Phase::Startup;
    let mut steps_done = 0;
    loop {
        let c = ep.recv_control(phase)?;
        phase = Phase::Idle;
        match c.kind() {
            Some(ControlKind::Hello) => {
                let report = l.ready_report();
                let st = Status {
                    header: ep.header(0, 0.0),
                    kind: StatusKind::Ready as u32,
                    has_engagement: u32::from(report.engagement.is_some()),
                    checked_samples: report.checked_samples,
                    engagement: report.engagement.unwrap_or_default(),
                    has_gravity_sag: u32::from(report.gravity_sag.is_some()),
                    gravity_sag: report.gravity_sag.unwrap_or_default(),
                    checkpoints: u32::from(report.checkpoints),
                    ..Default::default()
                };
                ep.send(&Message::Status(st))?;
            }
            Some(k @ (ControlKind::Save | ControlKind::Restore)) => {
                let (done, kind) = match k {
                    ControlKind::Save => (l.save(c.steps), StatusKind::Saved),
                    _ => (l.restore(c.steps), StatusKind::Restored),
                };
                if let Err(reason) = done {
                    return Err(CosimError::Protocol {
                        peer: Role::Optimiser,
                        step: c.header.step,
                        reason,
                    }
                    .into());
                }
                let st = Status {
                    header: ep.header(steps_done, 0.0),
                    kind: kind as u32,
                    steps_done: c.steps,
                    ..Default::default()
                };
                ep.send(&Message::Status(st))?;
            }
            Some(ControlKind::RunStart) => {
                ep.begin_run(c.header.run_id);
                // A run that shares the cores with other process sets waits without spinning: a spinning
                // peer would take a core from another set's computing one.
                let spin = ep.wait.spin;
                if c.shared != 0 {
                    ep.wait.spin = std::time::Duration::ZERO;
                }
                let r = l.run(ep, &c);
                ep.wait.spin = spin;
                steps_done = r?;
            }
            Some(ControlKind::RunEnd) => {
                let st = Status {
                    header: ep.header(steps_done, 0.0),
                    kind: StatusKind::RunDone as u32,
                    steps_done,
                    ..Default::default()
                };
                ep.send(&Message::Status(st))?;
            }
            Some(ControlKind::Shutdown) => return Ok(()),
            None => {
                let reason = format!("unknown control kind {}", c.kind);
                return Err(CosimError::Protocol {
                    peer: Role::Optimiser,
                    step: c.header.step,
                    reason,
                }
                .into());
            }
        }
    }
}
