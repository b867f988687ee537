//! iceoryx2 transport between processes.
//!
//! One iceoryx2 node per process, named `<prefix>/<role>`, with a configuration whose file prefix is
//! [`file_prefix`]`(prefix)`: every shared-memory segment and record of the co-simulation carries it.
//! Messages travel zero-copy over publish-subscribe services `<prefix>/<channel>`; a sender then notifies the
//! event service `<prefix>/wake/<role>` of the receivers that may be blocked (see [`Transport::wake`]), on
//! which a blocked receiver waits with a timeout. Signal handling is left to the binaries (`ctrlc`), not to iceoryx2.
//!
//! Stale resources: at start and on a liveness query, dead nodes of this prefix (a peer killed with
//! `kill -9`) are cleaned with iceoryx2's `try_remove_stale_resources`; dropping the transport removes this
//! node and every service it was last to use.

use std::time::Duration;

use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use super::{Message, PeerLiveness, Transport, TransportError};
use crate::messages::{Abort, Control, MillingForce, Setpoint, Status, TcpState};
use crate::names::{
    file_prefix, node_name, service_name, validate_prefix, wake_service_name, Channel, Role,
};

type S = ipc::Service;

/// Depth of every subscriber buffer (messages); the optimiser streams setpoints at most
/// [`crate::DEFAULT_SETPOINT_WINDOW`] ahead, well inside it.
pub const SUBSCRIBER_BUFFER: usize = 256;

fn setup_err(what: impl Into<String>, e: impl std::fmt::Debug) -> TransportError {
    TransportError::Setup {
        what: what.into(),
        reason: format!("{e:?}"),
    }
}

/// The iceoryx2 configuration of a co-simulation prefix.
pub fn config_for(prefix: &str) -> Result<Config, TransportError> {
    validate_prefix(prefix).map_err(|e| TransportError::Setup {
        what: "service prefix".into(),
        reason: e,
    })?;
    let mut config = Config::default();
    let fp = file_prefix(prefix);
    config.global.prefix = FileName::new(fp.as_bytes())
        .map_err(|e| setup_err(format!("iceoryx2 file prefix {fp:?}"), e))?;
    Ok(config)
}

struct Pub<T: ZeroCopySend + std::fmt::Debug + Copy + 'static> {
    publisher: Publisher<S, T, ()>,
}

struct Ports {
    pub_setpoint: Option<Pub<Setpoint>>,
    pub_tcp: Option<Pub<TcpState>>,
    pub_force: Option<Pub<MillingForce>>,
    pub_control: Option<Pub<Control>>,
    pub_status: Option<Pub<Status>>,
    pub_abort: Pub<Abort>,
    sub_setpoint: Option<Subscriber<S, Setpoint, ()>>,
    sub_tcp: Option<Subscriber<S, TcpState, ()>>,
    sub_force: Option<Subscriber<S, MillingForce, ()>>,
    sub_control: Option<Subscriber<S, Control, ()>>,
    sub_status: Option<Subscriber<S, Status, ()>>,
    sub_abort: Subscriber<S, Abort, ()>,
}

impl Ports {
    /// Whether any subscriber holds a sample not yet received.
    fn has_pending(&self) -> bool {
        fn p<T: ZeroCopySend + std::fmt::Debug + Copy + 'static>(
            s: &Option<Subscriber<S, T, ()>>,
        ) -> bool {
            s.as_ref().is_some_and(|s| s.has_samples().unwrap_or(true))
        }
        self.sub_abort.has_samples().unwrap_or(true)
            || p(&self.sub_setpoint)
            || p(&self.sub_tcp)
            || p(&self.sub_force)
            || p(&self.sub_control)
            || p(&self.sub_status)
    }
}

struct Inner {
    ports: Ports,
    listener: Listener<S>,
    /// Shared "blocked" flags of the roles (see `sleep_flags`).
    sleep: super::sleep_flags::SleepFlags,
    /// Notifier of each peer's wake event (index = role index), for the roles this role sends to.
    wake: [Option<Notifier<S>>; 3],
    // Declared last: ports and listener must drop before the node.
    node: Node<S>,
}

