//! From a core [`Snapshot`] to the messages of a step.
//!
//! Positions are in the frame `boom_base` (x along the guide, y up, z out
//! of the planar model's plane, origin at the guide exit); every pose
//! carries the node's full 3-D position and section orientation, read
//! through the snapshot's model-neutral accessors
//! ([`Snapshot::node_position`], [`Snapshot::node_rotation`]). For the
//! planar model that is z = 0 and the rotation about z by the
//! cross-section angle theta, q = (0, 0, sin(theta/2), cos(theta/2)), the
//! very values (and bytes) these messages had before they were 3-D. Every
//! stamp is the simulated time of the snapshot.
//!
//! On a turning base (`[base]`) the guide turns with the hub, so positions
//! are given in the hub's non-rotating frame `boom_hub` (origin on the hub
//! axis, x the guide's direction at hub angle 0), and `/tf` carries, besides
//! `boom_hub` -> `boom_tip`, the turning guide frame `boom_hub` ->
//! `boom_base`: translation `r (cos psi, sin psi)`, rotation `psi` about z.

use crate::core::{SectionRotation, Snapshot};

use super::msgs::{
    BoomState, Clock, Float64, Header, NavPath, Point, Pose, PoseStamped, Quaternion, TFMessage,
    Time, Transform, TransformStamped, Vector3,
};

/// The frame of the guide; all positions are in it.
pub const BASE_FRAME: &str = "boom_base";
/// The frame attached to the tip cross section.
pub const TIP_FRAME: &str = "boom_tip";
/// The non-rotating frame of a turning hub, origin on its axis.
pub const HUB_FRAME: &str = "boom_hub";

/// The frame positions are given in: `boom_base`, or `boom_hub` on a
/// turning base.
pub fn position_frame(snap: &Snapshot) -> &'static str {
    if snap.hub.turning {
        HUB_FRAME
    } else {
        BASE_FRAME
    }
}

/// The transform `boom_hub` -> `boom_base` of a turning base: the guide
/// exit at `r (cos psi, sin psi)`, turned by `psi`.
pub(crate) fn guide_transform(snap: &Snapshot) -> Transform {
    let (sin, cos) = snap.hub.angle.sin_cos();
    Transform {
        translation: Vector3 {
            x: snap.hub.radius * cos,
            y: snap.hub.radius * sin,
            z: 0.0,
        },
        rotation: Quaternion::from_yaw(snap.hub.angle),
    }
}

fn header(snap: &Snapshot) -> Header {
    Header {
        stamp: Time::from_seconds(snap.time),
        frame_id: position_frame(snap).to_string(),
    }
}

impl From<SectionRotation> for Quaternion {
    fn from(q: SectionRotation) -> Quaternion {
        Quaternion {
            x: q.x,
            y: q.y,
            z: q.z,
            w: q.w,
        }
    }
}

/// The pose at `position` \[m\] turned by `rotation`.
pub(crate) fn pose(position: [f64; 3], rotation: SectionRotation) -> Pose {
    let [x, y, z] = position;
    Pose {
        position: Point { x, y, z },
        orientation: rotation.into(),
    }
}

/// The pose of node `i`.
pub(crate) fn node_pose(snap: &Snapshot, i: usize) -> Pose {
    pose(snap.node_position(i), snap.node_rotation(i))
}

/// The pose of the tip section.
pub(crate) fn tip_section_pose(snap: &Snapshot) -> Pose {
    pose(snap.tip_position(), snap.tip_rotation())
}

/// The transform `frame` -> `boom_tip` (the tip section).
pub(crate) fn tip_section_transform(snap: &Snapshot) -> Transform {
    let [x, y, z] = snap.tip_position();
    Transform {
        translation: Vector3 { x, y, z },
        rotation: snap.tip_rotation().into(),
    }
}

/// `/boom/state`.
pub fn boom_state(snap: &Snapshot) -> BoomState {
    let mut state = BoomState::default();
    fill_boom_state(snap, &mut state);
    state
}

