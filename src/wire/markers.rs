//! `/boom/markers` (`visualization_msgs/MarkerArray`) and `/joint_states`
//! (`sensor_msgs/JointState`) of a snapshot.
//!
//! # Markers
//! Four markers in namespace `boom`, in the frame positions are given in
//! (`boom_base`, or `boom_hub` on a turning base), stamped with simulated
//! time, lifetime 0 (kept until replaced), every pose the full 3-D one
//! (position and section quaternion, [`Snapshot::node_rotation`]):
//!
//! * id 0, `LINE_STRIP`: the beam, one point per node, root first, the line
//!   as wide as the section ([`MarkerStyle::section_width`]), each point
//!   coloured by the bending moment there;
//! * id 1, `CUBE`: the guide, a block `4w x 2w x 2w` (w the section
//!   width) ending at the root node and aligned with the root section;
//! * id 2, `ARROW`: the tip, at the tip pose, pointing along the tip
//!   section's tangent, `4w` long;
//! * id 3, `TRIANGLE_LIST`: the strip as a ribbon, so that a twist shows.
//!   At node i (position `p_i`, section axes `e1, e2, e3` of its
//!   quaternion) the ribbon's edges are `p_i -/+ (w/2) e3_i`, the section's
//!   width along its 3-axis (out of the plane of bending, as the default
//!   strip's width is); element i (nodes i, i + 1) is the quad of those
//!   four points as two triangles, `(l_i, r_i, l_i+1)` and
//!   `(r_i, r_i+1, l_i+1)` (`l` the `-` edge, `r` the `+` edge): six
//!   points per element (144 bytes on the wire), in one colour, the
//!   beam line's grey at 60 % opacity over the line's moment colours (no
//!   colour per point: that would add 96 bytes per element to every
//!   published step). A planar boom's ribbon stands across the plane, of
//!   constant width; a section turned by phi about the beam's axis turns
//!   its edges by phi about it.
//!
//! **Colour scale.** A node's moment is the mean of the bending moments of
//! the elements that meet there (the element's own at the root and the
//! tip), divided by the largest |bending moment| over the beam at that
//! instant: `s in [-1, 1]`. `s = 0` is grey `(0.55, 0.55, 0.55)`, `s = +1`
//! red `(0.85, 0.10, 0.10)`, `s = -1` blue `(0.10, 0.30, 0.90)`, linear in
//! between; the sign is that of `BoomState.bending_moment`. A beam without
//! moment (straight, no gravity) is all grey. The scale is relative: it
//! shows where the beam is loaded, not how much (`BoomState` and the
//! Foxglove plots give the values).
//!
//! # Joint state
//! One prismatic joint `boom_deploy`: position = deployed length \[m\],
//! velocity = applied speed \[m/s\], effort = the axial drive force at the
//! guide \[N\] (`GuideReaction::axial_force`, the guide's force on the beam
//! along the guide averaged over the last step: positive pushes the boom
//! out; it includes the momentum flux of the material pushed out, zero
//! after release). Header frame empty, as `joint_state_publisher` leaves it.

use crate::core::Snapshot;

use super::convert::{pose, position_frame, tip_section_pose};
use super::msgs::{ColorRGBA, JointState, Marker, MarkerArray, Point, Time, Vector3};

/// The joint name on `/joint_states`.
pub const DEPLOY_JOINT: &str = "boom_deploy";
/// The marker namespace.
pub const MARKER_NS: &str = "boom";
/// The default section width \[m\]: the 25 mm strip of `config/default.toml`.
pub const DEFAULT_SECTION_WIDTH: f64 = 0.025;

/// How the markers are drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarkerStyle {
    /// The width of the beam's section \[m\]: the line width of the beam and
    /// the size unit of the guide and tip markers.
    pub section_width: f64,
}

impl Default for MarkerStyle {
    fn default() -> Self {
        MarkerStyle {
            section_width: DEFAULT_SECTION_WIDTH,
        }
    }
}

const ZERO: [f32; 3] = [0.55, 0.55, 0.55];
const POSITIVE: [f32; 3] = [0.85, 0.10, 0.10];
const NEGATIVE: [f32; 3] = [0.10, 0.30, 0.90];

