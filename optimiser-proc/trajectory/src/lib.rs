//! Trajectory formalism of the paper's section 2.2 (Dambly et al., "Feed rate optimisation scheme in robotic
//! machining operations for dynamic error compensation"): a trajectory is a PATH (geometry, function of the
//! curvilinear abscissa s) with a SPEED PROFILE s(t) (jerk-limited LSPB, Eq. 5), decoupled so that the speed can
//! be edited locally (overlays) and the path can be edited (node compensation) independently.
//!
//! - [`gcode`]: CAM input, ISO 6983 subset → [`Program`] of motion blocks (SI units, program frame).
//! - [`path`]: [`Path`], cubic Hermite sections between nodes H_i, orientation on SO(3), arc-length tables,
//!   node editing for compensation against a kept nominal.
//! - [`lspb`]: [`SpeedProfile`], jerk-limited LSPB in s with local overlays.
//! - [`setpoints`]: sampling of TCP pose, velocity and acceleration at a fixed time step.
//!
//! Units: m, s, rad everywhere; mm, mm/min and rpm only inside the G-code parser.

pub mod error;
pub mod gcode;
pub mod lspb;
pub mod path;
pub mod setpoints;

pub use error::{Result, TrajectoryError};
pub use gcode::{parse_file, parse_str, MotionBlock, MotionKind, ParseOptions, Program, Warning};
pub use lspb::{
    blend_distance, blend_duration, BlendPlacement, JerkSegment, Overlay, ProfileLimits,
    ProfileState, SpeedProfile, Transition,
};
pub use path::{vertical_tool, BlockSpan, Path, PathParameters, PathPoint};
pub use setpoints::{
    nominal_position_at, sample, setpoint_at, setpoints, SetpointSample, Setpoints, Trajectory,
};
