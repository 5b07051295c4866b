//! The state of the boom after a step, as the outside world sees it.
//!
//! A [`Snapshot`] is plain data (SI units, angles in radians, inertial frame
//! with x along the guide and the root at the origin; with a turning hub,
//! the origin is on the hub's axis and x is the guide's direction at hub
//! angle 0). It is what the
//! recorder, the ROS 2 node and the CSV writer consume; none of them look
//! inside the solver.
//!
//! # Planar and spatial states
//!
//! The planar model's state is (x, y, theta) per node and (N, Q, M) per
//! element: [`NodePose`], [`ElementForces`], [`TipState`],
//! [`GuideReaction`]. The spatial model has, besides those (theta then
//! being the rotation about z of the section axis projected on the x-y
//! plane), what leaves the plane: a node's z and its full section
//! orientation, an element's lateral shear, torque and lateral bending
//! moment, the reaction's lateral force, torque and lateral moment. That
//! part is [`Snapshot::out_of_plane`], `None` for the planar model.
//!
//! The outputs (`BoomState`, `/boom/shape`, `/tf`, the markers, the CSV)
//! read the 3-D quantities through the accessors of [`Snapshot`]
//! ([`Snapshot::node_position`], [`Snapshot::node_rotation`], ...), which
//! give the spatial values where a spatial model filled them and the
//! planar model's exact 3-D form where not: z = 0, the rotation about z by
//! theta (`qw = cos(theta/2)`, `qz = sin(theta/2)`), zero lateral and
//! torsional terms. The rule lives here, beside the state, rather than in
//! the wire code, so that every consumer (and a spatial model filling its
//! own part) meets one definition, and so that the planar core, whose
//! snapshot writer is frozen with its golden runs, needs no change to
//! feed the 3-D outputs.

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
    /// The phase of a drive at the applied `speed` [m/s], or of a
    /// `released` root (both models' rule).
    pub fn of_drive(released: bool, speed: f64) -> Phase {
        if released {
            Phase::Released
        } else if speed > 0.0 {
            Phase::Deploying
        } else if speed < 0.0 {
            Phase::Retracting
        } else {
            Phase::Holding
        }
    }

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

/// A section's orientation in the frame positions are given in: the unit
/// quaternion `w + x i + y j + z k` turning the axes of that frame onto
/// the section's axes (1: the section normal, along the beam; 2: in the
/// section, y at the guide exit; 3: z at the guide exit).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SectionRotation {
    pub w: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Default for SectionRotation {
    /// The identity: the section axes are the frame's.
    fn default() -> Self {
        SectionRotation {
            w: 1.0,
            x: 0.0,
            y: 0.0,
            z: 0.0,
        }
    }
}

impl SectionRotation {
    /// The rotation by `angle` [rad] about z, counter-clockwise:
    /// `(cos(angle/2), 0, 0, sin(angle/2))`. The planar model's section
    /// rotation theta is this; the sign of `w` follows `angle` (no
    /// hemisphere is chosen), so the quaternion of a node turns
    /// continuously with it.
    pub fn about_z(angle: f64) -> SectionRotation {
        let half = 0.5 * angle;
        SectionRotation {
            w: half.cos(),
            x: 0.0,
            y: 0.0,
            z: half.sin(),
        }
    }

    /// The section's axis `k` (0: normal, 1, 2) in the frame: column `k`
    /// of the rotation matrix of the quaternion.
    pub fn axis(&self, k: usize) -> [f64; 3] {
        let SectionRotation { w, x, y, z } = *self;
        match k {
            0 => [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y + w * z),
                2.0 * (x * z - w * y),
            ],
            1 => [
                2.0 * (x * y - w * z),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z + w * x),
            ],
            _ => [
                2.0 * (x * z + w * y),
                2.0 * (y * z - w * x),
                1.0 - 2.0 * (x * x + y * y),
            ],
        }
    }
}

/// What a node of the spatial model has beyond its [`NodePose`].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct NodeOutOfPlane {
    /// Position out of the plane [m].
    pub z: f64,
    /// The section's full orientation.
    pub rotation: SectionRotation,
}

