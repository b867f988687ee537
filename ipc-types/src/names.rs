//! Roles, service names and the per-co-simulation prefix.
//!
//! Every launched process set shares one prefix `P`; services are named `P/<channel>` and the iceoryx2 files
//! of the set (shared memory in `/dev/shm`, node and service records under `/tmp/iceoryx2`) all start with
//! [`file_prefix`]`(P)`, so two co-simulations never interfere and a leftover of one set can be found by name.

use std::fmt;

/// The three processes of a co-simulation.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Role {
    /// Streams setpoints, records results, drives runs.
    Optimiser = 1,
    /// Robot dynamics.
    Robot = 2,
    /// Cutting engine.
    Cutter = 3,
}

impl Role {
    /// All roles.
    pub const ALL: [Role; 3] = [Role::Optimiser, Role::Robot, Role::Cutter];

    /// Lower-case name used in service and node names and in messages.
    pub fn name(self) -> &'static str {
        match self {
            Role::Optimiser => "optimiser",
            Role::Robot => "robot",
            Role::Cutter => "cutter",
        }
    }

    /// Decode from the header's `sender` field.
    pub fn from_u32(v: u32) -> Option<Role> {
        match v {
            1 => Some(Role::Optimiser),
            2 => Some(Role::Robot),
            3 => Some(Role::Cutter),
            _ => None,
        }
    }

    /// Name of the role's binary (`robot-proc`, …), used in messages.
    pub fn process_name(self) -> String {
        format!("{}-proc", self.name())
    }

    /// Index 0..3.
    pub fn index(self) -> usize {
        self as usize - 1
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Publish-subscribe channels of the contract.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channel {
    /// [`crate::Setpoint`]: optimiser → robot.
    Setpoint,
    /// [`crate::TcpState`]: robot → cutter, optimiser.
    Tcp,
    /// [`crate::MillingForce`]: cutter → robot, optimiser.
    Force,
    /// [`crate::Control`]: optimiser → robot, cutter.
    Control,
    /// [`crate::Status`]: robot, cutter → optimiser.
    Status,
    /// [`crate::Abort`]: every process → every other.
    Abort,
}

impl Channel {
    /// All channels.
    pub const ALL: [Channel; 6] = [
        Channel::Setpoint,
        Channel::Tcp,
        Channel::Force,
        Channel::Control,
        Channel::Status,
        Channel::Abort,
    ];

    /// Channel name (last component of the service name).
    pub fn name(self) -> &'static str {
        match self {
            Channel::Setpoint => "setpoint",
            Channel::Tcp => "tcp_state",
            Channel::Force => "milling_force",
            Channel::Control => "control",
            Channel::Status => "status",
            Channel::Abort => "abort",
        }
    }

    /// Roles that publish on this channel.
    pub fn publishers(self) -> &'static [Role] {
        match self {
            Channel::Setpoint | Channel::Control => &[Role::Optimiser],
            Channel::Tcp => &[Role::Robot],
            Channel::Force => &[Role::Cutter],
            Channel::Status => &[Role::Robot, Role::Cutter],
            Channel::Abort => &Role::ALL,
        }
    }

    /// Roles that subscribe to this channel.
    pub fn subscribers(self) -> &'static [Role] {
        match self {
            Channel::Setpoint => &[Role::Robot],
            Channel::Tcp => &[Role::Cutter, Role::Optimiser],
            Channel::Force => &[Role::Robot, Role::Optimiser],
            Channel::Control => &[Role::Robot, Role::Cutter],
            Channel::Status => &[Role::Optimiser],
            Channel::Abort => &Role::ALL,
        }
    }
}

/// Longest accepted prefix.
pub const MAX_PREFIX_LEN: usize = 48;

/// Check a co-simulation prefix: 1..=48 characters of `[A-Za-z0-9-]` (no `_`, which ends the file prefix).
pub fn validate_prefix(prefix: &str) -> Result<(), String> {
    if prefix.is_empty() || prefix.len() > MAX_PREFIX_LEN {
        return Err(format!(
            "service prefix {prefix:?} has {} characters, allowed 1..={MAX_PREFIX_LEN}",
            prefix.len()
        ));
    }
    if let Some(c) = prefix
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '-'))
    {
        // No '_': it ends the file prefix `iox2_vm_<prefix>_`, so that no prefix's files match another's.
        return Err(format!(
            "service prefix {prefix:?} contains {c:?}; allowed characters are A-Z a-z 0-9 -"
        ));
    }
    Ok(())
}

/// Service name `<prefix>/<channel>`.
pub fn service_name(prefix: &str, channel: Channel) -> String {
    format!("{prefix}/{}", channel.name())
}

/// Event service a role listens on to be woken up: `<prefix>/wake/<role>`.
pub fn wake_service_name(prefix: &str, role: Role) -> String {
    format!("{prefix}/wake/{}", role.name())
}

/// Node name of a role: `<prefix>/<role>`.
pub fn node_name(prefix: &str, role: Role) -> String {
    format!("{prefix}/{}", role.name())
}

/// Prefix of every iceoryx2 file of the co-simulation `prefix` (in `/dev/shm` and `/tmp/iceoryx2`).
pub fn file_prefix(prefix: &str) -> String {
    format!("iox2_vm_{prefix}_")
}

/// A fresh prefix unique on this machine: `vm<pid>x<nanos>`.
pub fn fresh_prefix() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() % 1_000_000_000_000)
        .unwrap_or(0);
    format!("vm{}x{nanos}", std::process::id())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefix_rules() {
        assert!(validate_prefix("abc-1-2").is_ok());
        // '_' would let the files of "a" match those of "a_b" (file prefixes iox2_vm_a_ and iox2_vm_a_b_).
        assert!(validate_prefix("abc_1").is_err());
        assert!(validate_prefix("").is_err());
        assert!(validate_prefix("a/b").is_err());
        assert!(validate_prefix(&"x".repeat(49)).is_err());
        assert!(validate_prefix(&fresh_prefix()).is_ok());
    }

    #[test]
    fn names() {
        assert_eq!(service_name("p", Channel::Tcp), "p/tcp_state");
        assert_eq!(wake_service_name("p", Role::Cutter), "p/wake/cutter");
        for ch in Channel::ALL {
            for r in ch.subscribers() {
                assert!(Channel::ALL.iter().any(|c| c.subscribers().contains(r)));
            }
        }
    }
}
