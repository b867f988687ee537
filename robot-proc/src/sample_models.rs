//! Shared sample robot set-ups (for tests, examples and benches): the Stäubli TX200 as placed for the
//! paper's milling case (paper §3, Table 1; data in `docs/case-data.md`).

use nalgebra::Isometry3;

use crate::kinematics::{Kinematics, NUM_JOINTS, TX200_MILLING_POSTURE};

/// Spindle + tool length from the flange to the tool tip along the flange z axis (m).
/// **Estimate**: the paper does not give the spindle; ~0.2 m for a milling electro-spindle and its
/// adapter plus ~0.05 m of tool stick-out. Replace with the real value when known.
pub const CASE_TOOL_LENGTH: f64 = 0.25;

/// The TX200 of the milling case: base at the world origin (world = base frame, z up), TCP
/// [`CASE_TOOL_LENGTH`] along the flange z axis with the flange orientation (so the TCP z axis, from
/// spindle toward tip, is the flange z axis — straight down in the milling posture).
pub fn tx200_case() -> Kinematics {
    Kinematics::tx200(
        Isometry3::identity(),
        Isometry3::translation(0.0, 0.0, CASE_TOOL_LENGTH),
    )
}

/// Joint configuration of the case start: the natural milling posture q = (0, 45°, 90°, 0, 45°, 0) (rad).
pub const CASE_START_Q: [f64; NUM_JOINTS] = TX200_MILLING_POSTURE;

/// Nominal TCP start pose of the case, `world_from_tcp` = FK([`CASE_START_Q`]) of [`tx200_case`]:
/// tip at about (1.487, 0, 0.304) m with the tool axis straight down (world −z), well conditioned
/// (far from the wrist, elbow and shoulder singularities).
pub fn case_start_pose() -> Isometry3<f64> {
    tx200_case().fk(&CASE_START_Q)
}