/// What an element of the spatial model has beyond its [`ElementForces`],
/// in its section frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ElementOutOfPlane {
    /// Shear force along the section's 3-axis [N].
    pub lateral_shear_force: f64,
    /// Torque about the section normal [N m].
    pub torsional_moment: f64,
    /// Bending moment about the section's 2-axis (out of the plane) [N m].
    pub lateral_bending_moment: f64,
}

/// What the guide's reaction has beyond [`GuideReaction`], in the guide
/// frame (x along the guide, z out of the plane).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ReactionOutOfPlane {
    /// Force along z [N].
    pub lateral_force: f64,
    /// Moment about x, the guide's axis [N m].
    pub torsional_moment: f64,
    /// Moment about y [N m].
    pub lateral_moment: f64,
}

/// The out-of-plane part of a spatial model's state (see the module
/// docs); the planar model has none.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct OutOfPlane {
    /// One per node, root first (as [`Snapshot::nodes`]).
    pub nodes: Vec<NodeOutOfPlane>,
    /// One per element, root element first (as [`Snapshot::elements`]).
    pub elements: Vec<ElementOutOfPlane>,
    pub reaction: ReactionOutOfPlane,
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
    /// Axial force along the section normal (Reissner's `N`), tension
    /// positive [N].
    pub axial_force: f64,
    /// Shear force across the section (Reissner's `Q`) [N].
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

/// The energy balance of the last step [J], see `core::dynamics::observe`.
///
/// With `E = kinetic + strain + gravitational` at the ends of the step,
///
/// ```text
///   change = grid_kinetic + grid_strain + grid_gravity + hub_work - dissipation + residual
/// ```
///
/// and, for the mechanical part alone,
/// `delta(kinetic + strain) = gravity_work + grid_kinetic + grid_strain - dissipation + residual`.
/// The `grid_*` terms are what the moving grid puts in or takes out (zero
/// while the length is held or after release); `residual` is what no term
/// explains: zero to Newton tolerance for a step that really solved the
/// conserving scheme, and the step control refuses a step where it is not.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EnergyBalance {
    /// `E(t2) - E(t1)`.
    pub change: f64,
    /// Work of gravity on the nodal motion over the step, `F_G . (q2 - q1)`.
    pub gravity_work: f64,
    /// Explicit change of the kinetic energy on the moving grid, with the
    /// material carried through the exit (the transport term).
    pub grid_kinetic: f64,
    /// Explicit change of the strain energy as the element length changes.
    pub grid_strain: f64,
    /// Explicit change of the gravitational energy as the grid moves.
    pub grid_gravity: f64,
    /// Energy dissipated by the Kelvin-Voigt damping (>= 0).
    pub dissipation: f64,
    /// Work of a turning hub on the beam through the clamped root (zero
    /// for a fixed base): in `change = ... + hub_work`.
    #[serde(default)]
    pub hub_work: f64,
    /// Energy taken out by the scheme's high-frequency dissipation
    /// (`solver.high_frequency_dissipation`; >= 0, zero for the conserving
    /// scheme): in `change = ... - dissipation - numerical_dissipation`.
    #[serde(default)]
    pub numerical_dissipation: f64,
    /// `change` minus every term above.
    pub residual: f64,
}

impl EnergyBalance {
    /// Adds `part`, the balance of a sub-step, term by term: the balance
    /// of a step is the sum of its sub-steps' (both models).
    pub(crate) fn add(&mut self, part: &EnergyBalance) {
        self.change += part.change;
        self.gravity_work += part.gravity_work;
        self.grid_kinetic += part.grid_kinetic;
        self.grid_strain += part.grid_strain;
        self.grid_gravity += part.grid_gravity;
        self.dissipation += part.dissipation;
        self.hub_work += part.hub_work;
        self.numerical_dissipation += part.numerical_dissipation;
        self.residual += part.residual;
    }
}

