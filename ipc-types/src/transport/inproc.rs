//! In-process transport: the same contract over crossbeam channels between threads of one process.
//!
//! Used by the coupling tests to run the three components in one process and compare with the iceoryx2 run
//! (bit-identical results), and handy for debugging a model without shared memory.
//!
//! Waking follows the iceoryx2 transport exactly, so that the two compare like for like: a send only enqueues;
//! a receiver about to block raises its "sleeping" flag, re-checks its inbox and blocks on its doorbell; a
//! [`Transport::wake`] rings the doorbell only of a peer whose flag is raised (the Dekker protocol of
//! `sleep_flags`, here on atomics of the shared hub).

use std::sync::atomic::{fence, AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use crossbeam_channel::{bounded, unbounded, Receiver, Sender};

use super::{Message, PeerLiveness, Transport, TransportError};
use crate::names::Role;

/// Shared routing table of one in-process co-simulation.
struct Hub {
    inboxes: [Sender<Message>; 3],
    /// One-token doorbell of each role, rung by [`Transport::wake`].
    doorbells: [Sender<()>; 3],
    /// Whether each role may be blocked on its doorbell.
    sleeping: [AtomicBool; 3],
    alive: [AtomicBool; 3],
}

/// One role's endpoint of an in-process co-simulation.
pub struct InprocTransport {
    role: Role,
    hub: Arc<Hub>,
    inbox: Receiver<Message>,
    doorbell: Receiver<()>,
}

/// Create the three connected endpoints (optimiser, robot, cutter).
pub fn inproc_set() -> [InprocTransport; 3] {
    let (s0, r0) = unbounded();
    let (s1, r1) = unbounded();
    let (s2, r2) = unbounded();
    let (d0, b0) = bounded(1);
    let (d1, b1) = bounded(1);
    let (d2, b2) = bounded(1);
    let flag = || AtomicBool::new(false);
    let hub = Arc::new(Hub {
        inboxes: [s0, s1, s2],
        doorbells: [d0, d1, d2],
        sleeping: [flag(), flag(), flag()],
        alive: [
            AtomicBool::new(true),
            AtomicBool::new(true),
            AtomicBool::new(true),
        ],
    });
    let make = |role: Role, inbox: Receiver<Message>, doorbell: Receiver<()>| InprocTransport {
        role,
        hub: hub.clone(),
        inbox,
        doorbell,
    };
    [
        make(Role::Optimiser, r0, b0),
        make(Role::Robot, r1, b1),
        make(Role::Cutter, r2, b2),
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
            let _ = self.hub.inboxes[r.index()].send(msg.clone());
        }
        Ok(())
    }

    fn wake(&mut self, peer: Role) -> Result<(), TransportError> {
        fence(Ordering::SeqCst);
        if self.hub.sleeping[peer.index()].load(Ordering::SeqCst) {
            // Full: already rung, the peer will wake.
            let _ = self.hub.doorbells[peer.index()].try_send(());
        }
        Ok(())
    }

    fn try_recv(&mut self) -> Result<Option<Message>, TransportError> {
        Ok(self.inbox.try_recv().ok())
    }

    fn wait(&mut self, timeout: Duration) -> Result<(), TransportError> {
        let flag = &self.hub.sleeping[self.role.index()];
        flag.store(true, Ordering::SeqCst);
        fence(Ordering::SeqCst);
        if self.inbox.is_empty() {
            // A token left by a wake-up that raced with a re-check only makes this wait return early.
            let _ = self.doorbell.recv_timeout(timeout);
        }
        flag.store(false, Ordering::SeqCst);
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
