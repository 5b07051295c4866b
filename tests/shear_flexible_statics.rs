//! Static shear-flexible cantilever under its own weight: an independent
//! reference solution ("oracle") of the geometrically exact planar beam, and
//! the convergence of the finite-element static solver to it.
//!
//! # The model
//!
//! Reissner (1972), Simo & Vu-Quoc (1986), planar. Reference arclength
//! `s` in `[0, L]`, position `r(s)`, section angle `theta(s)`; the reference
//! state is straight along `+x`. Section-frame strains
//! `(eps, gamma) = R(-theta) r' - e1`, curvature `kappa = theta'`; elastic
//! law `N = EA eps`, `Q = GA gamma`, `M = EI kappa`, with the inertial force
//! resultant `n = R(theta) (N, Q)`. Equilibrium under a dead load `f` per unit
//! reference length (`f = rhoA g`): `n' + f = 0`, `M' + r' x n = 0`; clamped
//! root `r(0) = 0`, `theta(0) = 0`; free tip `n(L) = 0`, `M(L) = 0`.
//!
//! A dead uniform load makes the force resultant explicit,
//! `n(s) = (L - s) f`, and the problem reduces to the initial-value system
//!
//! ```text
//!   (N, Q) = R(-theta) n(s)
//!   r'     = R(theta) (1 + N/EA, Q/GA)
//!   theta' = M / EI
//!   M'     = -(r' x n) = -((1 + N/EA) Q - (Q/GA) N)
//! ```
//!
//! with one unknown, the root moment `M(0)`, fixed by the tip condition
//! `M(L) = 0`. (`r' x n` is evaluated in the section frame, where it is the
//! same number.)
//!
//! # The method (shares nothing with finite elements)
//!
//! Classical fourth-order Runge-Kutta over `[0, L]` in equal steps, and
//! Newton on `M(0)` with the exact derivative of the discrete RK4 map: the
//! variational equations `dtheta_a' = dM_a / EI`,
//! `dM_a' = -(d(r' x n)/dtheta) dtheta_a`, with
//! `d(r' x n)/dtheta = -N + (1/EA - 1/GA) (Q^2 - N^2)` (from
//! `dN/dtheta = Q`, `dQ/dtheta = -N`), integrated alongside by the same RK4
//! (Runge-Kutta methods commute with differentiation, so Newton converges
//! quadratically to the root of the discrete problem). The load is applied
//! by continuation from 0 in equal increments with a secant predictor, so
//! that the shooting follows the natural branch.
//!
//! The oracle is checked here, before anything is compared with it:
//! * tiny load against the linear Timoshenko cantilever,
//!   `v(L) = w L^4 / (8 EI) + w L^2 / (2 GA)`, `theta(L) = -w L^3 / (6 EI)`,
//!   at `GA L^2 / EI` = 5, 20, 100 (the shear term is 80 %, 20 % and 4 % of
//!   the bending term there, so it is really tested);
//! * the beam hanging along `+x` (pure tension) against the exact
//!   `x(L) = L + w L^2 / (2 EA)` at a large load;
//! * the RK4 error against step count (order 4) and step halving at the step
//!   count used (round-off level);
//! * the inextensible, shear-rigid limit (compliances exactly 0) against a
//!   separately written shooting of the classical heavy elastica
//!   `theta'' = (w / EI) (L - s) cos theta`, integrated from the tip on the
//!   unknown tip angle with a bracketing root finder; and the project's
//!   4-digit tip at `mu = 5`, (0.8467, -0.4959) L, that
//!   `tests/static_elastica.rs` checks its own oracle against;
//! * the shear-flexible oracle tends to that limit as `1/GA`: the tip
//!   distance shrinks tenfold when `GA` (and `EA = 2.6 GA`) grow tenfold.
//!
//! # The comparison and its tolerances
//!
//! `mu = rhoA g L^3 / EI = 4` (tip rotation 31 to 34 degrees, tip drop 0.44
//! to 0.76 L), `GA L^2 / EI` in {5, 20, 100}, `EA = 2.6 GA`, meshes of 8, 16,
//! 32 and 64 elements. The element being written (Reissner strains at the
//! element's single integration point) must converge at second order in the
//! element size `h = L / n` to this oracle. The tolerances come from the
//! theory and from a throw-away prototype of exactly such an element (linear
//! interpolation of `r` and `theta`, strains `R(-theta_m) d / l - e1` and
//! `(theta_b - theta_a) / l` at the midpoint, half the element weight to each
//! node, as `solve_static` lumps it), run against this oracle off-line:
//!
//! * prototype errors at n = 64: tip position 1.1e-5, 4.8e-6, 2.9e-6 L and
//!   tip angle 7.8e-5, 7.6e-5, 7.6e-5 rad for GA L^2/EI = 5, 20, 100;
//!   observed orders between successive meshes 1.993..2.023 (position) and
//!   1.9988..2.0003 (angle), already from 8 to 16 elements;
//! * hence at n = 64 the position error must be below 1e-4 L (9 times the
//!   prototype's worst, i.e. an error constant `|e| / h^2` up to 0.4 / L
//!   where the prototype has 0.044 / L) and the angle error below 5e-4 rad
//!   (6 times the prototype: constant up to 2 rad / L^2 against 0.32);
//!   another correct second-order element may have another constant, not
//!   another order;
//! * the observed order `log2(e_n / e_2n)` of both errors must lie in
//!   1.8..2.2 for each of the three mesh pairs; the prototype stays within
//!   0.025 of 2, a first-order or non-converging element is far outside;
//! * the Richardson extrapolation `(4 tip_64 - tip_32) / 3` must equal the
//!   oracle within 1e-5 L and 1e-5 rad. For `e = C h^2 + D h^3 + ...` it is
//!   off by `D h^3 / 6`, 5e-6 L^3 D at h = L/32, so this still admits a
//!   third-order constant D up to 2 / L^2, 45 times the prototype's
//!   second-order constant; the prototype (a symmetric element, even powers
//!   only) extrapolates to within 7e-9 L and 5e-9 rad. This is the sharp form
//!   of "converges to this oracle": an element with another continuum limit
//!   fails it however fine the mesh, even where its raw error at n = 64 is
//!   below the first tolerance.
//!
//! The element on HEAD when this test was written uses chord-based strains
//! (membrane strain from the chord length, shear as the chord angle minus
//! the mean section angle); its continuum limit is another model, so the
//! comparison test fails on it by design (tip off by 2.8e-2, 1.6e-3 and
//! 6.4e-5 L at GA L^2/EI = 5, 20, 100, not decreasing with the mesh), while
//! the oracle checks pass. At GA L^2/EI = 100 its raw error is below 1e-4 L:
//! only the order and limit checks see it there.
//!
//! Halving the oracle's step at 1000 RK4 steps changes the tip by 4e-14 L,
//! the RK4 truncation error itself (1.1e-9 L at 80 steps times
//! (80/1000)^4); the finite-element Newton tolerance is 1e-10. Both are far
//! below the smallest error compared (3e-6 L at n = 64), so the observed
//! orders measure the discretization alone. The whole file runs in about
//! half a second in the test profile.