/// A process's endpoint over iceoryx2.
pub struct IoxTransport {
    role: Role,
    prefix: String,
    inner: Option<Inner>,
    /// Blocking waits, wake-ups sent, wake-ups skipped (peer awake): logged at debug level on drop.
    counters: [u64; 3],
    /// Skip the wake-up of a peer that is not blocked (default; `VM_ALWAYS_WAKE=1` disables it, for benchmarks).
    skip_awake: bool,
}

impl Drop for IoxTransport {
    fn drop(&mut self) {
        let [blocked, sent, skipped] = self.counters;
        tracing::debug!(role = %self.role, blocked, sent, skipped, "iceoryx2 transport counters");
        // Ports, listener and node first (iceoryx2 removes what this node was last to use) ...
        drop(self.inner.take());
        // ... then the per-domain management segment, which iceoryx2 keeps by design, once no node of this
        // co-simulation is left. Unlinking it while a late peer still maps it is harmless on Linux.
        remove_domain_files_if_unused(&self.prefix);
    }
}

/// Remove the leftover domain-wide files of `prefix` if no node of it is alive. Returns the files removed.
pub fn remove_domain_files_if_unused(prefix: &str) -> Vec<String> {
    let Ok(config) = config_for(prefix) else {
        return Vec::new();
    };
    let mut any_alive = false;
    let mut dead = Vec::new();
    let listed = Node::<S>::list(&config, |state| {
        match state {
            NodeState::Alive(_) => any_alive = true,
            NodeState::Dead(view) => dead.push(view),
            _ => {}
        }
        CallbackProgression::Continue
    });
    for view in dead {
        let _ = view.try_remove_stale_resources();
    }
    if listed.is_err() || any_alive {
        return Vec::new();
    }
    let fp = file_prefix(prefix);
    let mut removed = Vec::new();
    if let Ok(rd) = std::fs::read_dir("/dev/shm") {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with(&fp)
                && (name.ends_with(".global_mgmt") || name.ends_with("sleep_flags"))
                && std::fs::remove_file(e.path()).is_ok()
            {
                removed.push(name);
            }
        }
    }
    removed
}

/// Names of the live nodes of `prefix` (dead ones are cleaned on the way), skipping the node `except`.
fn alive_nodes(
    config: &Config,
    except: Option<&iceoryx2::identifiers::UniqueNodeId>,
) -> Result<Vec<String>, TransportError> {
    let mut alive = Vec::new();
    let mut dead = Vec::new();
    Node::<S>::list(config, |state| {
        match state {
            NodeState::Alive(view) if Some(view.id()) != except => {
                let name = view
                    .details()
                    .as_ref()
                    .map_or_else(|| "?".to_string(), |d| d.name().as_str().to_string());
                alive.push(name);
            }
            NodeState::Dead(view) => dead.push(view),
            _ => {}
        }
        CallbackProgression::Continue
    })
    .map_err(|e| setup_err("node list", e))?;
    for view in dead {
        let _ = view.try_remove_stale_resources();
    }
    Ok(alive)
}

/// Refuse a prefix that a running process set uses: `Err(PrefixInUse)` naming a live node of it. Dead nodes
/// (a set killed with `kill -9`) are cleaned and do not count.
pub fn check_prefix_free(prefix: &str) -> Result<(), TransportError> {
    let config = config_for(prefix)?;
    match alive_nodes(&config, None)?.into_iter().next() {
        Some(node) => Err(TransportError::PrefixInUse {
            prefix: prefix.to_string(),
            node,
        }),
        None => Ok(()),
    }
}

/// Remove the resources of dead nodes of `prefix` (peers killed without cleanup). Returns how many were cleaned.
pub fn cleanup_dead_nodes(prefix: &str) -> Result<usize, TransportError> {
    let config = config_for(prefix)?;
    let mut cleaned = 0;
    let mut dead = Vec::new();
    Node::<S>::list(&config, |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| setup_err("node list", e))?;
    for view in dead {
        if view.try_remove_stale_resources().is_ok() {
            cleaned += 1;
        }
    }
    Ok(cleaned)
}

impl IoxTransport {
    fn inner(&self) -> &Inner {
        // Only `drop` takes it.
        self.inner.as_ref().expect("transport used after drop")
    }

