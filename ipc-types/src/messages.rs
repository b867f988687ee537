//! The messages that cross process boundaries each time step.
//!
//! Every message is `#[repr(C)]`, `Copy` and [`ZeroCopySend`] with an explicit, versioned type name, so that
//! iceoryx2 can place it in shared memory and a peer compiled separately (another cutter, another robot model)
//! can check it speaks the same layout. No nalgebra types: positions are `[f64; 3]` (m), orientations are unit
//! quaternions `[x, y, z, w]` (nalgebra's coordinate order), velocities m/s and rad/s, forces N, moments N·m, all
//! in the world frame. The TCP frame sits at the tool tip centre with +z along the tool axis from the spindle
//! toward the tip.
//!
//! Layout is pinned by compile-time size assertions at the bottom of this file: a change of any message is a
//! change of [`SCHEMA_VERSION`].

use iceoryx2::prelude::ZeroCopySend;

/// Version of the message schema; peers refuse messages of another version.
pub const SCHEMA_VERSION: u32 = 5;

/// Common header of every message.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("vm::Header.v1")]
pub struct Header {
    /// [`SCHEMA_VERSION`] of the sender.
    pub schema_version: u32,
    /// Sender role ([`crate::Role`] as u32).
    pub sender: u32,
    /// Identifier of the run this message belongs to (chosen by the optimiser, one per co-simulation run).
    pub run_id: u64,
    /// Time-step index n (0-based within the run).
    pub step: u64,
    /// Simulation time t_n = n·dt (s).
    pub time: f64,
}

impl Header {
    /// A header of the current schema.
    pub fn new(sender: crate::Role, run_id: u64, step: u64, time: f64) -> Self {
        Self {
            schema_version: SCHEMA_VERSION,
            sender: sender as u32,
            run_id,
            step,
            time,
        }
    }
}

/// What the machine program says about the spindle at a step ([`Machine::spindle`]).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpindleMode {
    /// The program says nothing of the spindle: the job's spindle speed, clockwise.
    JobDefault = 0,
    /// M3: clockwise (seen from the spindle toward the tip) at [`Machine::spindle_speed`].
    Clockwise = 1,
    /// M4: counter-clockwise at [`Machine::spindle_speed`].
    CounterClockwise = 2,
    /// M5: stopped.
    Stopped = 3,
}

/// The machine state a step runs under, from the program's words (T/M6, S, M3/M4/M5): set by the optimiser in
/// each [`Setpoint`], forwarded by the robot in its [`TcpState`] so that the cutter cuts with the right tool at
/// the right spindle speed. All zero = the job's tool and spindle (a straight-path job, a CSV-driven run).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("vm::Machine.v1")]
pub struct Machine {
    /// Active tool: the T number of the last tool change (M6) before the step; 0 before any (the job's
    /// `[tool]`).
    pub tool: u32,
    /// [`SpindleMode`] as u32.
    pub spindle: u32,
    /// Programmed spindle speed (rad/s, ≥ 0) for `Clockwise` / `CounterClockwise`; 0 = the job's speed.
    pub spindle_speed: f64,
}

impl Machine {
    /// Decoded spindle mode (an unknown value reads as the job default).
    pub fn spindle(&self) -> SpindleMode {
        match self.spindle {
            1 => SpindleMode::Clockwise,
            2 => SpindleMode::CounterClockwise,
            3 => SpindleMode::Stopped,
            _ => SpindleMode::JobDefault,
        }
    }
}

/// Commanded TCP motion at step n (optimiser → robot).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("vm::Setpoint.v2")]
pub struct Setpoint {
    pub header: Header,
    /// Commanded TCP position (m, world).
    pub position: [f64; 3],
    /// Commanded TCP orientation, unit quaternion [x, y, z, w].
    pub orientation: [f64; 4],
    /// Commanded linear velocity (m/s).
    pub linear_velocity: [f64; 3],
    /// Commanded angular velocity (rad/s).
    pub angular_velocity: [f64; 3],
    /// Commanded linear acceleration (m/s²).
    pub linear_acceleration: [f64; 3],
    /// Commanded angular acceleration (rad/s²).
    pub angular_acceleration: [f64; 3],
    /// Curvilinear abscissa on the path (m).
    pub s: f64,
    /// Feed ṡ along the path (m/s).
    pub feed: f64,
    /// Tool and spindle of the step.
    pub machine: Machine,
}

