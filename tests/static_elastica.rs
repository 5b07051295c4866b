//! Static cantilever under its own weight, and the full-circle roll-up.
//!
//! Oracles, all written here and sharing no code with `src/`:
//! * the inextensible heavy elastica `theta'' = mu (1 - s) cos theta`
//!   (angle counter-clockwise, so the beam droops to negative theta),
//!   `theta(0) = 0`, `theta'(1) = 0`, solved by shooting on `theta'(0)` with
//!   continuation in mu (a shot straight at mu = 50 can land on looped
//!   spurious roots);
//! * its extensible, shear-deformable version with the same EA, GA, EI:
//!   the internal force is known in closed form, `F(s) = m g (L - s)`, and the
//!   convected-frame constitutive law `N = EA eps` along the chord,
//!   `Q = GA gamma` with `gamma` the angle from the section normal to the
//!   tangent, gives `r' = (1 + eps) a1(theta + gamma)`, `M' = -Q`;
//! * a tip moment `2 pi EI / L` bends a beam into a closed circle.
//!
//! Tolerances: the published elastica tip is given to 4 digits; the finite
//! elements must converge at second order (observed order within 1.8-2.3),
//! and be within 0.2 % of L at 32 elements as the issue requires.

// Index loops read like the equations they implement.
#![allow(clippy::needless_range_loop)]

use boomsim::core::{solve_static, BeamParams, StaticLoad, StaticProblem};

/// Paper example 1 in SI (see config/paper-ex1-nu100.toml).
fn paper_beam() -> (BeamParams, f64) {
    let ea = 939.0 * 4.44822;
    let ei = 0.7825 * 4.44822 * 0.0254f64.powi(2);
    let length: f64 = 11.0 * 0.0254;
    let m = 50.0 * ei / (9.80665 * length.powi(3));
    (
        BeamParams {
            axial_stiffness: ea,
            shear_stiffness: 450.0 * 4.44822,
            bending_stiffness: ei,
            mass_per_length: m,
            rotary_inertia_per_length: m * ei / ea,
            damping_time: 0.0,
        },
        length,
    )
}

/// Integrates the cantilever ODE from the root with initial moment `m0`;
/// returns (x, y, theta, M) at the tip. `axial`/`shear` = None means
/// inextensible / shear-rigid.
#[allow(clippy::too_many_arguments)]
fn shoot(
    m0: f64,
    length: f64,
    ei: f64,
    weight_per_length: f64,
    axial: Option<f64>,
    shear: Option<f64>,
    steps: usize,
) -> [f64; 4] {
    // State: x, y, theta, M.
    let rhs = |s: f64, z: [f64; 4]| -> [f64; 4] {
        let theta = z[2];
        // Force of the outer part on the inner one: (0, -w (L - s)).
        let fy = -weight_per_length * (length - s);
        // Solve for the shear angle gamma by fixed point (gamma is tiny).
        let mut gamma = 0.0;
        let mut eps = 0.0;
        let mut q = 0.0;
        for _ in 0..50 {
            let beta = theta + gamma;
            let (sb, cb) = beta.sin_cos();
            // a1 = (cb, sb), a2 = (-sb, cb); F = (0, fy).
            let f_a1 = fy * sb;
            let f_a2 = fy * cb;
            eps = axial.map_or(0.0, |ea| f_a1 / ea);
            q = (1.0 + eps) * f_a2;
            let new_gamma = shear.map_or(0.0, |ga| q / ga);
            if (new_gamma - gamma).abs() < 1e-16 {
                gamma = new_gamma;
                break;
            }
            gamma = new_gamma;
        }
        let beta = theta + gamma;
        [
            (1.0 + eps) * beta.cos(),
            (1.0 + eps) * beta.sin(),
            z[3] / ei,
            -q,
        ]
    };
    let ds = length / steps as f64;
    let mut z = [0.0, 0.0, 0.0, m0];
    for i in 0..steps {
        let s = i as f64 * ds;
        let k1 = rhs(s, z);
        let k2 = rhs(s + 0.5 * ds, add(z, k1, 0.5 * ds));
        let k3 = rhs(s + 0.5 * ds, add(z, k2, 0.5 * ds));
        let k4 = rhs(s + ds, add(z, k3, ds));
        for j in 0..4 {
            z[j] += ds / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        }
    }
    z
}

