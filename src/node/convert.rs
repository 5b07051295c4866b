//! Snapshots to ROS messages: pure functions, no DDS.
//!
//! Frames: `boom_base` sits at the guide exit (the root at the origin, x
//! along the guide, y "up" in the plane of motion, z out of the plane);
//! `boom_tip` is the tip cross-section, its x axis along the beam tangent.
//! A plane rotation theta about z is the quaternion (0, 0, sin(theta/2),
//! cos(theta/2)).

use crate::core::Snapshot;

use super::driver::CommandStats;
use super::wire_tmp as wire;

pub const BASE_FRAME: &str = "boom_base";
pub const TIP_FRAME: &str = "boom_tip";

/// Simulated seconds to `builtin_interfaces/Time` (rounded to the
/// nanosecond; negative or non-finite times clamp to zero).
pub fn stamp(t: f64) -> wire::Time {
    if !(t.is_finite() && t > 0.0) {
        return wire::Time::default();
    }
    let total_ns = (t * 1e9).round();
    let sec = (total_ns / 1e9).floor();
    let nanosec = (total_ns - sec * 1e9) as u32;
    wire::Time {
        sec: sec.min(f64::from(i32::MAX)) as i32,
        nanosec: nanosec.min(999_999_999),
    }
}

fn yaw(theta: f64) -> wire::Quaternion {
    let (s, c) = (0.5 * theta).sin_cos();
    wire::Quaternion {
        x: 0.0,
        y: 0.0,
        z: s,
        w: c,
    }
}

fn header(t: f64) -> wire::Header {
    wire::Header {
        stamp: stamp(t),
        frame_id: BASE_FRAME.to_owned(),
    }
}

fn pose(x: f64, y: f64, theta: f64) -> wire::Pose {
    wire::Pose {
        position: wire::Point { x, y, z: 0.0 },
        orientation: yaw(theta),
    }
}

pub fn clock(s: &Snapshot) -> wire::Clock {
    wire::Clock {
        clock: stamp(s.time),
    }
}

pub fn tip_pose(s: &Snapshot) -> wire::PoseStamped {
    wire::PoseStamped {
        header: header(s.time),
        pose: pose(s.tip.x, s.tip.y, s.tip.theta),
    }
}

/// The nodes of the beam, root first, as a path in `boom_base`.
pub fn shape(s: &Snapshot) -> wire::Path {
    wire::Path {
        header: header(s.time),
        poses: s
            .nodes
            .iter()
            .map(|n| wire::PoseStamped {
                header: header(s.time),
                pose: pose(n.x, n.y, n.theta),
            })
            .collect(),
    }
}

pub fn tf(s: &Snapshot) -> wire::TfMessage {
    wire::TfMessage {
        transforms: vec![wire::TransformStamped {
            header: header(s.time),
            child_frame_id: TIP_FRAME.to_owned(),
            transform: wire::Transform {
                translation: wire::Vector3 {
                    x: s.tip.x,
                    y: s.tip.y,
                    z: 0.0,
                },
                rotation: yaw(s.tip.theta),
            },
        }],
    }
}

pub fn state(s: &Snapshot, _stats: &CommandStats) -> wire::BoomState {
    wire::BoomState {
        header: header(s.time),
        step: s.step,
        deployed_length: s.deployed_length,
        applied_speed: s.applied_speed,
        commanded_speed: s.commanded_speed,
        phase: s.phase.code(),
        tip_x: s.tip.x,
        tip_y: s.tip.y,
        tip_theta: s.tip.theta,
        rejected_commands: s.rejected_commands,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_round_to_the_nanosecond_and_carry_into_seconds() {
        assert_eq!(stamp(1.25), wire::Time { sec: 1, nanosec: 250_000_000 });
        assert_eq!(stamp(2.999_999_999_9), wire::Time { sec: 3, nanosec: 0 });
        assert_eq!(stamp(-1.0), wire::Time::default());
        assert_eq!(stamp(f64::NAN), wire::Time::default());
    }

    #[test]
    fn yaw_quaternion_is_unit_and_about_z() {
        let q = yaw(1.0);
        assert!((q.z * q.z + q.w * q.w - 1.0).abs() < 1e-15);
        assert!((2.0 * q.z.atan2(q.w) - 1.0).abs() < 1e-15);
    }
}