/// As [`boom_state`], reusing the arrays of `state`.
pub fn fill_boom_state(snap: &Snapshot, state: &mut BoomState) {
    state.header.stamp = Time::from_seconds(snap.time);
    state.header.frame_id.clear();
    state.header.frame_id.push_str(position_frame(snap));
    state.step = snap.step;
    state.deployed_length = snap.deployed_length;
    state.applied_speed = snap.applied_speed;
    state.commanded_speed = snap.commanded_speed;
    state.phase = snap.phase.code();
    let refill = |dst: &mut Vec<f64>, src: &mut dyn Iterator<Item = f64>| {
        dst.clear();
        dst.extend(src);
    };
    refill(&mut state.x, &mut snap.nodes.iter().map(|n| n.x));
    refill(&mut state.y, &mut snap.nodes.iter().map(|n| n.y));
    refill(&mut state.theta, &mut snap.nodes.iter().map(|n| n.theta));
    refill(
        &mut state.axial_force,
        &mut snap.elements.iter().map(|e| e.axial_force),
    );
    refill(
        &mut state.shear_force,
        &mut snap.elements.iter().map(|e| e.shear_force),
    );
    refill(
        &mut state.bending_moment,
        &mut snap.elements.iter().map(|e| e.bending_moment),
    );
    fill_boom_state_3d(snap, state);
    state.kinetic_energy = snap.energy.kinetic;
    state.strain_energy = snap.energy.strain;
    state.gravitational_energy = snap.energy.gravitational;
    let balance = &snap.energy_balance;
    state.energy_change = balance.change;
    state.gravity_work = balance.gravity_work;
    state.grid_kinetic_work = balance.grid_kinetic;
    state.grid_strain_work = balance.grid_strain;
    state.grid_gravity_work = balance.grid_gravity;
    state.dissipated_energy = balance.dissipation;
    state.hub_work = balance.hub_work;
    state.energy_residual = balance.residual;
    state.reaction_axial_force = snap.reaction.axial_force;
    state.reaction_transverse_force = snap.reaction.transverse_force;
    state.reaction_moment = snap.reaction.moment;
    state.hub_angle = snap.hub.angle;
    state.hub_rate = snap.hub.rate;
    state.commanded_hub_rate = snap.hub.commanded_rate;
    state.newton_iterations = snap.newton_iterations;
    state.newton_residual = snap.newton_residual;
    state.rejected_commands = snap.rejected_commands;
    state.clamped_commands = snap.clamped_commands;
}

/// The fields appended for the spatial model: per node z and the section
/// quaternion, per element the lateral and torsional resultants, the
/// reaction out of the plane and the numerical dissipation.
fn fill_boom_state_3d(snap: &Snapshot, state: &mut BoomState) {
    let BoomState {
        z,
        qw,
        qx,
        qy,
        qz,
        lateral_shear_force,
        torsional_moment,
        lateral_bending_moment,
        ..
    } = state;
    for v in [&mut *z, &mut *qw, &mut *qx, &mut *qy, &mut *qz] {
        v.clear();
    }
    for i in 0..snap.nodes.len() {
        let q = snap.node_rotation(i);
        z.push(snap.node_position(i)[2]);
        qw.push(q.w);
        qx.push(q.x);
        qy.push(q.y);
        qz.push(q.z);
    }
    for v in [
        &mut *lateral_shear_force,
        &mut *torsional_moment,
        &mut *lateral_bending_moment,
    ] {
        v.clear();
    }
    for e in 0..snap.elements.len() {
        let l = snap.element_out_of_plane(e);
        lateral_shear_force.push(l.lateral_shear_force);
        torsional_moment.push(l.torsional_moment);
        lateral_bending_moment.push(l.lateral_bending_moment);
    }
    let reaction = snap.reaction_out_of_plane();
    state.reaction_lateral_force = reaction.lateral_force;
    state.reaction_torsional_moment = reaction.torsional_moment;
    state.reaction_lateral_moment = reaction.lateral_moment;
    state.numerical_dissipation = snap.energy_balance.numerical_dissipation;
}

/// `/boom/tip_pose`: the tip cross section in `boom_base`.
pub fn tip_pose(snap: &Snapshot) -> PoseStamped {
    PoseStamped {
        header: header(snap),
        pose: tip_section_pose(snap),
    }
}

/// `/boom/shape`: one pose per node, root first, orientation = cross-section
/// rotation.
pub fn shape_path(snap: &Snapshot) -> NavPath {
    let header = header(snap);
    NavPath {
        poses: (0..snap.nodes.len())
            .map(|i| PoseStamped {
                header: header.clone(),
                pose: node_pose(snap, i),
            })
            .collect(),
        header,
    }
}