/// The colour of a relative moment `s` (clamped to [-1, 1]; see the
/// module docs).
pub fn moment_colour(s: f64) -> ColorRGBA {
    let s = if s.is_nan() { 0.0 } else { s.clamp(-1.0, 1.0) };
    let end = if s >= 0.0 { POSITIVE } else { NEGATIVE };
    let t = s.abs() as f32;
    let c = |i: usize| (1.0 - t) * ZERO[i] + t * end[i];
    ColorRGBA {
        r: c(0),
        g: c(1),
        b: c(2),
        a: 1.0,
    }
}

fn set_text(dst: &mut String, text: &str) {
    if dst != text {
        dst.clear();
        dst.push_str(text);
    }
}

/// A colour from its red, green, blue and alpha in [0, 1].
const fn rgba(r: f32, g: f32, b: f32, a: f32) -> ColorRGBA {
    ColorRGBA { r, g, b, a }
}

/// Sets a marker's scale (its meaning depends on the type) and colour.
fn set_look(m: &mut Marker, [x, y, z]: [f64; 3], color: ColorRGBA) {
    m.scale = Vector3 { x, y, z };
    m.color = color;
}

fn set_header(m: &mut Marker, stamp: Time, frame: &str, id: i32, kind: i32) {
    m.header.stamp = stamp;
    set_text(&mut m.header.frame_id, frame);
    set_text(&mut m.ns, MARKER_NS);
    m.id = id;
    m.r#type = kind;
    m.action = Marker::ADD;
}

/// Refills `out` with the markers of `snap` (no allocation once its arrays
/// have the node count).
pub fn fill_markers(snap: &Snapshot, style: &MarkerStyle, out: &mut MarkerArray) {
    let stamp = Time::from_seconds(snap.time);
    let frame = position_frame(snap);
    let w = style.section_width;
    out.markers.resize_with(4, Marker::default);
    let [beam, guide, tip, ribbon] = &mut out.markers[..] else {
        unreachable!("four markers")
    };

    set_header(beam, stamp, frame, 0, Marker::LINE_STRIP);
    beam.pose = Default::default();
    // A LINE_STRIP's scale.x is its width.
    set_look(beam, [w, 0.0, 0.0], moment_colour(0.0));
    beam.points.clear();
    beam.points.extend((0..snap.nodes.len()).map(|i| {
        let [x, y, z] = snap.node_position(i);
        Point { x, y, z }
    }));
    let moments = &snap.elements;
    let largest = moments
        .iter()
        .map(|e| e.bending_moment.abs())
        .fold(0.0, f64::max);
    let last = moments.len().saturating_sub(1);
    beam.colors.clear();
    beam.colors.extend((0..snap.nodes.len()).map(|i| {
        let at = |e: usize| moments.get(e.min(last)).map_or(0.0, |e| e.bending_moment);
        let m = if i == 0 {
            at(0)
        } else if i > last {
            at(last)
        } else {
            0.5 * (at(i - 1) + at(i))
        };
        moment_colour(if largest > 0.0 { m / largest } else { 0.0 })
    }));

    set_header(guide, stamp, frame, 1, Marker::CUBE);
    guide.pose = if snap.nodes.is_empty() {
        Default::default()
    } else {
        let (root, rotation) = (snap.node_position(0), snap.node_rotation(0));
        let normal = rotation.axis(0);
        pose([0, 1, 2].map(|k| root[k] - 2.0 * w * normal[k]), rotation)
    };
    set_look(
        guide,
        [4.0 * w, 2.0 * w, 2.0 * w],
        rgba(0.3, 0.3, 0.35, 0.8),
    );

    set_header(tip, stamp, frame, 2, Marker::ARROW);
    tip.pose = tip_section_pose(snap);
    set_look(tip, [4.0 * w, 0.5 * w, w], rgba(0.95, 0.65, 0.1, 1.0));

    set_header(ribbon, stamp, frame, 3, Marker::TRIANGLE_LIST);
    fill_ribbon(snap, w, ribbon);
}

/// The ribbon of the section's width along each section's 3-axis (see the
/// module docs).
fn fill_ribbon(snap: &Snapshot, w: f64, ribbon: &mut Marker) {
    ribbon.pose = Default::default();
    // A TRIANGLE_LIST's scale multiplies its points: 1 keeps them.
    let colour = ColorRGBA {
        a: 0.6,
        ..moment_colour(0.0)
    };
    set_look(ribbon, [1.0, 1.0, 1.0], colour);
    ribbon.points.clear();
    ribbon.colors.clear();
    let edges = |i: usize| {
        let (p, e3) = (snap.node_position(i), snap.node_rotation(i).axis(2));
        let at = |sign: f64| {
            let [x, y, z] = [0, 1, 2].map(|k| p[k] + sign * 0.5 * w * e3[k]);
            Point { x, y, z }
        };
        (at(-1.0), at(1.0))
    };
    for i in 1..snap.nodes.len() {
        let ((l0, r0), (l1, r1)) = (edges(i - 1), edges(i));
        ribbon.points.extend([l0, r0, l1, r0, r1, l1]);
    }
}

