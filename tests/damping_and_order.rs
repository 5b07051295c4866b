//! Kelvin-Voigt damping and the temporal order of the integrator.
//!
//! Oracles:
//! * Energy balance with damping: the section stresses gain
//!   `eta C dGamma/dt`, whose work is a dissipation `D >= 0`; at a held
//!   length nothing else changes the energy, so `E_0 - E_end = sum D` to
//!   Newton tolerance and `D >= 0` in every step.
//! * Modal damping: for small motions the damping operator is `eta K` (the
//!   same time constant on every strain), proportional damping, so every
//!   mode of the semi-discrete beam, whatever the mesh, decays at the ratio
//!   `zeta = eta omega / 2` of its own frequency. The step is the midpoint
//!   rule of that linear system (the stress is `K q_bar + eta K (q2 - q1)/h`
//!   against the midpoint inertia), which has no algorithmic damping and
//!   maps an eigenvalue `lambda` to `exp(h lambda (1 + (h lambda)^2 / 12 +
//!   ...))`. The measured ratio `zeta_m = sigma / omega_m` (decay rate over
//!   the measured undamped frequency `omega_m = |lambda_num|`) therefore
//!   satisfies `zeta_m / (eta omega_m / 2) = 1 - (omega h)^2 / 12` up to
//!   `O(zeta^2 (omega h)^2, (omega h)^4)`, and `zeta_m = 0` without damping.
//!   Against the Euler-Bernoulli frequency
//!   `1.8751^2 sqrt(EI / (rhoA L^4))` the ratio also carries the spatial
//!   error of the first frequency.
//! * Temporal order: on a fixed mesh with every mode resolved, the
//!   difference between runs at h and h/2 to a fixed time shrinks by 4
//!   (second order), measured against a Richardson-extrapolated reference.

mod common;

use boomsim::core::{BeamParams, Phase, Simulation, TransportModel};

const BETA1: f64 = 1.875_104_068_711_961;

/// First clamped-free mode shape (tip value 2).
fn mode1(x: f64) -> f64 {
    let sigma = (BETA1.cosh() + BETA1.cos()) / (BETA1.sinh() + BETA1.sin());
    let b = BETA1 * x;
    b.cosh() - b.cos() - sigma * (b.sinh() - b.sin())
}

/// A clamped beam of unit length held at full length, no gravity.
fn fixed_beam(beam: BeamParams, elements: usize, h: f64, newton_tolerance: f64) -> Simulation {
    let mut solver = common::tight_solver(elements, h, TransportModel::RelativeToGrid);
    solver.newton_tolerance = newton_tolerance;
    let p = common::held_unit_beam(beam, solver);
    Simulation::new(p).unwrap()
}

/// Lumped nodal weights of the uniform mesh on [0, 1].
fn weight(i: usize, elements: usize) -> f64 {
    let l = 1.0 / elements as f64;
    if i == 0 || i == elements {
        0.5 * l
    } else {
        l
    }
}

/// Starts the beam straight with the momentum of the transverse velocity
/// `amplitude * mode1(x)`.
fn excite_first_mode(sim: &mut Simulation, amplitude: f64) {
    let elements = sim.params().solver.elements;
    let rho = sim.params().beam.mass_per_length;
    let q = sim.configuration().unwrap().to_vec();
    let mut p = vec![0.0; q.len()];
    for i in 0..=elements {
        p[3 * i + 1] = rho * weight(i, elements) * amplitude * mode1(q[3 * i]);
    }
    sim.set_state(&q, &p).unwrap();
}

/// The projection of the transverse displacement on the first mode shape.
fn modal_coordinate(sim: &Simulation) -> f64 {
    let elements = sim.params().solver.elements;
    let q = sim.configuration().unwrap();
    (0..=elements)
        .map(|i| weight(i, elements) * mode1(q[3 * i]) * q[3 * i + 1])
        .sum()
}