    /// Create the node and every port of `role` under `prefix`.
    pub fn new(prefix: &str, role: Role) -> Result<Self, TransportError> {
        // iceoryx2 logs its defaults (e.g. "no config file was loaded") on the console; keep only errors.
        set_log_level(LogLevel::Error);
        let config = config_for(prefix)?;
        // A previous set with this prefix may have been killed: clean what it left.
        let _ = cleanup_dead_nodes(prefix);
        let nn = node_name(prefix, role);
        let node = NodeBuilder::new()
            .name(&NodeName::new(&nn).map_err(|e| setup_err(format!("node name {nn}"), e))?)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<S>()
            .map_err(|e| setup_err(format!("iceoryx2 node {nn}"), e))?;
        // A live node of this role and prefix belongs to a running set: joining it would break that set.
        // (Checked after creating ours, so that of two racing processes neither goes on unnoticed.)
        if let Some(other) = alive_nodes(&config, Some(node.id()))?
            .into_iter()
            .find(|n| *n == nn)
        {
            return Err(TransportError::PrefixInUse {
                prefix: prefix.to_string(),
                node: other,
            });
        }

        let wake_name = wake_service_name(prefix, role);
        let listener = event_service(&node, &wake_name)?
            .listener_builder()
            .create()
            .map_err(|e| setup_err(format!("listener {wake_name}"), e))?;

        let ports = Ports {
            pub_setpoint: make_pub(&node, prefix, role, Channel::Setpoint)?,
            pub_tcp: make_pub(&node, prefix, role, Channel::Tcp)?,
            pub_force: make_pub(&node, prefix, role, Channel::Force)?,
            pub_control: make_pub(&node, prefix, role, Channel::Control)?,
            pub_status: make_pub(&node, prefix, role, Channel::Status)?,
            pub_abort: make_pub(&node, prefix, role, Channel::Abort)?
                .ok_or_else(|| setup_err("abort publisher", "every role publishes aborts"))?,
            sub_setpoint: make_sub(&node, prefix, role, Channel::Setpoint)?,
            sub_tcp: make_sub(&node, prefix, role, Channel::Tcp)?,
            sub_force: make_sub(&node, prefix, role, Channel::Force)?,
            sub_control: make_sub(&node, prefix, role, Channel::Control)?,
            sub_status: make_sub(&node, prefix, role, Channel::Status)?,
            sub_abort: make_sub(&node, prefix, role, Channel::Abort)?
                .ok_or_else(|| setup_err("abort subscriber", "every role subscribes to aborts"))?,
        };
        let mut wake: [Option<Notifier<S>>; 3] = [None, None, None];
        for ch in Channel::ALL
            .iter()
            .filter(|c| c.publishers().contains(&role))
        {
            for r in ch.subscribers().iter().filter(|r| **r != role) {
                if wake[r.index()].is_none() {
                    let wn = wake_service_name(prefix, *r);
                    wake[r.index()] = Some(
                        event_service(&node, &wn)?
                            .notifier_builder()
                            .create()
                            .map_err(|e| setup_err(format!("notifier {wn}"), e))?,
                    );
                }
            }
        }
        Ok(Self {
            role,
            prefix: prefix.to_string(),
            counters: [0; 3],
            skip_awake: std::env::var("VM_ALWAYS_WAKE").map_or(true, |v| v != "1"),
            inner: Some(Inner {
                ports,
                listener,
                sleep: super::sleep_flags::SleepFlags::open(prefix)
                    .map_err(|e| setup_err("sleep flags in /dev/shm", e))?,
                wake,
                node,
            }),
        })
    }

    /// The co-simulation prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }
}

fn event_service(
    node: &Node<S>,
    name: &str,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<S>, TransportError> {
    node.service_builder(
        &ServiceName::new(name).map_err(|e| setup_err(format!("service name {name}"), e))?,
    )
    .event()
    .max_notifiers(8)
    .max_listeners(2)
    .open_or_create()
    .map_err(|e| setup_err(format!("event service {name}"), e))
}

fn pubsub_service<T: ZeroCopySend + std::fmt::Debug + Copy + 'static>(
    node: &Node<S>,
    name: &str,
) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<S, T, ()>, TransportError>
{
    node.service_builder(
        &ServiceName::new(name).map_err(|e| setup_err(format!("service name {name}"), e))?,
    )
    .publish_subscribe::<T>()
    .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
    .history_size(0)
    .max_publishers(4)
    .max_subscribers(4)
    .max_nodes(8)
    .enable_safe_overflow(true)
    .open_or_create()
    .map_err(|e| setup_err(format!("publish-subscribe service {name}"), e))
}

