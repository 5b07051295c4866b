//! A twisted strip's state reaches every output as a 3-D pose.
//!
//! The state is written by hand: a straight strip along x, nodes at
//! `x_i = i L / n`, lifted to `z_i = c x_i^2` (out of the plane), its
//! sections turned about the beam's axis by a uniform twist,
//! `phi_i = kappa x_i`: the quaternion `(cos(phi/2), sin(phi/2), 0, 0)`.
//! Oracles are closed forms written here: a rotation by phi about x takes
//! the section's 3-axis to `(0, -sin phi, cos phi)`, so the ribbon's
//! edges are `p_i -/+ (w/2) (0, -sin phi_i, cos phi_i)`; `/boom/shape`,
//! `/boom/tip_pose` and `/tf` carry the nodes' positions and quaternions
//! as given; `BoomState` carries them and the lateral resultants field by
//! field. The tolerance, 1e-15 m on edge points of size ~1 m, is a few
//! rounding errors of the quaternion's products (the closed form uses
//! sin and cos of phi, the code the quaternion's entries).

use boomsim::core::{
    ElementForces, ElementOutOfPlane, NodeOutOfPlane, NodePose, OutOfPlane, ReactionOutOfPlane,
    SectionRotation, Snapshot, TipState,
};
use boomsim::wire::markers::{markers, MarkerStyle};
use boomsim::wire::{boom_state, shape_path, tip_pose, tip_transform, Marker, StepMessages};

const ELEMENTS: usize = 8;
const LENGTH: f64 = 1.2;
/// Twist rate [rad/m]: a half turn over the strip and a bit.
const KAPPA: f64 = 3.0;
/// Lift out of the plane, z = C x^2 [1/m].
const C: f64 = 0.05;

fn x(i: usize) -> f64 {
    i as f64 * LENGTH / ELEMENTS as f64
}

fn twist(i: usize) -> f64 {
    KAPPA * x(i)
}

fn twisted() -> Snapshot {
    let rotation = |i: usize| {
        let half = 0.5 * twist(i);
        SectionRotation {
            w: half.cos(),
            x: half.sin(),
            y: 0.0,
            z: 0.0,
        }
    };
    let n = ELEMENTS;
    Snapshot {
        time: 0.75,
        deployed_length: LENGTH,
        nodes: (0..=n)
            .map(|i| NodePose {
                x: x(i),
                y: 0.0,
                theta: 0.0,
            })
            .collect(),
        elements: vec![ElementForces::default(); n],
        tip: TipState {
            x: LENGTH,
            ..Default::default()
        },
        out_of_plane: Some(OutOfPlane {
            nodes: (0..=n)
                .map(|i| NodeOutOfPlane {
                    z: C * x(i) * x(i),
                    rotation: rotation(i),
                })
                .collect(),
            elements: (0..n)
                .map(|e| ElementOutOfPlane {
                    lateral_shear_force: 1.0 + e as f64,
                    torsional_moment: 0.25,
                    lateral_bending_moment: -0.5 * e as f64,
                })
                .collect(),
            reaction: ReactionOutOfPlane {
                lateral_force: 3.0,
                torsional_moment: 0.25,
                lateral_moment: -7.0,
            },
        }),
        ..Default::default()
    }
}

fn close(a: [f64; 3], b: [f64; 3]) -> bool {
    a.iter().zip(&b).all(|(p, q)| (p - q).abs() < 1e-15)
}