/// With damping time `eta` the dropped example-2 cantilever (32 elements,
/// 2 s) loses exactly the reported dissipation.
///
/// Measured (eta = 0.01 s, zeta = 4.7 % on the first mode, the axial modes
/// overdamped): `|E_0 - E_end - sum D|` 1.4e-14 and 1.1e-14 of the energy
/// scale (0.25 J) at h = 1e-3 and 5e-3, every step's residual below 3.4e-15
/// of it, the dissipation 0.037 J (0.15 of the scale); the smallest step
/// dissipation is positive (2.8e-10 J; it is a sum of squares). Newton
/// iterations max 3 and 5, mean 3.0 and 4.0, no cut. Bound 1e-13 for the
/// balance (about 10 x the measured), at most 8 iterations.
#[test]
fn kelvin_voigt_damping_removes_exactly_the_reported_dissipation() {
    for h in [1e-3f64, 5e-3] {
        let p = common::config(
            "paper-ex2-v40",
            &[
                "deployment.initial_length=0.2794",
                "deployment.max_length=0.27941",
                "deployment.speed=0",
                "solver.elements=32",
                &format!("solver.time_step={h}"),
                "beam.damping_time=0.01",
            ],
        );
        let mut sim = Simulation::new(p).unwrap();
        let mut s = sim.snapshot();
        let e0 = s.energy.total();
        let mut scale = s.energy.kinetic + s.energy.strain + s.energy.gravitational.abs();
        let (mut dissipated, mut residual_max, mut d_min) = (0.0, 0.0f64, f64::INFINITY);
        let (mut cuts, mut iterations_max, mut iterations_sum) = (0, 0, 0);
        let steps = (2.0 / h).round() as usize;
        let mut prev = e0;
        for _ in 0..steps {
            let info = sim.step().unwrap();
            sim.write_snapshot(&mut s);
            assert_eq!(s.phase, Phase::Holding);
            let b = s.energy_balance;
            assert!(
                b.dissipation >= 0.0,
                "negative dissipation {}",
                b.dissipation
            );
            let e = s.energy.total();
            assert_eq!(b.change, e - prev, "change is not the change of the totals");
            prev = e;
            dissipated += b.dissipation;
            d_min = d_min.min(b.dissipation);
            residual_max = residual_max.max(b.residual.abs());
            scale = scale.max(s.energy.kinetic + s.energy.strain + s.energy.gravitational.abs());
            cuts += info.cuts;
            iterations_max = iterations_max.max(info.newton_iterations);
            iterations_sum += info.newton_iterations;
        }
        let e_end = s.energy.total();
        let mismatch = (e0 - e_end - dissipated).abs() / scale;
        println!(
            "h = {h:e} s: E0 - E_end = {:.6e} J, dissipation {dissipated:.6e} J, \
             mismatch {mismatch:.2e} of the scale {scale:.4e} J, largest step residual {:.2e}, \
             smallest step dissipation {d_min:.2e} J; Newton max {iterations_max} mean {:.2}, \
             cuts {cuts}",
            e0 - e_end,
            residual_max / scale,
            iterations_sum as f64 / steps as f64
        );
        assert!(mismatch <= 1e-13, "h = {h}: {mismatch:.3e}");
        // The damping did something: a good part of the energy is gone.
        assert!(
            dissipated > 0.05 * scale,
            "h = {h}: only {dissipated:.3e} J"
        );
        assert_eq!(cuts, 0, "h = {h}: cuts");
        assert!(iterations_max <= 8, "h = {h}: {iterations_max} iterations");
    }
}