use boomsim::core::{solve_static, BeamParams, StaticLoad, StaticProblem};

// ---------------------------------------------------------------------------
// The oracle.
// ---------------------------------------------------------------------------

/// A clamped-free uniform beam under a dead uniform load, in any consistent
/// units. Compliances rather than stiffnesses, so that 0 is exactly the
/// inextensible / shear-rigid limit.
#[derive(Debug, Clone, Copy)]
struct Cantilever {
    length: f64,
    /// EI.
    ei: f64,
    /// 1 / EA.
    axial_compliance: f64,
    /// 1 / GA.
    shear_compliance: f64,
    /// Dead load per unit reference length, `f = rhoA g`.
    load: [f64; 2],
}

/// State of the shooting integration: x, y, theta, M, and the derivatives
/// of theta and M with respect to the root moment M(0).
type State = [f64; 6];

/// Tip of an oracle solution.
#[derive(Debug, Clone, Copy)]
struct Tip {
    x: f64,
    y: f64,
    theta: f64,
}

/// RK4 steps and load stages of the oracle in the comparisons.
const ORACLE_STEPS: usize = 1000;
const ORACLE_STAGES: usize = 16;

impl Cantilever {
    /// Right-hand side of the system at reference arclength s.
    fn rhs(&self, s: f64, z: &State) -> State {
        let [_, _, theta, moment, d_theta, d_moment] = *z;
        // Force resultant, explicit for a dead load: n(s) = (L - s) f.
        let nx = (self.length - s) * self.load[0];
        let ny = (self.length - s) * self.load[1];
        let (sin, cos) = theta.sin_cos();
        // Section-frame components (N, Q) = R(-theta) n.
        let axial = cos * nx + sin * ny;
        let shear = -sin * nx + cos * ny;
        // Section-frame tangent (1 + eps, gamma); r' = R(theta) (1 + eps, gamma).
        let stretch = 1.0 + axial * self.axial_compliance;
        let slip = shear * self.shear_compliance;
        let cross = stretch * shear - slip * axial;
        let d_cross = -axial
            + (self.axial_compliance - self.shear_compliance) * (shear * shear - axial * axial);
        [
            cos * stretch - sin * slip,
            sin * stretch + cos * slip,
            moment / self.ei,
            -cross,
            d_moment / self.ei,
            -d_cross * d_theta,
        ]
    }