/// `/boom/markers` of `snap`.
pub fn markers(snap: &Snapshot, style: &MarkerStyle) -> MarkerArray {
    let mut out = MarkerArray::default();
    fill_markers(snap, style, &mut out);
    out
}

/// Refills `out` with the joint state of `snap` (see the module docs).
pub fn fill_joint_state(snap: &Snapshot, out: &mut JointState) {
    out.header.stamp = Time::from_seconds(snap.time);
    out.header.frame_id.clear();
    if out.name.len() != 1 {
        out.name = vec![DEPLOY_JOINT.to_owned()];
    } else {
        set_text(&mut out.name[0], DEPLOY_JOINT);
    }
    let one = |v: &mut Vec<f64>, x: f64| {
        v.clear();
        v.push(x);
    };
    one(&mut out.position, snap.deployed_length);
    one(&mut out.velocity, snap.applied_speed);
    one(&mut out.effort, snap.reaction.axial_force);
}

/// `/joint_states` of `snap`.
pub fn joint_state(snap: &Snapshot) -> JointState {
    let mut out = JointState::default();
    fill_joint_state(snap, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::{ElementForces, GuideReaction, NodePose};

    fn snap() -> Snapshot {
        let node = |x: f64| NodePose {
            x,
            y: -0.1 * x * x,
            theta: -0.2 * x,
        };
        let el = |m: f64| ElementForces {
            bending_moment: m,
            ..Default::default()
        };
        Snapshot {
            time: 0.5,
            deployed_length: 2.0,
            applied_speed: 0.05,
            nodes: vec![node(0.0), node(1.0), node(2.0)],
            elements: vec![el(-4.0), el(2.0)],
            tip: crate::core::TipState {
                x: 2.0,
                y: -0.4,
                theta: -0.4,
                ..Default::default()
            },
            reaction: GuideReaction {
                axial_force: 3.5,
                ..Default::default()
            },
            ..Default::default()
        }
    }

    #[test]
    fn the_colour_scale_runs_grey_to_red_and_blue() {
        assert_eq!(moment_colour(0.0).r, 0.55);
        assert_eq!((moment_colour(1.0).r, moment_colour(1.0).b), (0.85, 0.10));
        assert_eq!((moment_colour(-5.0).r, moment_colour(-5.0).b), (0.10, 0.90));
        assert_eq!(moment_colour(f64::NAN), moment_colour(0.0));
    }

    #[test]
    fn the_beam_has_a_point_and_a_colour_per_node_coloured_by_moment() {
        let m = markers(&snap(), &MarkerStyle::default());
        let beam = &m.markers[0];
        assert_eq!(beam.r#type, Marker::LINE_STRIP);
        assert_eq!(beam.points.len(), 3);
        assert_eq!(beam.points[2].y, -0.4);
        assert_eq!(beam.scale.x, DEFAULT_SECTION_WIDTH);
        // Root: -4/4 (blue); middle (-4+2)/2/4 = -0.25; tip 2/4 = 0.5.
        assert_eq!(beam.colors[0], moment_colour(-1.0));
        assert_eq!(beam.colors[1], moment_colour(-0.25));
        assert_eq!(beam.colors[2], moment_colour(0.5));
        assert_eq!(m.markers[1].r#type, Marker::CUBE);
        assert_eq!(m.markers[2].r#type, Marker::ARROW);
        assert_eq!(m.markers[2].pose.position.x, 2.0);
    }

    #[test]
    fn the_joint_is_the_deployed_length_driven_by_the_axial_force() {
        let j = joint_state(&snap());
        assert_eq!(j.name, [DEPLOY_JOINT]);
        assert_eq!(
            (j.position[0], j.velocity[0], j.effort[0]),
            (2.0, 0.05, 3.5)
        );
        assert_eq!(j.header.stamp.nanosec, 500_000_000);
    }
}
