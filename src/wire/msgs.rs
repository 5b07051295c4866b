//! Rust mirrors of the `.msg` definitions, field for field and in `.msg`
//! order, as plain serde structs.
//!
//! CDR (XCDR1, as RustDDS and the ROS 2 rmw layers write it) encodes a
//! struct as its fields in declaration order with natural alignment and no
//! field names, so the declaration order here is the wire format:
//! `tests/wire_layout.rs` encodes every type a second way, walking the
//! `.msg` file's field list, and requires identical bytes. Constants of a
//! `.msg` file are associated constants, not fields.

use serde::{Deserialize, Serialize};

use super::RosMessage;
use crate::core::SectionRotation;

macro_rules! ros_message {
    ($ty:ident, $pkg:literal, $name:literal) => {
        impl RosMessage for $ty {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
        }
    };
}

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Time {
    /// \[s\]
    pub sec: i32,
    /// \[ns\], 0 <= nanosec < 10^9.
    pub nanosec: u32,
}
ros_message!(Time, "builtin_interfaces", "Time");

impl Time {
    /// Splits a non-negative time in nanoseconds (saturating at the largest
    /// `sec` a `Time` holds, about 68 years).
    pub fn from_nanos(nanos: u64) -> Time {
        let sec = (nanos / 1_000_000_000).min(i32::MAX as u64) as i32;
        Time {
            sec,
            nanosec: (nanos % 1_000_000_000) as u32,
        }
    }

    /// Simulated time \[s\] to a stamp; see [`sim_time_nanos`].
    pub fn from_seconds(seconds: f64) -> Time {
        Time::from_nanos(sim_time_nanos(seconds))
    }

    /// Nanoseconds since the epoch; negative stamps give 0.
    pub fn to_nanos(self) -> u64 {
        if self.sec < 0 {
            0
        } else {
            self.sec as u64 * 1_000_000_000 + u64::from(self.nanosec)
        }
    }

    pub fn to_seconds(self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }
}

/// Simulated time \[s\] as integer nanoseconds, rounded to nearest; NaN and
/// negative times give 0. Message stamps and MCAP log times both use this,
/// so they agree to the nanosecond.
pub fn sim_time_nanos(seconds: f64) -> u64 {
    if seconds.is_nan() || seconds <= 0.0 {
        0
    } else {
        // `as` saturates at u64::MAX for huge values.
        (seconds * 1e9).round() as u64
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}
ros_message!(Header, "std_msgs", "Header");

/// `std_msgs/msg/Float64`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Float64 {
    pub data: f64,
}
ros_message!(Float64, "std_msgs", "Float64");

/// `boomsim_msgs/msg/LengthGoal`: a `~/deploy_to` goal as recorded
/// (`msg/msg/LengthGoal.msg`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LengthGoal {
    /// \[m\]
    pub target_length: f64,
    /// \[m/s\], 0: `deployment.max_speed`.
    pub max_speed: f64,
}
ros_message!(LengthGoal, "boomsim_msgs", "LengthGoal");

/// `boomsim_msgs/msg/GoalCancel`: a `~/deploy_to` cancel that braked the
/// running goal, recorded beside the brake's 0 m/s command
/// (`msg/msg/GoalCancel.msg`); it names the goal cancelled, as sent.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GoalCancel {
    /// \[m\]
    pub target_length: f64,
    /// \[m/s\], 0: `deployment.max_speed`.
    pub max_speed: f64,
}
ros_message!(GoalCancel, "boomsim_msgs", "GoalCancel");

/// `geometry_msgs/msg/Point` \[m\].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
ros_message!(Point, "geometry_msgs", "Point");

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}
ros_message!(Quaternion, "geometry_msgs", "Quaternion");

impl Default for Quaternion {
    /// The identity, as the `.msg` defaults say.
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

impl Quaternion {
    /// Rotation by `angle` \[rad\] about the z axis (the plane of motion is
    /// x-y, so a cross-section rotation theta is this).
    pub fn from_yaw(angle: f64) -> Quaternion {
        let half = 0.5 * angle;
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: half.sin(),
            w: half.cos(),
        }
    }

    /// The rotation angle about z of a rotation about z.
    pub fn yaw(&self) -> f64 {
        2.0 * self.z.atan2(self.w)
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}
ros_message!(Pose, "geometry_msgs", "Pose");

/// `geometry_msgs/msg/PoseStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseStamped {
    pub header: Header,
    pub pose: Pose,
}
ros_message!(PoseStamped, "geometry_msgs", "PoseStamped");

/// `geometry_msgs/msg/Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
ros_message!(Vector3, "geometry_msgs", "Vector3");

/// `geometry_msgs/msg/Transform`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Transform {
    /// \[m\]
    pub translation: Vector3,
    pub rotation: Quaternion,
}
ros_message!(Transform, "geometry_msgs", "Transform");

/// `geometry_msgs/msg/TransformStamped`: `header.frame_id` -> `child_frame_id`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub transform: Transform,
}
ros_message!(TransformStamped, "geometry_msgs", "TransformStamped");