    /// Classical RK4 over [0, L] in `steps` equal steps from root moment m0.
    fn integrate(&self, m0: f64, steps: usize) -> State {
        let h = self.length / steps as f64;
        let mut z: State = [0.0, 0.0, 0.0, m0, 0.0, 1.0];
        let shifted = |z: &State, k: &State, a: f64| -> State {
            let mut out = *z;
            for (o, ki) in out.iter_mut().zip(k) {
                *o += a * ki;
            }
            out
        };
        for i in 0..steps {
            let s = i as f64 * h;
            let k1 = self.rhs(s, &z);
            let k2 = self.rhs(s + 0.5 * h, &shifted(&z, &k1, 0.5 * h));
            let k3 = self.rhs(s + 0.5 * h, &shifted(&z, &k2, 0.5 * h));
            let k4 = self.rhs(s + h, &shifted(&z, &k3, h));
            for j in 0..6 {
                z[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
        }
        z
    }

    /// Shooting on M(0) for M(L) = 0 by Newton, continued in the load factor
    /// from 0 to 1 in `stages` equal increments.
    fn solve(&self, steps: usize, stages: usize) -> Tip {
        let scale = (self.load[0].hypot(self.load[1]) * self.length * self.length).max(1e-300);
        let (mut m_prev, mut m) = (0.0, 0.0);
        let mut z = self.integrate(0.0, steps);
        for stage in 1..=stages {
            let lambda = stage as f64 / stages as f64;
            let at = Cantilever {
                load: [lambda * self.load[0], lambda * self.load[1]],
                ..*self
            };
            // Secant predictor through the last two converged root moments.
            let guess = if stage == 1 { m } else { 2.0 * m - m_prev };
            m_prev = m;
            m = guess;
            let mut converged = false;
            for _ in 0..50 {
                z = at.integrate(m, steps);
                if z[3].abs() <= 1e-13 * scale {
                    converged = true;
                    break;
                }
                // Newton, each step limited to a quarter of the moment scale.
                m -= (z[3] / z[5]).clamp(-0.25 * scale, 0.25 * scale);
            }
            assert!(
                converged,
                "oracle shooting failed at load factor {lambda}: {self:?}"
            );
        }
        Tip {
            x: z[0],
            y: z[1],
            theta: z[2],
        }
    }
}

/// The classical inextensible, shear-rigid heavy elastica under a
/// downward load w per unit length, written separately from [`Cantilever`]:
/// from the tip, with `phi(sigma) = theta(L - sigma)`,
/// `phi'' = (w / EI) sigma cos phi`, `phi(0) = theta_L`, `phi'(0) = 0`,
/// and `x(L) = int cos phi`, `y(L) = int sin phi`; the tip angle is
/// found by the Illinois variant of regula falsi on `phi(L) = 0`, bracketed
/// by `theta_L = -pi/2` (where `phi` stays at -pi/2) and `theta_L = 0`
/// (where `phi` rises). Returns (x, y, theta) at the tip.
fn heavy_elastica(length: f64, ei: f64, w: f64, steps: usize) -> [f64; 3] {
    let run = |theta_tip: f64| -> [f64; 4] {
        // [phi, phi', int cos phi, int sin phi]
        let f = |sigma: f64, u: [f64; 4]| -> [f64; 4] {
            [u[1], w / ei * sigma * u[0].cos(), u[0].cos(), u[0].sin()]
        };
        let h = length / steps as f64;
        let mut u = [theta_tip, 0.0, 0.0, 0.0];
        for i in 0..steps {
            let sigma = i as f64 * h;
            let add = |a: [f64; 4], b: [f64; 4], c: f64| {
                [
                    a[0] + c * b[0],
                    a[1] + c * b[1],
                    a[2] + c * b[2],
                    a[3] + c * b[3],
                ]
            };
            let k1 = f(sigma, u);
            let k2 = f(sigma + h / 2.0, add(u, k1, h / 2.0));
            let k3 = f(sigma + h / 2.0, add(u, k2, h / 2.0));
            let k4 = f(sigma + h, add(u, k3, h));
            for j in 0..4 {
                u[j] += h * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]) / 6.0;
            }
        }
        u
    };
    let (mut a, mut b) = (-std::f64::consts::FRAC_PI_2, 0.0);
    let (mut fa, mut fb) = (run(a)[0], run(b)[0]);
    assert!(fa < 0.0 && fb > 0.0, "elastica bracket: {fa} {fb}");
    let mut side = 0;
    for _ in 0..200 {
        let c = (a * fb - b * fa) / (fb - fa);
        let fc = run(c)[0];
        if fc == 0.0 || (b - a).abs() < 1e-15 {
            a = c;
            b = c;
            break;
        }
        if fc < 0.0 {
            a = c;
            fa = fc;
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        } else {
            b = c;
            fb = fc;
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        }
        if fa.abs().min(fb.abs()) < 1e-15 {
            break;
        }
    }
    let theta_tip = if fa.abs() < fb.abs() { a } else { b };
    let u = run(theta_tip);
    [u[2], u[3], theta_tip]
}