fn make_pub<T: ZeroCopySend + std::fmt::Debug + Copy + 'static>(
    node: &Node<S>,
    prefix: &str,
    role: Role,
    ch: Channel,
) -> Result<Option<Pub<T>>, TransportError> {
    if !ch.publishers().contains(&role) {
        return Ok(None);
    }
    let name = service_name(prefix, ch);
    let publisher = pubsub_service::<T>(node, &name)?
        .publisher_builder()
        .max_loaned_samples(2)
        .create()
        .map_err(|e| setup_err(format!("publisher {name}"), e))?;
    Ok(Some(Pub { publisher }))
}

fn make_sub<T: ZeroCopySend + std::fmt::Debug + Copy + 'static>(
    node: &Node<S>,
    prefix: &str,
    role: Role,
    ch: Channel,
) -> Result<Option<Subscriber<S, T, ()>>, TransportError> {
    if !ch.subscribers().contains(&role) {
        return Ok(None);
    }
    let name = service_name(prefix, ch);
    let sub = pubsub_service::<T>(node, &name)?
        .subscriber_builder()
        .buffer_size(SUBSCRIBER_BUFFER)
        .create()
        .map_err(|e| setup_err(format!("subscriber {name}"), e))?;
    Ok(Some(sub))
}

fn publish<T: ZeroCopySend + std::fmt::Debug + Copy + 'static>(
    p: &Option<Pub<T>>,
    role: Role,
    ch: Channel,
    msg: T,
) -> Result<(), TransportError> {
    let p = p.as_ref().ok_or(TransportError::NotAPublisher {
        role,
        channel: ch.name(),
    })?;
    send_on(p, ch, msg)
}

fn send_on<T: ZeroCopySend + std::fmt::Debug + Copy + 'static>(
    p: &Pub<T>,
    ch: Channel,
    msg: T,
) -> Result<(), TransportError> {
    let err = |e: &dyn std::fmt::Debug| TransportError::Send {
        channel: ch.name(),
        reason: format!("{e:?}"),
    };
    let sample = p.publisher.loan_uninit().map_err(|e| err(&e))?;
    let sample = sample.write_payload(msg);
    sample.send().map_err(|e| err(&e))?;
    Ok(())
}

fn recv<T: ZeroCopySend + std::fmt::Debug + Copy + 'static>(
    s: &Option<Subscriber<S, T, ()>>,
    ch: Channel,
) -> Result<Option<T>, TransportError> {
    let Some(s) = s else { return Ok(None) };
    match s.receive() {
        Ok(Some(sample)) => Ok(Some(*sample)),
        Ok(None) => Ok(None),
        Err(e) => Err(TransportError::Receive {
            channel: ch.name(),
            reason: format!("{e:?}"),
        }),
    }
}

impl Transport for IoxTransport {
    fn role(&self) -> Role {
        self.role
    }

    fn send(&mut self, msg: &Message) -> Result<(), TransportError> {
        let (p, r) = (&self.inner().ports, self.role);
        match msg {
            Message::Setpoint(m) => publish(&p.pub_setpoint, r, Channel::Setpoint, *m),
            Message::Tcp(m) => publish(&p.pub_tcp, r, Channel::Tcp, *m),
            Message::Force(m) => publish(&p.pub_force, r, Channel::Force, *m),
            Message::Control(m) => publish(&p.pub_control, r, Channel::Control, *m),
            Message::Status(m) => publish(&p.pub_status, r, Channel::Status, *m),
            Message::Abort(m) => send_on(&p.pub_abort, Channel::Abort, **m),
        }
    }

