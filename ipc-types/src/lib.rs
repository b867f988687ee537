//! The co-simulation contract of the virtual-machining tool: the messages that cross process boundaries,
//! their service names, the lock-step protocol, and the transport that carries them.
//!
//! # Strong explicit coupling (paper §2.1)
//! Each time step the robot's actual TCP state goes to the cutter, and the milling force the cutter computes
//! from it drives the robot's next step. Setpoints do not depend on the robot state, so the optimiser streams
//! them ahead through a bounded window ([`DEFAULT_SETPOINT_WINDOW`] steps): the per-step critical path is
//! robot ↔ cutter only. The force F_n is computed at the pose of t_n and held over t_n → t_{n+1} (the robot
//! integrates with the force one step behind its new pose), so the coupled scheme is first order in dt whatever
//! the robot's integrator (halving dt halves the coupling error).
//!
//! ```text
//!  optimiser                      robot                         cutter
//!     |--- Control::Hello ---------->|----------------------------->|   (repeated until both answer)
//!     |<-------------- Status::Ready |<---------------- Status::Ready|
//!     |--- Control::RunStart(id, N, dt, reset) --------------------->|
//!     |--- Setpoint_0 .. Setpoint_W ->|                              |   (window W ahead of TcpState)
//!     |                              | start at Setpoint_0          |
//!     |<------------- TcpState_0 ----|------- TcpState_0 ---------->|
//!     |                              |                              | F_0 = cut(TcpState_0), remove material
//!     |<------------------------------------------- MillingForce_0 -|
//!     |                              |<------- MillingForce_0 ------|
//!     |--- Setpoint_{W+1} ---------->| integrate t_0 → t_1 with F_0 and Setpoint_1
//!     |<------------- TcpState_1 ----|------- TcpState_1 ---------->|
//!     |                ...           |             ...              |
//!     |<------------------------------------------- MillingForce_{N-1}
//!     |--- Control::RunEnd ------------------------------------------>|
//!     |<------------ Status::RunDone |<------------- Status::RunDone |
//!     |--- next RunStart (compensation iteration) ... or Control::Shutdown
//!   any process that fails or is interrupted publishes Abort(exit code, reason) to all.
//! ```
//!
//! # Checkpoints
//! Between runs the optimiser may send `Control::Save(id)`: each peer keeps a copy of its complete state (robot:
//! the model with its integrator state, Newton tangent and gravity calibration, the last TCP sample, tool offset
//! and milling force; cutter: the stock with its history and the last pose) and answers `Status::Saved`.
//! `Control::Restore(id)` makes that copy the state again (`Status::Restored`; the copy stays), and a RunStart
//! with `reset` = 0 whose `header.step` is the next step continues from it — exactly as the unbroken run would
//! (`tests/tests/checkpoint.rs`, both transports). The same continuation without a restore resumes where the
//! last run ended, so a run may be cut into parts. A peer declares whether it supports this in its Ready report
//! ([`Status::checkpoints`], [`StepLoop::save`] / [`StepLoop::restore`], default: it does not); the optimiser
//! sends neither to a set where one peer does not, and runs every co-simulation from the initial state.
//!
//! # Several process sets
//! An optimiser may drive several process sets at once (`optimiser-proc run --jobs N`: the set of `--prefix P`
//! and helper sets of prefixes `P-2` … `P-N`, each a robot and a cutter of its own). A RunStart with `shared`
//! = 1 tells a peer that other sets run beside it: it waits for each message without spinning, so that two sets
//! on two cores do not take each other's core. Only the timing changes.
//!
//! Messages are matched by step index and run id; a step mismatch, a non-finite value or a wrong schema
//! version is a [`CosimError::Protocol`] naming the step and the peer. A peer that misses the deadline or whose
//! node is dead is a [`CosimError::PeerTimeout`] / [`CosimError::PeerDied`] naming it.
//!
//! # Waiting and waking (the cost of the lock-step)
//! A receiver first takes what is already queued, then spins on the one channel it expects (every 64th round
//! it polls every channel, aborts first), then raises its sleep flag, re-checks and blocks on its wake event in
//! slices. A sender wakes only a peer whose flag is raised. The robot and the cutter wake each other at every
//! step (when blocked); the optimiser, off the critical path, is woken by the cutter's milling force every
//! [`endpoint::OPTIMISER_WAKE_STRIDE`] steps and finds every TcpState and force up to that step, then tops up
//! the setpoint window with one burst. Measured in `BENCHMARKS.md` (`scripts/bench-transport.sh`).
//!
//! # Services
//! `<prefix>/setpoint`, `<prefix>/tcp_state`, `<prefix>/milling_force`, `<prefix>/control`,
//! `<prefix>/status`, `<prefix>/abort` (publish-subscribe) and `<prefix>/wake/<role>` (events), where the prefix is
//! unique per launched process set (see [`names`]).
//!
//! # Checks before the first step
//! Each process checks the part of the job it owns before the first step and reports through the handshake
//! ([`Status`] `Ready` carries a [`ReadyReport`]; a refusal is an [`Abort`] of exit code 2 with the located
//! error, [`process::refuse_peer`]), so a swapped-in robot or cutter answers for itself.
//!
//! The job file schema shared by all processes is the `job` crate (nested in this folder), not part of this
//! contract crate: the contract knows nothing of TOML, G-code or trajectories.

pub mod csv;
pub mod endpoint;
pub mod float_text;
pub mod messages;
pub mod names;
pub mod process;
pub mod transport;

pub use endpoint::{
    exit_code, liveness_txt, refuse, serve, CosimError, Endpoint, Phase, StepLoop, WaitConfig,
};
pub use messages::*;
pub use names::{Channel, Role};
pub use transport::{inproc, iox, Message, PeerLiveness, Transport, TransportError};

/// How many setpoints the optimiser streams ahead of the last TCP state it received. It bounds every queue of
/// the co-simulation: at most this many + 2 messages of one channel wait for a receiver, which must fit the
/// iceoryx2 subscriber buffer; and the optimiser must be woken well before the robot runs out of setpoints.
pub const DEFAULT_SETPOINT_WINDOW: u64 = 192;
const _: () = assert!(DEFAULT_SETPOINT_WINDOW as usize + 2 < transport::iox::SUBSCRIBER_BUFFER);
const _: () = assert!(2 * endpoint::OPTIMISER_WAKE_STRIDE <= DEFAULT_SETPOINT_WINDOW);