// ---------------------------------------------------------------------------
// Problem set-up.
// ---------------------------------------------------------------------------

/// Non-unit dimensional data, so that a units slip in the solver shows.
const LENGTH: f64 = 1.5;
const EI: f64 = 2.0;
const MASS_PER_LENGTH: f64 = 0.8;
/// EA / GA in the comparisons (a solid section with nu = 0.3, k_s = 1).
const EA_OVER_GA: f64 = 2.6;

/// The oracle for `mu = rhoA g L^3 / EI` and `GA L^2 / EI` (infinity:
/// inextensible and shear-rigid), load pointing down.
fn cantilever(mu: f64, shear_ratio: f64) -> Cantilever {
    let ga = shear_ratio * EI / (LENGTH * LENGTH);
    Cantilever {
        length: LENGTH,
        ei: EI,
        axial_compliance: 1.0 / (EA_OVER_GA * ga),
        shear_compliance: 1.0 / ga,
        load: [0.0, -mu * EI / LENGTH.powi(3)],
    }
}

/// Finite-element tip (x, y, theta) of the same cantilever.
fn fe_tip(c: &Cantilever, elements: usize) -> Result<[f64; 3], String> {
    let beam = BeamParams {
        axial_stiffness: 1.0 / c.axial_compliance,
        shear_stiffness: 1.0 / c.shear_compliance,
        bending_stiffness: c.ei,
        mass_per_length: MASS_PER_LENGTH,
        rotary_inertia_per_length: 1e-3,
        damping_time: 0.0,
    };
    let g = [c.load[0] / MASS_PER_LENGTH, c.load[1] / MASS_PER_LENGTH];
    let sol = solve_static(&StaticProblem {
        beam,
        length: c.length,
        elements,
        load: StaticLoad {
            gravity: g,
            tip_force: [0.0; 2],
            tip_moment: 0.0,
        },
        tolerance: 1e-10,
        max_iterations: 30,
    })
    .map_err(|e| format!("static solve, {elements} elements: {e}"))?;
    let t = sol.tip();
    Ok([t.x, t.y, t.theta])
}

