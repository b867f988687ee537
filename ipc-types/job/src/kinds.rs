//! The named choices of a co-simulation: the cutting engine, the robot model, the controller's gravity
//! compensation, the edge-force convention and the workflow stage. Each is an
//! enum read from the job file (lowercase names) and from the command line (clap value enums), never a string
//! compared at run time.

use serde::{Deserialize, Serialize};

/// Cutting engine of cutter-proc.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, Serialize, clap::ValueEnum, Default,
)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    /// Closed-form engagement of the tool with the stock box (f_z·sin φ chip thickness); no material removal.
    Analytic,
    /// Tri-dexel stock cut as the tool moves (the default).
    #[default]
    Dexel,
}

/// Robot model of robot-proc.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, Serialize, clap::ValueEnum, Default,
)]
#[serde(rename_all = "lowercase")]
pub enum RobotModel {
    /// Rigid robot: the TCP follows the setpoint exactly.
    Rigid,
    /// Flexible multibody model (joint spring-dampers, flexible arm and forearm; the default).
    #[default]
    Flexible,
}

/// What the robot controller does about the static sag of the arm under its own weight
/// (`robot.gravity_compensation`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, Serialize, clap::ValueEnum, Default,
)]
#[serde(rename_all = "snake_case")]
pub enum GravityCompensation {
    /// The controller's static model at every setpoint (the default): the commanded joint angles include the
    /// model's static sag at each pose, so with no cutting force the TCP follows its setpoints up to the
    /// robot's inertial response (the absolute-accuracy option of industrial machining robots).
    #[default]
    EverySetpoint,
    /// One calibration at the first setpoint, held along the path: the change of the sag along the path stays
    /// in the error (a study of what an uncompensated controller leaves).
    FirstSetpoint,
    /// No compensation: the whole static sag is in the error.
    None,
}

/// The length an edge force K_·e acts on in one axial slice of height dz (`cutting.edge_force_length`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, Serialize, clap::ValueEnum, Default,
)]
#[serde(rename_all = "lowercase")]
pub enum EdgeForceLength {
    /// The edge length dS = dz / cos β of the helical flute, as the paper's Eq. 2 writes it (the default).
    #[default]
    Edge,
    /// The axial height dz, as mechanistic calibrations per unit axial depth of cut (Altintas, *Manufacturing
    /// Automation*, §2.3: F̄ = a·(… + K_e·…), the edge coefficients' usual fitting) define K_e.
    Axial,
}

/// Stage of the correction workflow, in order.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    Deserialize,
    Serialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum Stage {
    /// The CAM trajectory as given.
    Initial,
    /// After iterative path compensation (mirroring).
    Compensated,
    /// After the feedrate optimisation of the troubled areas.
    Optimised,
}

impl Engine {
    /// Name as in the job file and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Engine::Analytic => "analytic",
            Engine::Dexel => "dexel",
        }
    }
}

impl RobotModel {
    /// Name as in the job file and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            RobotModel::Rigid => "rigid",
            RobotModel::Flexible => "flexible",
        }
    }
}

impl GravityCompensation {
    /// Name as in the job file and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            GravityCompensation::EverySetpoint => "every_setpoint",
            GravityCompensation::FirstSetpoint => "first_setpoint",
            GravityCompensation::None => "none",
        }
    }
}

impl EdgeForceLength {
    /// Name as in the job file.
    pub fn name(self) -> &'static str {
        match self {
            EdgeForceLength::Edge => "edge",
            EdgeForceLength::Axial => "axial",
        }
    }
}

impl Stage {
    /// Every stage, in order.
    pub const ALL: [Stage; 3] = [Stage::Initial, Stage::Compensated, Stage::Optimised];

    /// Name as in file names, `summary.json` and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Initial => "initial",
            Stage::Compensated => "compensated",
            Stage::Optimised => "optimised",
        }
    }
}

macro_rules! display_by_name {
    ($($t:ty),*) => {$(
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }
    )*};
}
display_by_name!(
    Engine,
    RobotModel,
    Stage,
    GravityCompensation,
    EdgeForceLength
);

/// The update law of the compensation stage (`compensation.method`, `optimiser-proc run --compensation`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, Serialize, clap::ValueEnum, Default,
)]
#[serde(rename_all = "lowercase")]
pub enum CompensationMethod {
    /// The paper's mirroring, δ ← δ + λ ē (a P-type iterative learning update).
    Mirror,
    /// Norm-optimal iterative learning control with the command-to-TCP model identified from the runs, with
    /// a line search (the default).
    #[default]
    Ilc,
}

/// The step lengths an ILC line search tries after its rejected α = 1 (`compensation.line_search`,
/// `optimiser-proc run --line-search`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, Serialize, clap::ValueEnum, Default,
)]
#[serde(rename_all = "lowercase")]
pub enum LineSearch {
    /// α = ½, then ¼, whatever the rejected trial showed (the default).
    #[default]
    Halving,
    /// The secant of the rejected trial's response: the linear model's best α next, between ⅛ and ½ of the
    /// rejected one.
    Secant,
}

impl LineSearch {
    /// Name used in the job file, on the command line and in the summary.
    pub fn name(self) -> &'static str {
        match self {
            Self::Halving => "halving",
            Self::Secant => "secant",
        }
    }
}

impl CompensationMethod {
    /// Name used in the job file, on the command line and in the summary.
    pub fn name(self) -> &'static str {
        match self {
            Self::Mirror => "mirror",
            Self::Ilc => "ilc",
        }
    }
}
