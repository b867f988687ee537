//! The transport: one small trait, two implementations.
//!
//! - [`iox::IoxTransport`]: iceoryx2 `ipc` services between processes (zero-copy publish-subscribe for the
//!   messages, one event service per role to wake a blocked receiver).
//! - [`inproc::InprocTransport`]: crossbeam channels between threads of one process.
//!
//! The endpoint code ([`crate::Endpoint`]) is the same over both: it spins briefly, then blocks in
//! [`Transport::wait`] with a deadline; it never spins forever.

pub mod inproc;
pub mod iox;
pub mod sleep_flags;

use std::time::Duration;

use crate::messages::{Abort, Control, MillingForce, Setpoint, Status, TcpState};
use crate::names::{Channel, Role};

/// Any message of the contract.
///
/// The per-step messages are moved by value; the rare abort notice (its 1000-byte located reason) is boxed so
/// that it does not make every message that large.
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    Setpoint(Setpoint),
    Tcp(TcpState),
    Force(MillingForce),
    Control(Control),
    Status(Status),
    Abort(Box<Abort>),
}

impl Message {
    /// The channel this message travels on.
    pub fn channel(&self) -> Channel {
        match self {
            Message::Setpoint(_) => Channel::Setpoint,
            Message::Tcp(_) => Channel::Tcp,
            Message::Force(_) => Channel::Force,
            Message::Control(_) => Channel::Control,
            Message::Status(_) => Channel::Status,
            Message::Abort(_) => Channel::Abort,
        }
    }
}

/// Errors of the transport layer itself.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// Setting up a port or service failed.
    #[error("cannot set up {what}: {reason}")]
    Setup { what: String, reason: String },
    /// Sending failed.
    #[error("cannot send on {channel}: {reason}")]
    Send {
        channel: &'static str,
        reason: String,
    },
    /// Receiving failed.
    #[error("cannot receive on {channel}: {reason}")]
    Receive {
        channel: &'static str,
        reason: String,
    },
    /// This role may not publish on that channel.
    #[error("{role} does not publish on {channel}")]
    NotAPublisher { role: Role, channel: &'static str },
    /// Another running process set uses this prefix (a live node of the same name exists).
    #[error("prefix {prefix} is in use by a running process set (node {node} alive)")]
    PrefixInUse { prefix: String, node: String },
}

impl TransportError {
    /// The exit code of a process that fails with this error: bad input (2) for a prefix in use, else 1.
    pub fn exit_code(&self) -> i32 {
        match self {
            TransportError::PrefixInUse { .. } => crate::endpoint::exit_code::BAD_INPUT,
            _ => crate::endpoint::exit_code::RUN_FAILED,
        }
    }
}

/// Liveness of a peer process as seen by the transport.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PeerLiveness {
    /// The peer's node exists and its process runs.
    Alive,
    /// The peer's process died without cleaning up (its stale resources were removed).
    Dead,
    /// No node of that peer exists (not started yet, or exited).
    Absent,
}

/// What a process needs from a transport.
pub trait Transport {
    /// The role of this endpoint.
    fn role(&self) -> Role;
    /// Publish a message on its channel (without waking anyone: see [`Transport::wake`]).
    fn send(&mut self, msg: &Message) -> Result<(), TransportError>;
    /// Wake `peer` if it is blocked in [`Transport::wait`]. Senders batch: one wake after a burst of messages,
    /// and a receiver off the critical path (the optimiser) is woken only every few steps.
    fn wake(&mut self, peer: Role) -> Result<(), TransportError>;
    /// Take the next received message, if any, without blocking. Abort notices come first.
    fn try_recv(&mut self) -> Result<Option<Message>, TransportError>;
    /// Take the next received message, looking only at channel `ch` where the transport keeps channels apart
    /// (the cheap poll of a receiver spinning for one message kind). It may return a message of another channel
    /// (the default takes any message); aborts are only guaranteed to be seen by [`Transport::try_recv`].
    fn try_recv_on(&mut self, ch: Channel) -> Result<Option<Message>, TransportError> {
        let _ = ch;
        self.try_recv()
    }
    /// Block until a message may be available or `timeout` elapsed.
    fn wait(&mut self, timeout: Duration) -> Result<(), TransportError>;
    /// Liveness of a peer.
    fn peer_liveness(&mut self, peer: Role) -> PeerLiveness;
}