// ---------------------------------------------------------------------------
// Checks of the oracle itself.
// ---------------------------------------------------------------------------

#[test]
fn oracle_matches_linear_timoshenko_cantilever_at_tiny_load() {
    for shear_ratio in [5.0, 20.0, 100.0] {
        let c = cantilever(1e-6, shear_ratio);
        let w = -c.load[1];
        let tip = c.solve(ORACLE_STEPS, 1);
        let v_bending = w * LENGTH.powi(4) / (8.0 * EI);
        let v_shear = w * LENGTH.powi(2) * c.shear_compliance / 2.0;
        let linear_y = -(v_bending + v_shear);
        let linear_theta = -w * LENGTH.powi(3) / (6.0 * EI);
        let ey = tip.y / linear_y - 1.0;
        let et = tip.theta / linear_theta - 1.0;
        println!(
            "linear, GA L^2/EI = {shear_ratio}: shear/bending {:.2}, y rel. error {ey:.2e}, \
             theta rel. error {et:.2e}, x - L = {:.2e} L",
            v_shear / v_bending,
            (tip.x - LENGTH) / LENGTH
        );
        // Tip y and theta are odd in the load: the first nonlinear term is
        // of relative order mu^2 = 1e-12; measured: 2e-15 (y), 2e-14
        // (theta, RK4 on the quadratic-in-s moment). Dropping the shear term
        // would be an error of 0.04 to 0.8.
        assert!(ey.abs() < 1e-9, "tip y relative error {ey:e}");
        assert!(et.abs() < 1e-9, "tip theta relative error {et:e}");
        // x - L is even in the load, of order mu^2 L.
        assert!((tip.x - LENGTH).abs() < 1e-9 * LENGTH);
    }
}

#[test]
fn oracle_beam_hanging_in_tension_stretches_exactly() {
    // Load along +x at mu = 4 with GA L^2/EI = 5: N = w (L - s), theta = 0,
    // x(L) = L + w L^2 / (2 EA), a 15 % stretch; exact in the model at any
    // load, and RK4 integrates the linear-in-s strain exactly.
    let down = cantilever(4.0, 5.0);
    let c = Cantilever {
        load: [-down.load[1], 0.0],
        ..down
    };
    let tip = c.solve(ORACLE_STEPS, 4);
    let w = c.load[0];
    let exact = LENGTH + w * LENGTH * LENGTH * c.axial_compliance / 2.0;
    println!(
        "tension: stretch {:.4} L, x error {:.1e} L, y {:.1e}, theta {:.1e}",
        (exact - LENGTH) / LENGTH,
        (tip.x - exact) / LENGTH,
        tip.y,
        tip.theta
    );
    assert!((tip.x - exact).abs() < 1e-12 * LENGTH);
    assert!(tip.y.abs() < 1e-12 * LENGTH && tip.theta.abs() < 1e-12);
}

#[test]
fn oracle_integrator_is_fourth_order_and_converged() {
    let c = cantilever(4.0, 5.0);
    let reference = c.solve(2 * ORACLE_STEPS, ORACLE_STAGES);
    let mut previous: Option<(f64, f64)> = None;
    for steps in [10, 20, 40, 80] {
        let tip = c.solve(steps, ORACLE_STAGES);
        let er = (tip.x - reference.x).hypot(tip.y - reference.y) / LENGTH;
        let et = (tip.theta - reference.theta).abs();
        if let Some((pr, pt)) = previous {
            let (or, ot) = ((pr / er).log2(), (pt / et).log2());
            println!("RK4 {steps:3} steps: error {er:.3e} L, {et:.3e} rad, orders {or:.3} {ot:.3}");
            // Measured 4.06, 4.03, 4.01 (both): a classical RK4 tends to 4.
            assert!((3.8..4.3).contains(&or) && (3.8..4.3).contains(&ot));
        } else {
            println!("RK4 {steps:3} steps: error {er:.3e} L, {et:.3e} rad");
        }
        previous = Some((er, et));
    }
    // At the step count used, halving the step changes the tip by 4e-14 L
    // (measured), the truncation error C h^4 extrapolated from the errors
    // above (1.1e-9 L at 80 steps, times (80/1000)^4 = 4.5e-14 L).
    let tip = c.solve(ORACLE_STEPS, ORACLE_STAGES);
    let halving = (tip.x - reference.x).hypot(tip.y - reference.y) / LENGTH;
    let halving_theta = (tip.theta - reference.theta).abs();
    println!(
        "RK4 {ORACLE_STEPS} vs {} steps: {halving:.1e} L, {halving_theta:.1e} rad",
        2 * ORACLE_STEPS
    );
    assert!(halving < 1e-11 && halving_theta < 1e-11);
    // The number of load stages only changes the path, not the root.
    let more_stages = c.solve(ORACLE_STEPS, 3 * ORACLE_STAGES);
    assert!((more_stages.x - tip.x).hypot(more_stages.y - tip.y) < 1e-11 * LENGTH);
}