/// Actual TCP state at t_n (robot → cutter and optimiser).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("vm::TcpState.v2")]
pub struct TcpState {
    pub header: Header,
    /// Actual TCP position, deformation included (m, world).
    pub position: [f64; 3],
    /// Actual TCP orientation, unit quaternion [x, y, z, w].
    pub orientation: [f64; 4],
    /// Actual linear velocity (m/s).
    pub linear_velocity: [f64; 3],
    /// Actual angular velocity (rad/s).
    pub angular_velocity: [f64; 3],
    /// Tool and spindle of the step, as commanded in the step's setpoint.
    pub machine: Machine,
}

/// Milling wrench at t_n (cutter → robot, also read by the optimiser).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("vm::MillingForce.v1")]
pub struct MillingForce {
    pub header: Header,
    /// Force on the tool by the workpiece (N, world). Its axial part follows the paper's Eq. 4: a positive
    /// axial coefficient K_ac pulls the tool toward its tip (along +z_tcp, world −z for a tool pointing down:
    /// the pull-in of a right-hand helix cutting clockwise). Altintas' book (*Manufacturing Automation*, §2.3)
    /// writes dF_z = +dF_a in a frame whose z points from the tip to the spindle, the opposite sign: a K_ac
    /// calibrated with the book's convention enters a job with its sign flipped.
    pub force: [f64; 3],
    /// Moment of the milling force about the TCP (N·m, world).
    pub moment: [f64; 3],
    /// 1 when at least one edge element cuts material, else 0.
    pub in_cut: u32,
    pub _reserved: u32,
    /// Largest uncut chip thickness this step (m).
    pub max_chip_thickness: f64,
    /// Material volume removed this step (m³).
    pub removed_volume: f64,
}

/// Kinds of [`Control`] messages.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControlKind {
    /// Handshake request; peers answer with [`StatusKind::Ready`].
    Hello = 1,
    /// Start a run of `steps` steps of `dt` seconds, numbered from `header.step` (0 from the initial state; a
    /// run that continues the state, `reset` = 0, numbers its steps after the last one processed).
    RunStart = 2,
    /// The run is complete; peers answer with [`StatusKind::RunDone`].
    RunEnd = 3,
    /// Exit cleanly with code 0.
    Shutdown = 4,
    /// Between runs: keep a copy of the complete state under the id `steps` (robot: the model's integrator
    /// state with its Newton tangent and gravity calibration, the last TCP sample, tool offset and milling
    /// force; cutter: the stock with its history and the last pose), replacing an earlier copy of that id.
    /// Peers that declared [`Status::checkpoints`] answer with [`StatusKind::Saved`].
    Save = 5,
    /// Between runs: make the state the copy saved under the id `steps` (the copy stays); the next run
    /// continues from it (`reset` = 0, steps numbered after the saved step). Answered with
    /// [`StatusKind::Restored`]; an unknown id is a protocol error.
    Restore = 6,
}

/// Control message (optimiser → robot and cutter).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("vm::Control.v3")]
pub struct Control {
    pub header: Header,
    /// [`ControlKind`] as u32.
    pub kind: u32,
    /// 1: restore the initial state (stock, robot) before the run; 0: continue from the current state (the
    /// end of the last run, or a restored checkpoint).
    pub reset: u32,
    /// Number of steps of the run (RunStart); the checkpoint id (Save, Restore).
    pub steps: u64,
    /// Time step (s) (RunStart).
    pub dt: f64,
    /// 1 (RunStart): other process sets run at the same time on the machine's cores, so the peers wait for
    /// messages during this run without spinning (they block on the wake event at once); 0: they spin for their
    /// `--spin-us` first. Only the timing differs, never a result.
    pub shared: u32,
    pub _reserved: u32,
}

impl Control {
    /// Decoded kind.
    pub fn kind(&self) -> Option<ControlKind> {
        match self.kind {
            1 => Some(ControlKind::Hello),
            2 => Some(ControlKind::RunStart),
            3 => Some(ControlKind::RunEnd),
            4 => Some(ControlKind::Shutdown),
            5 => Some(ControlKind::Save),
            6 => Some(ControlKind::Restore),
            _ => None,
        }
    }
}

/// Kinds of [`Status`] messages.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StatusKind {
    /// Answer to Hello: ports are up, schema matches.
    Ready = 1,
    /// Answer to RunEnd: all steps of the run were processed.
    RunDone = 2,
    /// Answer to Save: the state is saved (`steps_done` = the checkpoint id).
    Saved = 3,
    /// Answer to Restore: the saved state is restored (`steps_done` = the checkpoint id).
    Restored = 4,
}