fn add(z: [f64; 4], k: [f64; 4], h: f64) -> [f64; 4] {
    [
        z[0] + h * k[0],
        z[1] + h * k[1],
        z[2] + h * k[2],
        z[3] + h * k[3],
    ]
}

/// Tip (x, y, theta) of the heavy cantilever by shooting on the root moment
/// (free tip: M(L) = 0), continued from a small weight up to the target.
fn heavy_cantilever(
    length: f64,
    ei: f64,
    weight: f64,
    axial: Option<f64>,
    shear: Option<f64>,
) -> [f64; 3] {
    let steps = 4000;
    let stages = 50;
    // Small-weight guess: M(0) = -w L^2 / 2.
    let mut m0 = -weight / stages as f64 * length * length / 2.0;
    for stage in 1..=stages {
        let w = weight * stage as f64 / stages as f64;
        // Secant iteration on M_tip(m0) = 0.
        let mut a = m0;
        let mut b = m0 * 1.01;
        let mut fa = shoot(a, length, ei, w, axial, shear, steps)[3];
        let mut fb = shoot(b, length, ei, w, axial, shear, steps)[3];
        for _ in 0..60 {
            if fb.abs() < 1e-14 * weight * length * length {
                break;
            }
            let c = b - fb * (b - a) / (fb - fa);
            a = b;
            fa = fb;
            b = c;
            fb = shoot(b, length, ei, w, axial, shear, steps)[3];
        }
        m0 = b;
    }
    let z = shoot(m0, length, ei, weight, axial, shear, steps);
    [z[0], z[1], z[2]]
}

fn fe_tip(beam: &BeamParams, length: f64, elements: usize, gravity: f64) -> [f64; 3] {
    let sol = solve_static(&StaticProblem {
        beam: beam.clone(),
        length,
        elements,
        load: StaticLoad {
            gravity: [0.0, -gravity],
            tip_force: [0.0; 2],
            tip_moment: 0.0,
        },
        tolerance: 1e-10,
        max_iterations: 30,
    })
    .unwrap_or_else(|e| panic!("static solve: {e}"));
    let t = sol.tip();
    [t.x, t.y, t.theta]
}

#[test]
fn inextensible_elastica_reference_matches_published_tips() {
    // Independent check of the reference itself against the values.
    for (mu, x, y) in [(50.0, 0.2450, -0.9079), (5.0, 0.8467, -0.4959)] {
        let tip = heavy_cantilever(1.0, 1.0, mu, None, None);
        assert!((tip[0] - x).abs() < 1e-4, "mu {mu}: x {}", tip[0]);
        assert!((tip[1] - y).abs() < 1e-4, "mu {mu}: y {}", tip[1]);
        if mu == 50.0 {
            assert!(
                (tip[2].to_degrees() + 87.5).abs() < 0.1,
                "{}",
                tip[2].to_degrees()
            );
        }
    }
}

#[test]
fn paper_static_shape_converges_at_second_order_to_extensible_elastica() {
    let (beam, length) = paper_beam();
    let g = 9.80665;
    let reference = heavy_cantilever(
        length,
        beam.bending_stiffness,
        beam.mass_per_length * g,
        Some(beam.axial_stiffness),
        Some(beam.shear_stiffness),
    );
    let inextensible = heavy_cantilever(
        length,
        beam.bending_stiffness,
        beam.mass_per_length * g,
        None,
        None,
    );
    println!(
        "reference tip / L: extensible-shear ({:.5}, {:.5}), inextensible ({:.5}, {:.5})",
        reference[0] / length,
        reference[1] / length,
        inextensible[0] / length,
        inextensible[1] / length
    );
    // Extension under the hanging weight and shear both add deflection: the
    // extensible, shear-deformable beam hangs slightly *lower* than the
    // elastica. (The paper reports the opposite against Ref. 21; with its
    // stated rhoA, 1.29 times lighter than mu = 50 implies, its beam is
    // simply lighter: formulation notes, Sec. 6.)
    assert!(reference[1] < inextensible[1]);

    let mut errors = Vec::new();
    for n in [8, 16, 32, 64] {
        let tip = fe_tip(&beam, length, n, g);
        let err = ((tip[0] - reference[0]).powi(2) + (tip[1] - reference[1]).powi(2)).sqrt();
        println!(
            "n = {n:3}: tip/L ({:.5}, {:.5}), error/L {:.3e}",
            tip[0] / length,
            tip[1] / length,
            err / length
        );
        if n == 32 {
            assert!(
                err / length < 0.002,
                "32 elements: error {:.3e} L",
                err / length
            );
        }
        errors.push(err);
    }
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        println!("observed order {order:.3}");
        assert!((1.8..2.3).contains(&order), "order {order}");
    }
}