/// `nav_msgs/msg/Path` (named for its package: `std::path::Path` is the
/// other path in this crate).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct NavPath {
    pub header: Header,
    pub poses: Vec<PoseStamped>,
}
ros_message!(NavPath, "nav_msgs", "Path");

/// `tf2_msgs/msg/TFMessage`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TFMessage {
    pub transforms: Vec<TransformStamped>,
}
ros_message!(TFMessage, "tf2_msgs", "TFMessage");

/// `rosgraph_msgs/msg/Clock`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Clock {
    pub clock: Time,
}
ros_message!(Clock, "rosgraph_msgs", "Clock");

/// Declares [`BoomState`] from its fields before the 3-D ones and those
/// appended, and [`BoomStateBefore3d`], the older layout (the first list
/// alone), so that the two lists are written once.
macro_rules! boom_state {
    (
        before_3d { $($(#[$m:meta])* $old:ident: $old_ty:ty,)* }
        appended { $($(#[$n:meta])* $new:ident: $new_ty:ty,)* }
    ) => {
        /// `boomsim_msgs/msg/BoomState` (`msg/msg/BoomState.msg`): the full
        /// state of the boom after a step. Units are in the `.msg` file.
        #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
        pub struct BoomState {
            $($(#[$m])* pub $old: $old_ty,)*
            $($(#[$n])* pub $new: $new_ty,)*
        }

        /// A `BoomState` as recorded before the 3-D fields were appended:
        /// the same fields, in the same order, without them.
        #[derive(Deserialize)]
        struct BoomStateBefore3d {
            $($old: $old_ty,)*
        }

        impl BoomStateBefore3d {
            /// The fields of this layout.
            const FIELDS: usize = [$(stringify!($old)),*].len();

            fn into_boom_state(self) -> BoomState {
                BoomState {
                    $($old: self.$old,)*
                    ..BoomState::default()
                }
            }
        }
    };
}

boom_state! {
    before_3d {
        header: Header,
        step: u64,
        deployed_length: f64,
        applied_speed: f64,
        commanded_speed: f64,
        /// One of the `PHASE_*` constants.
        phase: u8,
        x: Vec<f64>,
        y: Vec<f64>,
        theta: Vec<f64>,
        axial_force: Vec<f64>,
        shear_force: Vec<f64>,
        bending_moment: Vec<f64>,
        kinetic_energy: f64,
        strain_energy: f64,
        gravitational_energy: f64,
        energy_change: f64,
        gravity_work: f64,
        grid_kinetic_work: f64,
        grid_strain_work: f64,
        grid_gravity_work: f64,
        dissipated_energy: f64,
        hub_work: f64,
        energy_residual: f64,
        reaction_axial_force: f64,
        reaction_transverse_force: f64,
        reaction_moment: f64,
        hub_angle: f64,
        hub_rate: f64,
        commanded_hub_rate: f64,
        newton_iterations: u32,
        newton_residual: f64,
        rejected_commands: u64,
        clamped_commands: u64,
    }
    appended {
        z: Vec<f64>,
        qw: Vec<f64>,
        qx: Vec<f64>,
        qy: Vec<f64>,
        qz: Vec<f64>,
        lateral_shear_force: Vec<f64>,
        torsional_moment: Vec<f64>,
        lateral_bending_moment: Vec<f64>,
        reaction_lateral_force: f64,
        reaction_torsional_moment: f64,
        reaction_lateral_moment: f64,
        numerical_dissipation: f64,
    }
}

impl RosMessage for BoomState {
    const PACKAGE: &'static str = "boomsim_msgs";
    const NAME: &'static str = "BoomState";
    const OLDER_LAYOUTS: &'static [usize] = &[BoomStateBefore3d::FIELDS];

    /// The current layout, or the one before the 3-D fields (a body that
    /// ends, exactly, after `clamped_commands`): that one came from the
    /// planar model, so its 3-D fields are given the planar model's values
    /// ([`BoomState::fill_planar_3d`]), as a run of this build would
    /// record them. `numerical_dissipation` was not recorded then: 0.
    fn from_cdr_body<BO: byteorder::ByteOrder>(body: &[u8]) -> Result<Self, cdr_encoding::Error> {
        match cdr_encoding::from_bytes::<BoomState, BO>(body) {
            Err(cdr_encoding::Error::Eof) => {
                let (old, used) = cdr_encoding::from_bytes::<BoomStateBefore3d, BO>(body)?;
                if used != body.len() {
                    return Err(cdr_encoding::Error::Message(format!(
                        "{} bytes after the fields before the 3-D ones and too few for the rest",
                        body.len() - used
                    )));
                }
                let mut state = old.into_boom_state();
                state.fill_planar_3d();
                Ok(state)
            }
            other => other.map(|(state, _)| state),
        }
    }
}

impl BoomState {
    pub const PHASE_DEPLOYING: u8 = 0;
    pub const PHASE_HOLDING: u8 = 1;
    pub const PHASE_RETRACTING: u8 = 2;
    pub const PHASE_RELEASED: u8 = 3;

    /// Sets the 3-D fields to the planar model's values for the in-plane
    /// state held (the rule of [`crate::core::snapshot`]): z = 0 and the
    /// rotation about z by theta per node, zero lateral shear, torque and
    /// lateral moment per element, zero lateral reaction.
    pub fn fill_planar_3d(&mut self) {
        let nodes = self.theta.len();
        let elements = self.axial_force.len();
        let zeros = |v: &mut Vec<f64>, n: usize| {
            v.clear();
            v.resize(n, 0.0);
        };
        zeros(&mut self.z, nodes);
        zeros(&mut self.qx, nodes);
        zeros(&mut self.qy, nodes);
        let rotations = self.theta.iter().map(|&t| SectionRotation::about_z(t));
        self.qw.clear();
        self.qw.extend(rotations.clone().map(|q| q.w));
        self.qz.clear();
        self.qz.extend(rotations.map(|q| q.z));
        zeros(&mut self.lateral_shear_force, elements);
        zeros(&mut self.torsional_moment, elements);
        zeros(&mut self.lateral_bending_moment, elements);
        self.reaction_lateral_force = 0.0;
        self.reaction_torsional_moment = 0.0;
        self.reaction_lateral_moment = 0.0;
        self.numerical_dissipation = 0.0;
    }
}

/// `builtin_interfaces/msg/Duration`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Duration {
    /// \[s\]
    pub sec: i32,
    /// \[ns\], 0 <= nanosec < 10^9.
    pub nanosec: u32,
}
ros_message!(Duration, "builtin_interfaces", "Duration");

/// `std_msgs/msg/ColorRGBA`, each channel in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ColorRGBA {
    pub r: f32,
    pub g: f32,
    pub b: f32,
    pub a: f32,
}
ros_message!(ColorRGBA, "std_msgs", "ColorRGBA");

/// `sensor_msgs/msg/JointState`: one entry per joint in each array.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    /// \[m\] for a prismatic joint.
    pub position: Vec<f64>,
    /// \[m/s\]
    pub velocity: Vec<f64>,
    /// \[N\]
    pub effort: Vec<f64>,
}
ros_message!(JointState, "sensor_msgs", "JointState");

/// `sensor_msgs/msg/CompressedImage` (only as the empty texture of a
/// [`Marker`]).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CompressedImage {
    pub header: Header,
    pub format: String,
    pub data: Vec<u8>,
}
ros_message!(CompressedImage, "sensor_msgs", "CompressedImage");

/// `visualization_msgs/msg/UVCoordinate`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct UVCoordinate {
    pub u: f32,
    pub v: f32,
}
ros_message!(UVCoordinate, "visualization_msgs", "UVCoordinate");

/// `visualization_msgs/msg/MeshFile`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MeshFile {
    pub filename: String,
    pub data: Vec<u8>,
}
ros_message!(MeshFile, "visualization_msgs", "MeshFile");

/// `visualization_msgs/msg/Marker` (the ROS 2 Iron/Jazzy definition, with
/// texture and mesh file fields).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Marker {
    pub header: Header,
    pub ns: String,
    pub id: i32,
    /// One of the type constants (`Marker::LINE_STRIP`, ...).
    pub r#type: i32,
    pub action: i32,
    pub pose: Pose,
    /// \[m\]; its meaning depends on the type.
    pub scale: Vector3,
    pub color: ColorRGBA,
    pub lifetime: Duration,
    pub frame_locked: bool,
    pub points: Vec<Point>,
    pub colors: Vec<ColorRGBA>,
    pub texture_resource: String,
    pub texture: CompressedImage,
    pub uv_coordinates: Vec<UVCoordinate>,
    pub text: String,
    pub mesh_resource: String,
    pub mesh_file: MeshFile,
    pub mesh_use_embedded_materials: bool,
}
ros_message!(Marker, "visualization_msgs", "Marker");

impl Marker {
    pub const ARROW: i32 = 0;
    pub const CUBE: i32 = 1;
    pub const LINE_STRIP: i32 = 4;
    pub const TRIANGLE_LIST: i32 = 11;
    pub const ADD: i32 = 0;
}

/// `visualization_msgs/msg/MarkerArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MarkerArray {
    pub markers: Vec<Marker>,
}
ros_message!(MarkerArray, "visualization_msgs", "MarkerArray");

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}
ros_message!(KeyValue, "diagnostic_msgs", "KeyValue");

/// `diagnostic_msgs/msg/DiagnosticStatus`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// One of the level constants (`byte` on the wire).
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}
ros_message!(DiagnosticStatus, "diagnostic_msgs", "DiagnosticStatus");

impl DiagnosticStatus {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
}

/// `diagnostic_msgs/msg/DiagnosticArray`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}
ros_message!(DiagnosticArray, "diagnostic_msgs", "DiagnosticArray");