/// `/tf`: `boom_base` -> `boom_tip`; on a turning base `boom_hub` ->
/// `boom_tip` and `boom_hub` -> `boom_base`.
pub fn tip_transform(snap: &Snapshot) -> TFMessage {
    let mut tf = TFMessage {
        transforms: vec![TransformStamped {
            header: header(snap),
            child_frame_id: TIP_FRAME.to_string(),
            transform: tip_section_transform(snap),
        }],
    };
    if snap.hub.turning {
        tf.transforms.push(TransformStamped {
            header: header(snap),
            child_frame_id: BASE_FRAME.to_string(),
            transform: guide_transform(snap),
        });
    }
    tf
}

/// `/clock`: the simulated time.
pub fn clock(snap: &Snapshot) -> Clock {
    Clock {
        clock: Time::from_seconds(snap.time),
    }
}

/// A command value as its `std_msgs/msg/Float64`: a deployment speed
/// \[m/s\] on `/boom/deploy_speed`, a hub rate \[rad/s\] on `/boom/base_rate`.
pub fn float64_command(value: f64) -> Float64 {
    Float64 { data: value }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::{EnergyBalance, GuideReaction, HubSnapshot, NodePose, Phase, TipState};

    fn snap() -> Snapshot {
        Snapshot {
            time: 1.25,
            step: 5,
            deployed_length: 2.0,
            phase: Phase::Released,
            nodes: vec![
                NodePose {
                    x: 0.0,
                    y: 0.0,
                    theta: 0.0,
                },
                NodePose {
                    x: 1.0,
                    y: -0.1,
                    theta: -0.2,
                },
            ],
            tip: TipState {
                x: 1.0,
                y: -0.1,
                theta: -0.2,
                ..Default::default()
            },
            ..Default::default()
        }
    }

    #[test]
    fn phase_constants_are_the_core_phase_codes() {
        for (c, p) in [
            (BoomState::PHASE_DEPLOYING, Phase::Deploying),
            (BoomState::PHASE_HOLDING, Phase::Holding),
            (BoomState::PHASE_RETRACTING, Phase::Retracting),
            (BoomState::PHASE_RELEASED, Phase::Released),
        ] {
            assert_eq!(Phase::from_code(c), Some(p));
        }
    }

    #[test]
    fn path_has_one_pose_per_node_rotated_about_z() {
        let s = snap();
        let path = shape_path(&s);
        assert_eq!(path.poses.len(), 2);
        let q = path.poses[1].pose.orientation;
        // A rotation about z by theta: unit norm, yaw recovers theta.
        assert!((q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w - 1.0).abs() < 1e-15);
        assert!((q.yaw() - -0.2).abs() < 1e-15);
        assert_eq!(
            path.header.stamp,
            Time {
                sec: 1,
                nanosec: 250_000_000
            }
        );
        assert_eq!(path.poses[0].header.frame_id, BASE_FRAME);
    }

    /// Each term of the energy balance, each reaction component and each
    /// hub value lands in its own field (distinct values, so a swap is
    /// caught).
    #[test]
    fn energy_balance_and_reaction_fill_their_own_fields() {
        let s = Snapshot {
            energy_balance: EnergyBalance {
                change: 1.0,
                gravity_work: 2.0,
                grid_kinetic: 3.0,
                grid_strain: 4.0,
                grid_gravity: 5.0,
                dissipation: 6.0,
                residual: 7.0,
                hub_work: 11.0,
                ..Default::default()
            },
            reaction: GuideReaction {
                axial_force: 8.0,
                transverse_force: 9.0,
                moment: 10.0,
            },
            hub: HubSnapshot {
                turning: true,
                radius: 0.5,
                angle: 12.0,
                rate: 13.0,
                commanded_rate: 14.0,
            },
            ..snap()
        };
        let m = boom_state(&s);
        assert_eq!(
            [
                m.energy_change,
                m.gravity_work,
                m.grid_kinetic_work,
                m.grid_strain_work,
                m.grid_gravity_work,
                m.dissipated_energy,
                m.energy_residual,
                m.reaction_axial_force,
                m.reaction_transverse_force,
                m.reaction_moment,
                m.hub_work,
                m.hub_angle,
                m.hub_rate,
                m.commanded_hub_rate,
            ],
            [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0]
        );
    }

    #[test]
    fn tf_goes_from_base_to_tip() {
        let tf = tip_transform(&snap());
        assert_eq!(tf.transforms[0].header.frame_id, "boom_base");
        assert_eq!(tf.transforms[0].child_frame_id, "boom_tip");
        assert_eq!(tf.transforms[0].transform.translation.x, 1.0);
    }
}