/// The small-amplitude first mode of the slender unit cantilever
/// (`common::unit_slender_beam`: EI = rhoA = L = 1, EA = GA = 1e6), 16
/// elements, h = 2.5e-3 s (h omega = 0.0088), over the 10 periods after
/// the first two. Returns the measured damped frequency `omega_d` (zero
/// crossings), the decay rate `sigma` (least-squares line through the
/// logarithms of the parabola-interpolated peaks of |modal coordinate|) and
/// the largest deviation of a peak's logarithm from that line.
fn first_mode_decay(eta: f64) -> (f64, f64, f64) {
    let (elements, h) = (16, 2.5e-3);
    let mut beam = common::unit_slender_beam();
    beam.damping_time = eta;
    let mut sim = fixed_beam(beam, elements, h, 1e-10);
    excite_first_mode(&mut sim, 1e-4);
    let period = 2.0 * std::f64::consts::PI / (BETA1 * BETA1);
    let steps = (12.0 * period / h) as usize;
    let mut a = vec![modal_coordinate(&sim)];
    for _ in 0..steps {
        assert_eq!(sim.step().unwrap().cuts, 0);
        a.push(modal_coordinate(&sim));
    }
    // The excitation is the Euler-Bernoulli shape, not quite the discrete
    // mode: the first two periods let the higher modes, damped faster,
    // die out.
    let first = (2.0 * period / h) as usize;
    let (mut crossings, mut peaks) = (Vec::new(), Vec::new());
    for k in first..a.len() - 1 {
        if (a[k - 1] < 0.0) != (a[k] < 0.0) {
            let frac = a[k - 1] / (a[k - 1] - a[k]);
            crossings.push((k as f64 - 1.0 + frac) * h);
        }
        let (am, a0, ap) = (a[k - 1].abs(), a[k].abs(), a[k + 1].abs());
        if a0 > am && a0 >= ap {
            let dx = 0.5 * (am - ap) / (am - 2.0 * a0 + ap);
            let peak = a0 - 0.25 * (am - ap) * dx;
            peaks.push(((k as f64 + dx) * h, peak.ln()));
        }
    }
    assert!(crossings.len() >= 10 && peaks.len() >= 10);
    let omega_d = std::f64::consts::PI * (crossings.len() - 1) as f64
        / (crossings[crossings.len() - 1] - crossings[0]);
    let n = peaks.len() as f64;
    let t_mean = peaks.iter().map(|p| p.0).sum::<f64>() / n;
    let y_mean = peaks.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = peaks.iter().map(|p| (p.0 - t_mean) * (p.1 - y_mean)).sum();
    let sxx: f64 = peaks.iter().map(|p| (p.0 - t_mean).powi(2)).sum();
    let sigma = -sxy / sxx;
    let fit = peaks
        .iter()
        .map(|p| (p.1 - (y_mean - sigma * (p.0 - t_mean))).abs())
        .fold(0.0, f64::max);
    (omega_d, sigma, fit)
}

/// eta = 0.02 / omega_EB gives zeta = 0.01 on the first mode.
///
/// Measured: with damping `zeta_m / (eta omega_m / 2) - 1 = -6.441e-6`
/// against the predicted `-(omega h)^2 / 12 = -6.444e-6` (the difference,
/// 3e-9, is the peak fit: its points lie within 8e-9 of the line);
/// against the Euler-Bernoulli frequency the ratio is off by 4.6e-4, the
/// frequency error of 16 elements (omega_m / omega_EB - 1 = 4.6e-4;
/// 1.0e-4 at 32 elements). Without damping `zeta_m = 1.8e-8`, what the
/// beat of the undamped higher modes leaves in the peaks (they scatter by
/// 3.3e-6 about the line, which over the 12 periods allows a slope error of
/// a few 1e-8). Bounds: 1e-7 on the difference to the prediction (40 x the
/// measured), 2e-7 on the undamped ratio (10 x), 1e-3 against
/// Euler-Bernoulli (twice the measured spatial error;
/// `tests/cantilever_vibration.rs` is the test of the frequency itself).
#[test]
fn first_mode_decays_at_the_kelvin_voigt_damping_ratio() {
    let h = 2.5e-3;
    let omega_eb = BETA1 * BETA1;
    let eta = 0.02 / omega_eb;

    let (omega_d, sigma, fit) = first_mode_decay(eta);
    let omega_m = omega_d.hypot(sigma);
    let zeta_m = sigma / omega_m;
    let ratio = zeta_m / (eta * omega_m / 2.0) - 1.0;
    let predicted = -(omega_m * h).powi(2) / 12.0;
    let ratio_eb = zeta_m / (eta * omega_eb / 2.0) - 1.0;
    println!(
        "eta = {eta:.6e} s: omega_m {omega_m:.6} rad/s (Euler-Bernoulli {omega_eb:.6}, \
         {:.2e}), zeta_m {zeta_m:.6e}; zeta_m / (eta omega_m / 2) - 1 = {ratio:.4e} \
         (predicted -(omega h)^2/12 = {predicted:.4e}); against Euler-Bernoulli {ratio_eb:.3e}; \
         decay ratio per period {:.6}; peak fit within {fit:.1e}",
        omega_m / omega_eb - 1.0,
        (-sigma * 2.0 * std::f64::consts::PI / omega_d).exp(),
    );
    assert!(
        (ratio - predicted).abs() <= 1e-7,
        "zeta_m / (eta omega_m / 2) - 1 = {ratio:.4e}, predicted {predicted:.4e}"
    );
    assert!(ratio_eb.abs() <= 1e-3, "{ratio_eb:.3e}");

    let (omega_d, sigma, fit) = first_mode_decay(0.0);
    let zeta_0 = sigma / omega_d.hypot(sigma);
    println!("eta = 0: zeta_m {zeta_0:.2e}, peak fit within {fit:.1e}");
    assert!(zeta_0.abs() <= 2e-7, "algorithmic damping {zeta_0:.3e}");
}