#[test]
fn stiff_beam_matches_its_extensible_reference_too() {
    // Example 2 (E x 10, mu = 5): a moderate deflection.
    let (mut beam, length) = paper_beam();
    beam.axial_stiffness *= 10.0;
    beam.shear_stiffness *= 10.0;
    beam.bending_stiffness *= 10.0;
    let g = 9.80665;
    let reference = heavy_cantilever(
        length,
        beam.bending_stiffness,
        beam.mass_per_length * g,
        Some(beam.axial_stiffness),
        Some(beam.shear_stiffness),
    );
    let tip = fe_tip(&beam, length, 32, g);
    let err = ((tip[0] - reference[0]).powi(2) + (tip[1] - reference[1]).powi(2)).sqrt();
    assert!(err / length < 0.002, "error {:.3e} L", err / length);
    // And near the inextensible value of the issue, x/L = 0.8467, y/L = -0.4959.
    assert!((reference[0] / length - 0.8467).abs() < 2e-3);
    assert!((reference[1] / length + 0.4959).abs() < 2e-3);
}

#[test]
fn small_load_tip_deflection_is_wl4_over_8ei() {
    let (beam, length) = paper_beam();
    let g = 1e-4;
    let tip = fe_tip(&beam, length, 32, g);
    let linear = -beam.mass_per_length * g * length.powi(4) / (8.0 * beam.bending_stiffness);
    // Timoshenko shear adds w L^2 / (2 GA), about 1e-5 relative here.
    assert!(
        (tip[1] / linear - 1.0).abs() < 2e-3,
        "{} vs {}",
        tip[1],
        linear
    );
}

#[test]
fn tip_moment_two_pi_rolls_beam_into_full_circle() {
    let (beam, length) = paper_beam();
    for n in [8, 24] {
        let sol = solve_static(&StaticProblem {
            beam: beam.clone(),
            length,
            elements: n,
            load: StaticLoad {
                gravity: [0.0, 0.0],
                tip_force: [0.0; 2],
                tip_moment: 2.0 * std::f64::consts::PI * beam.bending_stiffness / length,
            },
            tolerance: 1e-10,
            max_iterations: 30,
        })
        .unwrap_or_else(|e| panic!("static solve: {e}"));
        let tip = sol.tip();
        println!(
            "n = {n}: tip ({:.3e}, {:.3e}), theta {:.6}",
            tip.x, tip.y, tip.theta
        );
        assert!(
            tip.x.hypot(tip.y) < 1e-9 * length,
            "tip not back at the root: {tip:?}"
        );
        assert!((tip.theta - 2.0 * std::f64::consts::PI).abs() < 1e-9);
        // Pure bending: no axial or shear force anywhere.
        for e in &sol.elements {
            assert!(
                e.axial_force.abs() < 1e-9 && e.shear_force.abs() < 1e-9,
                "{e:?}"
            );
        }
        // The nodes are the vertices of a regular polygon with sides l,
        // tangent to the x axis at the root: circumradius
        // R_n = l / (2 sin(pi / n)), centre (0, R_n).
        let rn = length / n as f64 / (2.0 * (std::f64::consts::PI / n as f64).sin());
        for node in &sol.nodes {
            let r = node.x.hypot(node.y - rn);
            assert!((r - rn).abs() < 1e-9 * length, "{r} vs {rn}");
        }
    }
}