/// The reaction of the guide on the beam at the exit (the constraint force
/// and moment on the clamped root node, averaged over the last step), in
/// the guide frame: x along the guide. Zero after release.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GuideReaction {
    /// Force along the guide [N]: the axial drive force the deployer
    /// supplies (positive pushes the beam out).
    pub axial_force: f64,
    /// Force across the guide [N].
    pub transverse_force: f64,
    /// Moment on the beam, counter-clockwise [N m].
    pub moment: f64,
}

/// The hub carrying the guide (`base`), after a step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct HubSnapshot {
    /// Whether the base turns (`base.mode` other than fixed): positions
    /// are then in the hub's non-rotating frame, origin on its axis.
    #[serde(default)]
    pub turning: bool,
    /// r, the hub radius [m].
    #[serde(default)]
    pub radius: f64,
    /// Hub angle psi, counter-clockwise from the x axis [rad]; the guide
    /// points along it.
    pub angle: f64,
    /// Applied hub rate [rad/s].
    pub rate: f64,
    /// Commanded hub rate [rad/s].
    pub commanded_rate: f64,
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
    /// The energy balance of the last step.
    pub energy_balance: EnergyBalance,
    /// The guide's reaction over the last step.
    pub reaction: GuideReaction,
    /// The hub carrying the guide (zeros for a fixed base).
    #[serde(default)]
    pub hub: HubSnapshot,
    /// Newton iterations of the last step (summed over its sub-steps).
    pub newton_iterations: u32,
    /// Final scaled residual norm of the last Newton solve.
    pub newton_residual: f64,
    /// Commands refused since the start (non-finite values).
    pub rejected_commands: u64,
    /// Commands beyond `deployment.max_speed` since the start, clamped.
    pub clamped_commands: u64,
    /// What leaves the plane, filled by a spatial model; `None` for the
    /// planar one (see the module docs and the accessors below).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub out_of_plane: Option<OutOfPlane>,
}

impl Snapshot {
    /// The position of node `i` (root 0) [m].
    pub fn node_position(&self, i: usize) -> [f64; 3] {
        let n = self.nodes[i];
        [n.x, n.y, self.node_out_of_plane(i).map_or(0.0, |o| o.z)]
    }

    /// The section orientation at node `i`: the spatial model's, or the
    /// rotation about z by theta.
    pub fn node_rotation(&self, i: usize) -> SectionRotation {
        match self.node_out_of_plane(i) {
            Some(o) => o.rotation,
            None => SectionRotation::about_z(self.nodes[i].theta),
        }
    }

    /// The lateral and torsional resultants of element `e` (root 0); zero
    /// in the planar model.
    pub fn element_out_of_plane(&self, e: usize) -> ElementOutOfPlane {
        self.out_of_plane
            .as_ref()
            .and_then(|o| o.elements.get(e).copied())
            .unwrap_or_default()
    }

    /// The guide reaction's lateral force and moments; zero in the planar
    /// model.
    pub fn reaction_out_of_plane(&self) -> ReactionOutOfPlane {
        self.out_of_plane
            .as_ref()
            .map(|o| o.reaction)
            .unwrap_or_default()
    }

    /// The tip's position [m]: `tip.x`, `tip.y` and the tip node's z.
    pub fn tip_position(&self) -> [f64; 3] {
        let z = self.tip_out_of_plane().map_or(0.0, |o| o.z);
        [self.tip.x, self.tip.y, z]
    }

    /// The tip section's orientation: the spatial model's, or the rotation
    /// about z by `tip.theta`.
    pub fn tip_rotation(&self) -> SectionRotation {
        match self.tip_out_of_plane() {
            Some(o) => o.rotation,
            None => SectionRotation::about_z(self.tip.theta),
        }
    }

    fn node_out_of_plane(&self, i: usize) -> Option<&NodeOutOfPlane> {
        self.out_of_plane.as_ref()?.nodes.get(i)
    }

