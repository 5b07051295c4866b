//! REP 103/105 frames: the static transform from a world frame to the
//! frame the boom's plane is given in, on `/tf_static`.
//!
//! In `boom_base` the planar model moves in the x-y plane, x along the
//! guide, y "up" (against gravity when `environment.gravity` is `[0,
//! -g]`), z out of the plane, origin at the guide exit; the outputs (tip
//! pose, shape, `/tf`, markers, `BoomState`) carry full 3-D poses in that
//! frame (z = 0 and rotations about z for the planar model). The frame is
//! put upright in the ROS world *through the static transform*, not by
//! rewriting the coordinates of every message:
//!
//! ```text
//!   parent frame (REP 103: z up)           boom_base (the model plane)
//!
//!          z (up)                                 y (model "up")
//!          |                                      |
//!          |   y                                  |
//!          |  /                                   |
//!          | /                                    |
//!          +--------> x  (deploy direction)       +--------> x  (guide)
//!                                                /
//!                                               z (out of the plane)
//!
//!   parent <- boom_base:  x -> x,  y -> z,  z -> -y   (a roll of +90 deg about x)
//! ```
//!
//! So gravity, `-y` in `boom_base`, is `-z` in the parent frame and the
//! boom deploys along the parent's `+x`; a bending of the boom about the
//! model's z (its cross-section angle theta) is a pitch about the parent's
//! `-y`. The rotation is `R = R_z(yaw) R_x(pi/2) R_z(phi)`:
//!
//! * `R_z(phi)`, about the plane's normal, turns the configured gravity
//!   direction `(g_x, g_y)` onto the model's `-y` (`phi = -pi/2 -
//!   atan2(g_y, g_x)`, 0 for the usual `[0, -g]`): with a tilted guide
//!   (gravity not along `-y`) the parent frame still has gravity along
//!   `-z` and the guide is shown tilted. Without gravity `phi = 0`.
//! * `R_x(pi/2)` stands the plane up (the picture above).
//! * `R_z(yaw)` is the mount's heading about the parent's vertical, and the
//!   translation is the mount's position: neither changes where gravity
//!   points (the mount pose, ROS parameters `parent_frame`, `mount_x`,
//!   `mount_y`, `mount_z` \[m\] and `mount_yaw` \[rad\]).
//!
//! The child is the frame positions are given in: `boom_base`, or
//! `boom_hub` on a turning base (whose `/tf` then carries `boom_hub` ->
//! `boom_base`). The message is published once, transient-local with depth
//! 1 (as `tf2_ros::StaticTransformBroadcaster` does), so a late subscriber
//! gets it, and it is written at the start of every recording.

use super::msgs::{Header, Quaternion, TFMessage, Time, Transform, TransformStamped, Vector3};

/// The default parent frame (REP 105's fixed world frame).
pub const DEFAULT_PARENT_FRAME: &str = "world";

/// Where the guide is mounted in the parent frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Mount {
    /// The parent frame of the static transform.
    pub parent_frame: String,
    /// The guide exit in the parent frame \[m\].
    pub position: [f64; 3],
    /// Heading of the deploy direction about the parent's z \[rad\].
    pub yaw: f64,
}

impl Default for Mount {
    /// At the origin of `world`, deploying along its x.
    fn default() -> Self {
        Mount {
            parent_frame: DEFAULT_PARENT_FRAME.to_owned(),
            position: [0.0; 3],
            yaw: 0.0,
        }
    }
}

/// `a b` (apply `b` first).
fn compose(a: Quaternion, b: Quaternion) -> Quaternion {
    Quaternion {
        w: a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
        x: a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
        y: a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
        z: a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
    }
}