#[test]
fn oracle_tends_to_heavy_elastica_as_one_over_ga() {
    for mu in [4.0, 5.0] {
        let rigid = Cantilever {
            axial_compliance: 0.0,
            shear_compliance: 0.0,
            ..cantilever(mu, 1.0)
        }
        .solve(ORACLE_STEPS, ORACLE_STAGES);
        let elastica = heavy_elastica(LENGTH, EI, mu * EI / LENGTH.powi(3), 3000);
        let d = (rigid.x - elastica[0]).hypot(rigid.y - elastica[1]) / LENGTH;
        println!(
            "mu = {mu}: rigid oracle tip ({:.7}, {:.7}) L, {:.4} deg; elastica ({:.7}, {:.7}) L, \
             {:.4} deg; distance {d:.1e} L",
            rigid.x / LENGTH,
            rigid.y / LENGTH,
            rigid.theta.to_degrees(),
            elastica[0] / LENGTH,
            elastica[1] / LENGTH,
            elastica[2].to_degrees()
        );
        // Two RK4 solutions of different formulations, each with a step
        // error near 1e-13 L: measured distance 7e-14 L (mu = 4) and 2e-13 L
        // (mu = 5); 1e-10 leaves room for round-off on other platforms while
        // any modelling slip (a sign, a missing cos) would be O(1e-2) or more.
        assert!(d < 1e-10, "rigid oracle vs elastica: {d:e} L");
        assert!((rigid.theta - elastica[2]).abs() < 1e-10);
        if mu == 5.0 {
            // The 4-digit tip tests/static_elastica.rs checks against.
            assert!(
                (rigid.x / LENGTH - 0.8467).abs() < 1e-4,
                "{}",
                rigid.x / LENGTH
            );
            assert!(
                (rigid.y / LENGTH + 0.4959).abs() < 1e-4,
                "{}",
                rigid.y / LENGTH
            );
        }
        // Shear-flexible and extensible tips approach it as 1/GA: the
        // distances at GA L^2/EI = 1e3 and 1e4 differ tenfold up to the
        // O(1/GA^2) term, measured ratios 10.008..10.015 (position) and
        // 9.977..9.978 (angle).
        let distance = |shear_ratio: f64| {
            let t = cantilever(mu, shear_ratio).solve(ORACLE_STEPS, ORACLE_STAGES);
            (
                (t.x - rigid.x).hypot(t.y - rigid.y) / LENGTH,
                (t.theta - rigid.theta).abs(),
            )
        };
        let (r3, t3) = distance(1e3);
        let (r4, t4) = distance(1e4);
        println!(
            "  GA L^2/EI = 1e3: {r3:.4e} L, {t3:.4e} rad; 1e4: {r4:.4e} L, {t4:.4e} rad; \
             ratios {:.4} {:.4}",
            r3 / r4,
            t3 / t4
        );
        assert!((r3 / r4 - 10.0).abs() < 0.05 && (t3 / t4 - 10.0).abs() < 0.05);
    }
}

// ---------------------------------------------------------------------------
// The finite elements against the oracle.
// ---------------------------------------------------------------------------