/// Per-process status / acknowledgement (robot and cutter → optimiser).
///
/// `Ready` is also the peer's report of the checks it ran on the job before the first step (each process checks
/// what it owns: the robot its reach along the path, the cutter the tool's engagement with the stock). A peer
/// whose checks refuse the job answers Hello with an [`Abort`] of exit code 2 instead, its text the located
/// error (`file:line: key = value is invalid: allowed …`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("vm::Status.v4")]
pub struct Status {
    pub header: Header,
    /// [`StatusKind`] as u32.
    pub kind: u32,
    /// Ready: 1 when [`Self::engagement`] holds the sender's nominal engagement (a cutter), else 0.
    pub has_engagement: u32,
    /// Steps processed in the current run (RunDone).
    pub steps_done: u64,
    /// Ready: number of path samples the sender checked before answering (0: it checked none).
    pub checked_samples: u64,
    /// Ready from a cutter: where the nominal tool meets the initial stock along the job's nominal path,
    /// [s_in, s_out] of the abscissa s (m), and the largest axial depth of engaged material (m).
    pub engagement: [f64; 3],
    /// Ready: 1 when [`Self::gravity_sag`] holds the sender's static sag along the path (a flexible robot).
    pub has_gravity_sag: u32,
    /// Ready: 1 when the sender saves and restores its state ([`ControlKind::Save`], [`ControlKind::Restore`]);
    /// 0: it does not, and the optimiser runs every co-simulation from the initial state.
    pub checkpoints: u32,
    /// Ready from a robot: its static TCP sag under gravity along the job's nominal path — the TCP at rest with
    /// the joints at the undeformed-chain IK of each path pose, minus that pose — as [smallest ‖δ‖, largest
    /// ‖δ‖, largest ‖δ − δ_first‖] (m): what the controller's gravity compensation has to take out (the last
    /// is what a calibration at the first setpoint leaves).
    pub gravity_sag: [f64; 3],
}

impl Status {
    /// Decoded kind.
    pub fn kind(&self) -> Option<StatusKind> {
        match self.kind {
            1 => Some(StatusKind::Ready),
            2 => Some(StatusKind::RunDone),
            3 => Some(StatusKind::Saved),
            4 => Some(StatusKind::Restored),
            _ => None,
        }
    }

    /// The nominal engagement [s_in, s_out, depth] (m) a cutter reported with Ready.
    pub fn engagement(&self) -> Option<[f64; 3]> {
        (self.has_engagement == 1).then_some(self.engagement)
    }

    /// The gravity sag along the path [min ‖δ‖, max ‖δ‖, max drift] (m) a robot reported with Ready.
    pub fn gravity_sag(&self) -> Option<[f64; 3]> {
        (self.has_gravity_sag == 1).then_some(self.gravity_sag)
    }
}

/// What a peer reports with its Ready answer: the outcome of the checks it ran on the job.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReadyReport {
    /// Number of path samples checked.
    pub checked_samples: u64,
    /// Nominal engagement [s_in, s_out, depth] (m), from a cutter.
    pub engagement: Option<[f64; 3]>,
    /// Static gravity sag along the path [min ‖δ‖, max ‖δ‖, max ‖δ − δ_first‖] (m), from a flexible robot
    /// ([`Status::gravity_sag`]).
    pub gravity_sag: Option<[f64; 3]>,
    /// Whether the sender saves and restores checkpoints ([`Status::checkpoints`]).
    pub checkpoints: bool,
}

/// Length of the text carried by an [`Abort`].
pub const ABORT_TEXT_LEN: usize = 1000;

/// A process gives up (failure or interruption); every process listens (all → all).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("vm::Abort.v2")]
pub struct Abort {
    pub header: Header,
    /// Exit code the sender will use: 1 run failed, 2 bad input, 130 interrupted.
    pub exit_code: u32,
    /// Number of valid bytes in `text`.
    pub text_len: u32,
    /// UTF-8 reason, truncated at a character boundary.
    pub text: [u8; ABORT_TEXT_LEN],
}

