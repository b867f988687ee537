//! In-process transport: the same contract over crossbeam channels between threads of one process.
//!
//! Used by the coupling tests to run the three components in one process and compare with the iceoryx2 run
//! (bit-identical results), and handy for debugging a model without shared memory.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use crossbeam_channel::{unbounded, Receiver, RecvTimeoutError, Sender};

use super::{Message, PeerLiveness, Transport, TransportError};
use crate::names::Role;

/// Shared routing table of one in-process co-simulation.
struct Hub {
    inboxes: [Sender<Message>; 3],
    alive: [AtomicBool; 3],
}

/// One role's endpoint of an in-process co-simulation.
pub struct InprocTransport {
    role: Role,
    hub: Arc<Hub>,
    inbox: Receiver<Message>,
    pending: VecDeque<Message>,
}

/// Create the three connected endpoints (optimiser, robot, cutter).
pub fn inproc_set() -> [InprocTransport; 3] {
    let (s0, r0) = unbounded();
    let (s1, r1) = unbounded();
    let (s2, r2) = unbounded();
    let hub = Arc::new(Hub {
        inboxes: [s0, s1, s2],
        alive: [
            AtomicBool::new(true),
            AtomicBool::new(true),
            AtomicBool::new(true),
        ],
    });
    let make = |role: Role, inbox: Receiver<Message>| InprocTransport {
        role,
        hub: hub.clone(),
        inbox,
        pending: VecDeque::with_capacity(64),
    };
    [
        make(Role::Optimiser, r0),
        make(Role::Robot, r1),
        make(Role::Cutter, r2),
    ]
}

impl Transport for InprocTransport {
    fn role(&self) -> Role {
        self.role
    }

    fn send(&mut self, msg: &Message) -> Result<(), TransportError> {
        let ch = msg.channel();
        if !ch.publishers().contains(&self.role) {
            return Err(TransportError::NotAPublisher {
                role: self.role,
                channel: ch.name(),
            });
        }
        for r in ch.subscribers() {
            if *r == self.role {
                continue;
            }
            // A receiver that is gone is detected through liveness by the waiting side, as with iceoryx2.
            let _ = self.hub.inboxes[r.index()].send(*msg);
        }
        Ok(())
    }

    fn wake(&mut self, _peer: Role) -> Result<(), TransportError> {
        // Crossbeam wakes a blocked receiver on send.
        Ok(())
    }

    fn try_recv(&mut self) -> Result<Option<Message>, TransportError> {
        if let Some(m) = self.pending.pop_front() {
            return Ok(Some(m));
        }
        Ok(self.inbox.try_recv().ok())
    }

    fn wait(&mut self, timeout: Duration) -> Result<(), TransportError> {
        if !self.pending.is_empty() || !self.inbox.is_empty() {
            return Ok(());
        }
        match self.inbox.recv_timeout(timeout) {
            Ok(m) => self.pending.push_back(m),
            Err(RecvTimeoutError::Timeout) | Err(RecvTimeoutError::Disconnected) => {}
        }
        Ok(())
    }

    fn peer_liveness(&mut self, peer: Role) -> PeerLiveness {
        if self.hub.alive[peer.index()].load(Ordering::Acquire) {
            PeerLiveness::Alive
        } else {
            PeerLiveness::Absent
        }
    }
}

impl Drop for InprocTransport {
    fn drop(&mut self) {
        self.hub.alive[self.role.index()].store(false, Ordering::Release);
    }
}