    fn tip_out_of_plane(&self) -> Option<&NodeOutOfPlane> {
        self.out_of_plane.as_ref()?.nodes.last()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `q v q*` computed as a quaternion product, independently of
    /// [`SectionRotation::axis`].
    fn rotate(q: SectionRotation, v: [f64; 3]) -> [f64; 3] {
        let mul = |a: [f64; 4], b: [f64; 4]| {
            [
                a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
            ]
        };
        let p = mul(
            mul([q.w, q.x, q.y, q.z], [0.0, v[0], v[1], v[2]]),
            [q.w, -q.x, -q.y, -q.z],
        );
        [p[1], p[2], p[3]]
    }

    /// Closed form: the rotation about z by theta takes the section
    /// normal to (cos theta, sin theta, 0) and leaves z alone; every axis
    /// is the quaternion product's image of the frame's axis.
    #[test]
    fn a_rotation_about_z_turns_the_normal_by_theta() {
        for theta in [0.0, 0.3, -1.2, 2.9, 4.0, -7.5] {
            let q = SectionRotation::about_z(theta);
            let close =
                |a: [f64; 3], b: [f64; 3]| a.iter().zip(&b).all(|(p, q)| (p - q).abs() < 1e-15);
            assert!(close(q.axis(0), [theta.cos(), theta.sin(), 0.0]), "{theta}");
            assert!(
                close(q.axis(1), [-theta.sin(), theta.cos(), 0.0]),
                "{theta}"
            );
            assert!(close(q.axis(2), [0.0, 0.0, 1.0]), "{theta}");
            let general = SectionRotation {
                w: 0.5,
                x: 0.5,
                y: -0.5,
                z: 0.5,
            };
            for k in 0..3 {
                let mut e = [0.0; 3];
                e[k] = 1.0;
                assert!(close(general.axis(k), rotate(general, e)), "{k}");
                assert!(close(q.axis(k), rotate(q, e)), "{theta} {k}");
            }
        }
    }

    /// The planar snapshot's 3-D form (z = 0, rotation about z by theta,
    /// zero lateral terms), and a spatial part taking precedence.
    #[test]
    fn a_planar_snapshot_has_its_exact_3d_form_and_a_spatial_part_wins() {
        let mut s = Snapshot {
            nodes: vec![
                NodePose::default(),
                NodePose {
                    x: 1.0,
                    y: 0.5,
                    theta: 0.7,
                },
            ],
            elements: vec![ElementForces::default()],
            tip: TipState {
                x: 1.0,
                y: 0.5,
                theta: 0.7,
                ..Default::default()
            },
            ..Default::default()
        };
        assert_eq!(s.node_position(1), [1.0, 0.5, 0.0]);
        let q = s.node_rotation(1);
        assert_eq!(
            (q.w, q.x, q.y, q.z),
            (0.35f64.cos(), 0.0, 0.0, 0.35f64.sin())
        );
        assert_eq!(s.tip_rotation(), q);
        assert_eq!(s.tip_position(), [1.0, 0.5, 0.0]);
        assert_eq!(s.element_out_of_plane(0), ElementOutOfPlane::default());
        let twisted = SectionRotation::about_z(0.0);
        let lateral = ElementOutOfPlane {
            lateral_shear_force: 1.0,
            torsional_moment: 2.0,
            lateral_bending_moment: 3.0,
        };
        s.out_of_plane = Some(OutOfPlane {
            nodes: vec![
                NodeOutOfPlane::default(),
                NodeOutOfPlane {
                    z: -0.25,
                    rotation: twisted,
                },
            ],
            elements: vec![lateral],
            reaction: ReactionOutOfPlane {
                lateral_force: 4.0,
                ..Default::default()
            },
        });
        assert_eq!(s.node_position(1), [1.0, 0.5, -0.25]);
        assert_eq!(s.tip_position(), [1.0, 0.5, -0.25]);
        assert_eq!(s.node_rotation(1), twisted);
        assert_eq!(s.tip_rotation(), twisted);
        assert_eq!(s.element_out_of_plane(0), lateral);
        assert_eq!(s.reaction_out_of_plane().lateral_force, 4.0);
    }
}
