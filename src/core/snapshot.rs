//! The state of the boom after a step, as the outside world sees it.
//!
//! A [`Snapshot`] is plain data (SI units, angles in radians, inertial frame
//! with x along the guide and the root at the origin). It is what the
//! recorder, the ROS 2 node and the CSV writer consume; none of them look
//! inside the solver.

use serde::{Deserialize, Serialize};

/// What the deployment mechanism is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Applied speed > 0.
    Deploying,
    /// Applied speed == 0, root clamped.
    #[default]
    Holding,
    /// Applied speed < 0.
    Retracting,
    /// The root clamp has been removed; the beam is in free flight.
    Released,
}

impl Phase {
    /// Stable small integer used in wire messages.
    pub fn code(self) -> u8 {
        match self {
            Phase::Deploying => 0,
            Phase::Holding => 1,
            Phase::Retracting => 2,
            Phase::Released => 3,
        }
    }

    pub fn from_code(code: u8) -> Option<Phase> {
        Some(match code {
            0 => Phase::Deploying,
            1 => Phase::Holding,
            2 => Phase::Retracting,
            3 => Phase::Released,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            Phase::Deploying => "deploying",
            Phase::Holding => "holding",
            Phase::Retracting => "retracting",
            Phase::Released => "released",
        }
    }
}

/// Position and cross-section rotation of a node.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct NodePose {
    /// [m]
    pub x: f64,
    /// [m]
    pub y: f64,
    /// Cross-section rotation from the x axis, counter-clockwise [rad].
    pub theta: f64,
}

/// Generalized nodal momenta conjugate to (x, y, theta) (Eq. 44).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct NodeMomentum {
    /// [N s]
    pub px: f64,
    /// [N s]
    pub py: f64,
    /// [N m s]
    pub ptheta: f64,
}

/// Stress resultants of one element (constant over the element).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ElementForces {
    /// Axial force along the element chord, tension positive [N].
    pub axial_force: f64,
    /// Shear force [N].
    pub shear_force: f64,
    /// Bending moment [N m].
    pub bending_moment: f64,
}

/// Pose and velocity of the free end.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TipState {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    /// Material velocity of the tip [m/s].
    pub vx: f64,
    pub vy: f64,
    /// Angular velocity of the tip cross section [rad/s].
    pub omega: f64,
}

/// Mechanical energies [J].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Energies {
    /// 1/2 int (rhoA |v|^2 + rhoI omega^2) dX, with the material velocity
    /// in the inertial frame (it includes the deployment motion).
    pub kinetic: f64,
    /// 1/2 int (EA eps^2 + GA gamma^2 + EI kappa^2) dX.
    pub strain: f64,
    /// -int rhoA g . r dX (zero at the guide exit).
    pub gravitational: f64,
}

impl Energies {
    pub fn total(&self) -> f64 {
        self.kinetic + self.strain + self.gravitational
    }
}

/// The full state after a step.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Snapshot {
    /// Simulated time [s].
    pub time: f64,
    /// Number of completed steps.
    pub step: u64,
    /// L(t) [m].
    pub deployed_length: f64,
    /// Speed applied by the mechanism, after limits [m/s].
    pub applied_speed: f64,
    /// Speed last commanded [m/s].
    pub commanded_speed: f64,
    pub phase: Phase,
    /// Root node first, tip node last.
    pub nodes: Vec<NodePose>,
    pub momenta: Vec<NodeMomentum>,
    /// One per element, root element first.
    pub elements: Vec<ElementForces>,
    pub tip: TipState,
    pub energy: Energies,
    /// Newton iterations of the last step (summed over its sub-steps).
    pub newton_iterations: u32,
    /// Final scaled residual norm of the last Newton solve.
    pub newton_residual: f64,
    /// Commands refused since the start (non-finite values).
    pub rejected_commands: u64,
    /// Commands beyond `deployment.max_speed` since the start, clamped.
    pub clamped_commands: u64,
}

impl Snapshot {
    /// Bending moment at the root, extrapolated linearly from the first two
    /// element midpoints (the element values sit at X = l/2 and 3l/2).
    pub fn root_moment(&self) -> f64 {
        match self.elements.as_slice() {
            [] => 0.0,
            [only] => only.bending_moment,
            [first, second, ..] => 1.5 * first.bending_moment - 0.5 * second.bending_moment,
        }
    }
}