impl Abort {
    /// Build an abort notice; the reason is truncated to [`ABORT_TEXT_LEN`] bytes at a character boundary.
    pub fn new(header: Header, exit_code: u32, reason: &str) -> Self {
        let mut text = [0u8; ABORT_TEXT_LEN];
        let mut end = reason.len().min(ABORT_TEXT_LEN);
        while !reason.is_char_boundary(end) {
            end -= 1;
        }
        text[..end].copy_from_slice(&reason.as_bytes()[..end]);
        Self {
            header,
            exit_code,
            text_len: end as u32,
            text,
        }
    }

    /// The reason text.
    pub fn reason(&self) -> &str {
        let n = (self.text_len as usize).min(ABORT_TEXT_LEN);
        std::str::from_utf8(&self.text[..n]).unwrap_or("<invalid utf-8>")
    }
}

/// Finiteness check of every floating-point field, for validation at the boundary.
pub trait Finite {
    /// Name of the first non-finite field, if any.
    fn first_non_finite(&self) -> Option<&'static str>;
}

fn bad3(v: &[f64]) -> bool {
    v.iter().any(|x| !x.is_finite())
}

impl Finite for Setpoint {
    fn first_non_finite(&self) -> Option<&'static str> {
        [
            ("time", !self.header.time.is_finite()),
            ("position", bad3(&self.position)),
            ("orientation", bad3(&self.orientation)),
            ("linear_velocity", bad3(&self.linear_velocity)),
            ("angular_velocity", bad3(&self.angular_velocity)),
            ("linear_acceleration", bad3(&self.linear_acceleration)),
            ("angular_acceleration", bad3(&self.angular_acceleration)),
            ("s", !self.s.is_finite()),
            ("feed", !self.feed.is_finite()),
            (
                "machine.spindle_speed",
                !self.machine.spindle_speed.is_finite(),
            ),
        ]
        .into_iter()
        .find(|(_, bad)| *bad)
        .map(|(n, _)| n)
    }
}

impl Finite for TcpState {
    fn first_non_finite(&self) -> Option<&'static str> {
        [
            ("time", !self.header.time.is_finite()),
            ("position", bad3(&self.position)),
            ("orientation", bad3(&self.orientation)),
            ("linear_velocity", bad3(&self.linear_velocity)),
            ("angular_velocity", bad3(&self.angular_velocity)),
            (
                "machine.spindle_speed",
                !self.machine.spindle_speed.is_finite(),
            ),
        ]
        .into_iter()
        .find(|(_, bad)| *bad)
        .map(|(n, _)| n)
    }
}

impl Finite for MillingForce {
    fn first_non_finite(&self) -> Option<&'static str> {
        [
            ("time", !self.header.time.is_finite()),
            ("force", bad3(&self.force)),
            ("moment", bad3(&self.moment)),
            ("max_chip_thickness", !self.max_chip_thickness.is_finite()),
            ("removed_volume", !self.removed_volume.is_finite()),
        ]
        .into_iter()
        .find(|(_, bad)| *bad)
        .map(|(n, _)| n)
    }
}

impl Finite for Control {
    fn first_non_finite(&self) -> Option<&'static str> {
        if !self.dt.is_finite() {
            Some("dt")
        } else if !self.header.time.is_finite() {
            Some("time")
        } else {
            None
        }
    }
}

impl Finite for Status {
    fn first_non_finite(&self) -> Option<&'static str> {
        if !self.header.time.is_finite() {
            Some("time")
        } else if bad3(&self.engagement) {
            Some("engagement")
        } else if bad3(&self.gravity_sag) {
            Some("gravity_sag")
        } else {
            None
        }
    }
}

// Compile-time layout assertions: changing any of these is a schema change.
const _: () = assert!(core::mem::size_of::<Header>() == 32);
const _: () = assert!(core::mem::size_of::<Machine>() == 16);
const _: () = assert!(core::mem::size_of::<Setpoint>() == 32 + 8 * (3 + 4 + 3 * 4 + 2) + 16);
const _: () = assert!(core::mem::size_of::<TcpState>() == 32 + 8 * (3 + 4 + 3 + 3) + 16);
const _: () = assert!(core::mem::size_of::<MillingForce>() == 32 + 8 * 6 + 8 + 16);
const _: () = assert!(core::mem::size_of::<Control>() == 32 + 8 + 16 + 8);
const _: () = assert!(core::mem::size_of::<Status>() == 32 + 8 + 8 + 8 + 3 * 8 + 8 + 3 * 8);
const _: () = assert!(core::mem::size_of::<Abort>() == 32 + 8 + ABORT_TEXT_LEN);
const _: () = assert!(core::mem::align_of::<Setpoint>() == 8);
