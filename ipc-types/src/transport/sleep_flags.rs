//! Who is blocked: one flag per role in a tiny shared-memory file of the co-simulation, so that a sender
//! issues the wake-up system call only when the receiver really sleeps (a spinning receiver finds the message
//! by itself). This removes the two event notifications per step from the robot ↔ cutter critical path.
//!
//! Protocol (Dekker-style, both sides with sequentially consistent fences):
//! - receiver, before blocking: `flag = 1; fence; if a sample is pending { flag = 0; return }; block; flag = 0`;
//! - sender, after publishing: `fence; if flag == 1 { notify }`.
//!
//! Either the receiver's re-check sees the sample or the sender sees the flag, so no wake-up is lost. Should one
//! ever be (a bug), the receiver's blocking slice bounds the stall; it never deadlocks.

use std::fs::OpenOptions;
use std::sync::atomic::{fence, AtomicU32, Ordering};

use memmap2::MmapRaw;

use crate::names::Role;

/// Name of the flags file of a prefix (in `/dev/shm`, carrying the co-simulation's file prefix).
pub fn flags_file(prefix: &str) -> String {
    format!("/dev/shm/{}sleep_flags", crate::names::file_prefix(prefix))
}

/// The mapped flags.
pub struct SleepFlags {
    map: MmapRaw,
}

impl SleepFlags {
    /// Open (or create) the flags of a prefix.
    pub fn open(prefix: &str) -> std::io::Result<Self> {
        let path = flags_file(prefix);
        let f = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)?;
        if f.metadata()?.len() < 64 {
            f.set_len(64)?;
        }
        let map = MmapRaw::map_raw(&f)?;
        Ok(Self { map })
    }

    fn flag(&self, role: Role) -> &AtomicU32 {
        // SAFETY: the mapping is 64 bytes, page-aligned, shared between processes and lives as long as `self`;
        // it is only ever accessed through atomics, at offsets 0, 4, 8.
        unsafe { &*(self.map.as_mut_ptr().add(4 * role.index()) as *const AtomicU32) }
    }

    /// Mark `role` as about to block (receiver side); follow with a re-check of the pending samples.
    pub fn set_sleeping(&self, role: Role) {
        self.flag(role).store(1, Ordering::SeqCst);
        fence(Ordering::SeqCst);
    }

    /// Mark `role` as awake.
    pub fn set_awake(&self, role: Role) {
        self.flag(role).store(0, Ordering::SeqCst);
    }

    /// Whether `role` may be blocked (sender side, after publishing).
    pub fn may_sleep(&self, role: Role) -> bool {
        fence(Ordering::SeqCst);
        self.flag(role).load(Ordering::SeqCst) != 0
    }
}