    fn wake(&mut self, peer: Role) -> Result<(), TransportError> {
        if self.skip_awake && !self.inner().sleep.may_sleep(peer) {
            // The peer is spinning or working: it will find the message without a system call.
            self.counters[2] += 1;
            return Ok(());
        }
        self.counters[1] += 1;
        match &self.inner().wake[peer.index()] {
            Some(n) => n.notify().map(|_| ()).map_err(|e| TransportError::Send {
                channel: "wake event",
                reason: format!("{e:?}"),
            }),
            None => Ok(()),
        }
    }

    fn try_recv(&mut self) -> Result<Option<Message>, TransportError> {
        let p = &self.inner().ports;
        if let Some(m) = p.sub_abort.receive().map_err(|e| TransportError::Receive {
            channel: Channel::Abort.name(),
            reason: format!("{e:?}"),
        })? {
            // Our own abort notices come back on this all-to-all channel: skip them.
            if m.header.sender != self.role as u32 {
                return Ok(Some(Message::Abort(Box::new(*m))));
            }
        }
        if let Some(m) = recv(&p.sub_control, Channel::Control)? {
            return Ok(Some(Message::Control(m)));
        }
        if let Some(m) = recv(&p.sub_status, Channel::Status)? {
            return Ok(Some(Message::Status(m)));
        }
        if let Some(m) = recv(&p.sub_force, Channel::Force)? {
            return Ok(Some(Message::Force(m)));
        }
        if let Some(m) = recv(&p.sub_tcp, Channel::Tcp)? {
            return Ok(Some(Message::Tcp(m)));
        }
        if let Some(m) = recv(&p.sub_setpoint, Channel::Setpoint)? {
            return Ok(Some(Message::Setpoint(m)));
        }
        Ok(None)
    }

    fn try_recv_on(&mut self, ch: Channel) -> Result<Option<Message>, TransportError> {
        let p = &self.inner().ports;
        Ok(match ch {
            Channel::Setpoint => recv(&p.sub_setpoint, ch)?.map(Message::Setpoint),
            Channel::Tcp => recv(&p.sub_tcp, ch)?.map(Message::Tcp),
            Channel::Force => recv(&p.sub_force, ch)?.map(Message::Force),
            Channel::Control => recv(&p.sub_control, ch)?.map(Message::Control),
            Channel::Status => recv(&p.sub_status, ch)?.map(Message::Status),
            Channel::Abort => return self.try_recv(),
        })
    }

    fn wait(&mut self, timeout: Duration) -> Result<(), TransportError> {
        let me = self.role;
        self.counters[0] += 1;
        let inner = self.inner();
        inner.sleep.set_sleeping(me);
        if inner.ports.has_pending() {
            inner.sleep.set_awake(me);
            return Ok(());
        }
        let r = inner.listener.timed_wait(|_| {}, timeout);
        inner.sleep.set_awake(me);
        match r {
            Ok(_) => Ok(()),
            // A signal woke us up: the endpoint checks its interrupt flag next.
            Err(iceoryx2::port::listener::ListenerWaitError::InterruptSignal) => Ok(()),
            Err(e) => Err(TransportError::Receive {
                channel: "wake event",
                reason: format!("{e:?}"),
            }),
        }
    }

    fn peer_liveness(&mut self, peer: Role) -> PeerLiveness {
        let wanted = node_name(&self.prefix, peer);
        let mut result = PeerLiveness::Absent;
        let mut dead = Vec::new();
        let listed = Node::<S>::list(self.inner().node.config(), |state| {
            match state {
                NodeState::Alive(view)
                    if view
                        .details()
                        .as_ref()
                        .is_some_and(|d| d.name().as_str() == wanted) =>
                {
                    result = PeerLiveness::Alive;
                }
                NodeState::Dead(view) => {
                    if view
                        .details()
                        .as_ref()
                        .is_some_and(|d| d.name().as_str() == wanted)
                    {
                        result = PeerLiveness::Dead;
                    }
                    dead.push(view);
                }
                _ => {}
            }
            CallbackProgression::Continue
        });
        for view in dead {
            let _ = view.try_remove_stale_resources();
        }
        if listed.is_err() {
            // Cannot tell: do not declare the peer dead on a listing failure.
            return PeerLiveness::Alive;
        }
        result
    }
}