/// A soft, thick beam in units EI = rhoA = L = 1: EA = GA = 100 EI/L^2 and
/// rhoI = 1e-2 rhoA L^2, so that on 4 elements the highest modes are near
/// 150 rad/s (element axial mode `2 sqrt(3 EA/rhoA) / l` = 139 rad/s,
/// antisymmetric rotation `sqrt(12 EI/(rhoI l^2))` = 139 rad/s, shear
/// `sqrt(GA/rhoI)` = 100 rad/s) against the first bending mode near 3: at
/// h = 5e-4 every mode has h omega <= 0.08.
fn soft_beam() -> BeamParams {
    BeamParams {
        axial_stiffness: 100.0,
        shear_stiffness: 100.0,
        bending_stiffness: 1.0,
        mass_per_length: 1.0,
        rotary_inertia_per_length: 1e-2,
        damping_time: 0.0,
    }
}

/// The nodal configuration at t = 1 s of the soft 4-element beam started
/// straight with 3 times the first mode shape as transverse velocity (the
/// tip turns through 2.7 rad and swings 0.95 L across).
fn state_at_one_second(h: f64) -> Vec<f64> {
    let mut sim = fixed_beam(soft_beam(), 4, h, 1e-12);
    excite_first_mode(&mut sim, 3.0);
    let steps = (1.0 / h).round() as usize;
    for _ in 0..steps {
        assert_eq!(sim.step().unwrap().cuts, 0, "h = {h}");
    }
    assert!((sim.time() - 1.0).abs() < 1e-9);
    sim.configuration().unwrap().to_vec()
}

fn max_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Temporal order on a fixed mesh: h = 5e-4 ... 6.25e-5 against the
/// Richardson extrapolation `(4 q(h/128) - q(h/64)) / 3` of a reference
/// (the scheme is symmetric, so its error expands in even powers of h and
/// the extrapolation is fourth order; measured difference to q(h/128)
/// 2.6e-7, 0.4 % of the smallest error compared, while the plain reference
/// q(h/64) would bias the finest order by its own error, to 2.02). The
/// error is the largest nodal difference of positions and angles at
/// t = 1 s (L = 1, so angles and positions weigh alike).
///
/// Measured orders 2.018, 2.005, 2.001 (errors 4.27e-3, 1.06e-3, 2.63e-4,
/// 6.57e-5); at twice the step the order is 2.055. The departure from 2
/// shrinks fourfold per halving, the `(omega h)^2` correction of an
/// asymptotic range. Bounds: each order in [1.9, 2.1], the finest within
/// 0.01 of 2 (about 10 x the measured 0.0012). Newton tolerance 1e-12: at
/// 1e-11 the orders are the same to four digits.
#[test]
fn time_integration_is_second_order_on_a_resolved_large_motion() {
    let h = 5e-4;
    let fine = state_at_one_second(h / 128.0);
    let coarse = state_at_one_second(h / 64.0);
    let reference: Vec<f64> = fine
        .iter()
        .zip(&coarse)
        .map(|(f, c)| (4.0 * f - c) / 3.0)
        .collect();
    println!(
        "reference: q(h/128) - extrapolation {:.2e}",
        max_difference(&fine, &reference)
    );
    let errors: Vec<f64> = (0..4)
        .map(|k| {
            let hk = h / f64::powi(2.0, k);
            let e = max_difference(&state_at_one_second(hk), &reference);
            println!("h = {hk:.4e} s: error {e:.4e}");
            e
        })
        .collect();
    let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    println!("observed orders {orders:.4?}");
    for (k, p) in orders.iter().enumerate() {
        assert!(
            (1.9..=2.1).contains(p),
            "order {p:.4} between h/{} and h/{}",
            1 << k,
            2 << k
        );
    }
    let last = orders[orders.len() - 1];
    assert!((last - 2.0).abs() <= 0.01, "finest order {last:.4}");
}