#[test]
fn static_solver_converges_at_second_order_to_reissner_oracle() {
    const MU: f64 = 4.0;
    const MESHES: [usize; 4] = [8, 16, 32, 64];
    // Tolerances: see the module documentation.
    const POSITION_TOL_64: f64 = 1e-4; // x L
    const ANGLE_TOL_64: f64 = 5e-4; // rad
    const ORDER_RANGE: std::ops::Range<f64> = 1.8..2.2;
    const LIMIT_POSITION_TOL: f64 = 1e-5; // x L
    const LIMIT_ANGLE_TOL: f64 = 1e-5; // rad

    let mut failures = Vec::new();
    for shear_ratio in [5.0, 20.0, 100.0] {
        let c = cantilever(MU, shear_ratio);
        let oracle = c.solve(ORACLE_STEPS, ORACLE_STAGES);
        println!(
            "GA L^2/EI = {shear_ratio}, EA = {EA_OVER_GA} GA, mu = {MU}: oracle tip \
             ({:.8}, {:.8}) L, theta {:.5} deg",
            oracle.x / LENGTH,
            oracle.y / LENGTH,
            oracle.theta.to_degrees()
        );
        println!("    n    dx/L        dy/L        dtheta       |dr|/L     order_r  order_theta");
        let mut tips = Vec::new();
        let mut previous: Option<(f64, f64)> = None;
        for n in MESHES {
            let tip = match fe_tip(&c, n) {
                Ok(t) => t,
                Err(e) => {
                    println!("  {n:3}  {e}");
                    failures.push(format!("GA L^2/EI = {shear_ratio}: {e}"));
                    break;
                }
            };
            let (dx, dy, dt) = (tip[0] - oracle.x, tip[1] - oracle.y, tip[2] - oracle.theta);
            let er = dx.hypot(dy) / LENGTH;
            let et = dt.abs();
            let orders = previous.map(|(pr, pt)| ((pr / er).log2(), (pt / et).log2()));
            println!(
                "  {n:3}  {:+.3e}  {:+.3e}  {dt:+.3e}  {er:.3e}  {}",
                dx / LENGTH,
                dy / LENGTH,
                orders.map_or(String::new(), |(or, ot)| format!("{or:7.3}  {ot:7.3}"))
            );
            if let Some((or, ot)) = orders {
                if !ORDER_RANGE.contains(&or) || !ORDER_RANGE.contains(&ot) {
                    failures.push(format!(
                        "GA L^2/EI = {shear_ratio}, {} -> {n} elements: observed orders \
                         {or:.3} (position), {ot:.3} (angle), outside {ORDER_RANGE:?}",
                        n / 2
                    ));
                }
            }
            if n == 64 && (er >= POSITION_TOL_64 || et >= ANGLE_TOL_64) {
                failures.push(format!(
                    "GA L^2/EI = {shear_ratio}, 64 elements: tip error {er:.3e} L \
                     (< {POSITION_TOL_64:e}), {et:.3e} rad (< {ANGLE_TOL_64:e})"
                ));
            }
            previous = Some((er, et));
            tips.push(tip);
        }
        if let [.., t32, t64] = tips[..] {
            if tips.len() == MESHES.len() {
                let ex = (4.0 * t64[0] - t32[0]) / 3.0 - oracle.x;
                let ey = (4.0 * t64[1] - t32[1]) / 3.0 - oracle.y;
                let et = (4.0 * t64[2] - t32[2]) / 3.0 - oracle.theta;
                let er = ex.hypot(ey) / LENGTH;
                println!(
                    "  extrapolated (4 tip_64 - tip_32)/3 - oracle: ({:+.3e}, {:+.3e}) L, \
                     {et:+.3e} rad",
                    ex / LENGTH,
                    ey / LENGTH
                );
                if er >= LIMIT_POSITION_TOL || et.abs() >= LIMIT_ANGLE_TOL {
                    failures.push(format!(
                        "GA L^2/EI = {shear_ratio}: the extrapolated FE limit misses the \
                         oracle by {er:.3e} L (< {LIMIT_POSITION_TOL:e}), {:.3e} rad \
                         (< {LIMIT_ANGLE_TOL:e})",
                        et.abs()
                    ));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "the static solver does not converge at second order to the Reissner oracle:\n  {}",
        failures.join("\n  ")
    );
}