#[test]
fn the_ribbon_of_a_twisted_strip_has_its_edges_where_the_twist_puts_them() {
    let snap = twisted();
    let width = 0.04;
    let m = markers(
        &snap,
        &MarkerStyle {
            section_width: width,
        },
    );
    let ribbon = m
        .markers
        .iter()
        .find(|m| m.r#type == Marker::TRIANGLE_LIST)
        .expect("a TRIANGLE_LIST ribbon");
    assert_eq!(ribbon.points.len(), 6 * ELEMENTS);
    assert!(ribbon.colors.is_empty(), "one colour for the ribbon");
    let edge = |i: usize, sign: f64| {
        let (s, c) = twist(i).sin_cos();
        let h = 0.5 * width;
        [x(i), -sign * h * s, C * x(i) * x(i) + sign * h * c]
    };
    for e in 0..ELEMENTS {
        let want = [
            edge(e, -1.0),
            edge(e, 1.0),
            edge(e + 1, -1.0),
            edge(e, 1.0),
            edge(e + 1, 1.0),
            edge(e + 1, -1.0),
        ];
        for (k, (p, w)) in ribbon.points[6 * e..6 * e + 6].iter().zip(want).enumerate() {
            assert!(
                close([p.x, p.y, p.z], w),
                "element {e}, point {k}: {p:?} vs {w:?}"
            );
        }
    }
    // The ribbon's width is the section's everywhere; the strip turns
    // through KAPPA L about its axis (its far edge is no longer along z).
    let (l, r) = (
        &ribbon.points[6 * ELEMENTS - 2],
        &ribbon.points[6 * ELEMENTS - 1],
    );
    let span = ((r.x - l.x).powi(2) + (r.y - l.y).powi(2) + (r.z - l.z).powi(2)).sqrt();
    assert!((span - width).abs() < 1e-15, "{span}");
    // The beam line and the tip arrow are at the 3-D positions.
    let beam = &m.markers[0];
    assert_eq!(beam.points[ELEMENTS].z, C * LENGTH * LENGTH);
    let arrow = m
        .markers
        .iter()
        .find(|m| m.r#type == Marker::ARROW)
        .unwrap();
    assert_eq!(arrow.pose.position.z, C * LENGTH * LENGTH);
    assert_eq!(arrow.pose.orientation.x, (0.5 * twist(ELEMENTS)).sin());
}

#[test]
fn shape_tip_pose_and_tf_carry_the_node_quaternions_and_z() {
    let snap = twisted();
    let path = shape_path(&snap);
    for (i, p) in path.poses.iter().enumerate() {
        let half = 0.5 * twist(i);
        let q = p.pose.orientation;
        assert_eq!(
            (q.w, q.x, q.y, q.z),
            (half.cos(), half.sin(), 0.0, 0.0),
            "{i}"
        );
        assert_eq!(p.pose.position.z, C * x(i) * x(i), "{i}");
    }
    let half = 0.5 * twist(ELEMENTS);
    let tip = tip_pose(&snap).pose;
    assert_eq!(
        (tip.orientation.w, tip.orientation.x),
        (half.cos(), half.sin())
    );
    assert_eq!(
        [tip.position.x, tip.position.y, tip.position.z],
        [LENGTH, 0.0, C * LENGTH * LENGTH]
    );
    let tf = &tip_transform(&snap).transforms[0].transform;
    assert_eq!(tf.rotation, tip.orientation);
    assert_eq!(tf.translation.z, tip.position.z);
    // The kept set of a step, refilled, says the same.
    let set = StepMessages::of(&snap);
    assert_eq!(set.shape, path);
    assert_eq!(set.tf, tip_transform(&snap));
}

#[test]
fn boom_state_carries_the_3d_fields_field_by_field() {
    let snap = twisted();
    let s = boom_state(&snap);
    let n = ELEMENTS + 1;
    assert_eq!(s.z, (0..n).map(|i| C * x(i) * x(i)).collect::<Vec<_>>());
    assert_eq!(
        s.qw,
        (0..n).map(|i| (0.5 * twist(i)).cos()).collect::<Vec<_>>()
    );
    assert_eq!(
        s.qx,
        (0..n).map(|i| (0.5 * twist(i)).sin()).collect::<Vec<_>>()
    );
    assert_eq!((s.qy, s.qz), (vec![0.0; n], vec![0.0; n]));
    assert_eq!(
        s.lateral_shear_force,
        (0..ELEMENTS).map(|e| 1.0 + e as f64).collect::<Vec<_>>()
    );
    assert_eq!(s.torsional_moment, vec![0.25; ELEMENTS]);
    assert_eq!(
        s.lateral_bending_moment,
        (0..ELEMENTS).map(|e| -0.5 * e as f64).collect::<Vec<_>>()
    );
    assert_eq!(
        (
            s.reaction_lateral_force,
            s.reaction_torsional_moment,
            s.reaction_lateral_moment
        ),
        (3.0, 0.25, -7.0)
    );
}

/// The planar model fills the 3-D fields with its closed form: z = 0,
/// qw = cos(theta/2), qz = sin(theta/2), zero lateral terms; the
/// numerical dissipation of the energy balance is carried.
#[test]
fn a_planar_run_fills_the_3d_fields_with_the_rotation_about_z() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/default.toml");
    let cfg = boomsim::config::load(
        Some(&path),
        &[
            "solver.elements=6".into(),
            "solver.high_frequency_dissipation=0.5".into(),
        ],
    )
    .unwrap();
    let mut sim = boomsim::core::Simulation::new(cfg.params).unwrap();
    for _ in 0..20 {
        sim.step().unwrap();
    }
    let snap = sim.snapshot();
    assert!(snap.out_of_plane.is_none());
    let s = boom_state(&snap);
    for (i, t) in s.theta.iter().enumerate() {
        assert_eq!(
            (s.qw[i], s.qx[i], s.qy[i], s.qz[i]),
            ((0.5 * t).cos(), 0.0, 0.0, (0.5 * t).sin())
        );
    }
    assert!(s.theta.iter().any(|t| *t != 0.0), "a bent boom");
    assert_eq!(s.z, vec![0.0; 7]);
    assert_eq!(s.torsional_moment, vec![0.0; 6]);
    assert_eq!(
        s.numerical_dissipation,
        snap.energy_balance.numerical_dissipation
    );
    assert!(s.numerical_dissipation > 0.0, "{}", s.numerical_dissipation);
}