/// The orientation of the model plane's frame in the parent frame (see the
/// module docs), for gravity `(g_x, g_y)` \[m/s^2\] in the model plane.
pub fn plane_orientation(gravity: [f64; 2], yaw: f64) -> Quaternion {
    let [gx, gy] = gravity;
    let phi = if gx == 0.0 && gy == 0.0 {
        0.0
    } else {
        -std::f64::consts::FRAC_PI_2 - gy.atan2(gx)
    };
    let half = std::f64::consts::FRAC_PI_4;
    let roll = Quaternion {
        x: half.sin(),
        y: 0.0,
        z: 0.0,
        w: half.cos(),
    };
    compose(
        Quaternion::from_yaw(yaw),
        compose(roll, Quaternion::from_yaw(phi)),
    )
}

/// `/tf_static`: `mount.parent_frame` -> `child` (the position frame),
/// stamped `stamp`.
pub fn tf_static(mount: &Mount, child: &str, gravity: [f64; 2], stamp: Time) -> TFMessage {
    let [x, y, z] = mount.position;
    TFMessage {
        transforms: vec![TransformStamped {
            header: Header {
                stamp,
                frame_id: mount.parent_frame.clone(),
            },
            child_frame_id: child.to_owned(),
            transform: Transform {
                translation: Vector3 { x, y, z },
                rotation: plane_orientation(gravity, mount.yaw),
            },
        }],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `q v q*` by the rotation-matrix formula (independent of `compose`).
    fn rotate(q: Quaternion, v: [f64; 3]) -> [f64; 3] {
        let (w, x, y, z) = (q.w, q.x, q.y, q.z);
        let m = [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - w * z),
                2.0 * (x * z + w * y),
            ],
            [
                2.0 * (x * y + w * z),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - w * x),
            ],
            [
                2.0 * (x * z - w * y),
                2.0 * (y * z + w * x),
                1.0 - 2.0 * (x * x + y * y),
            ],
        ];
        [0, 1, 2].map(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
    }

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(&b).all(|(p, q)| (p - q).abs() < 1e-15)
    }

    #[test]
    fn model_up_is_world_up_and_the_guide_is_world_x() {
        let q = plane_orientation([0.0, -9.81], 0.0);
        assert!(close(rotate(q, [1.0, 0.0, 0.0]), [1.0, 0.0, 0.0]));
        assert!(close(rotate(q, [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]));
        assert!(close(rotate(q, [0.0, 0.0, 1.0]), [0.0, -1.0, 0.0]));
    }

    /// Whatever the gravity direction in the plane and the mount's
    /// heading, gravity points along -z in the parent frame.
    #[test]
    fn gravity_points_down_in_the_parent_frame() {
        for (g, yaw) in [
            ([0.0, -9.81], 0.7),
            ([3.0, -4.0], 0.0),
            ([-1.0, 0.5], -2.0),
            ([0.0, 1.62], 1.0),
        ] {
            let q = plane_orientation(g, yaw);
            let n = (g[0] * g[0] + g[1] * g[1]).sqrt();
            let down = rotate(q, [g[0] / n, g[1] / n, 0.0]);
            assert!(close(down, [0.0, 0.0, -1.0]), "{g:?} {yaw}: {down:?}");
        }
        // A heading turns the deploy direction about the vertical.
        let q = plane_orientation([0.0, -1.0], std::f64::consts::FRAC_PI_2);
        assert!(close(rotate(q, [1.0, 0.0, 0.0]), [0.0, 1.0, 0.0]));
    }

    #[test]
    fn the_static_transform_goes_from_the_mount_frame_to_the_plane() {
        let mount = Mount {
            parent_frame: "odom".into(),
            position: [1.0, 2.0, 3.0],
            yaw: 0.0,
        };
        let tf = tf_static(&mount, "boom_base", [0.0, -9.81], Time::default());
        let t = &tf.transforms[0];
        assert_eq!(
            (t.header.frame_id.as_str(), t.child_frame_id.as_str()),
            ("odom", "boom_base")
        );
        assert_eq!(t.transform.translation.z, 3.0);
    }
}
