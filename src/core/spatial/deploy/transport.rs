//! The rotary transport of the deploying spatial rod (the module docs of
//! [`super`], "The rotary transport", (R1)-(R9)): the nodal curvatures,
//! the transport offset of the nodal rigid bodies' velocity relation, the
//! discrete gradient of the gyroscopic and centrifugal terms on the
//! elements' curvatures, the clamped root's kinematic angular momentum and
//! energy, the flux `Phi_rot` the audit books and the tangent. Every term is skipped
//! where the grid stands (`c = 0`), after a release and on a turning hub. A
//! child module of [`super`], so that it reads the rod's fields without
//! widening them.

use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::core::grid::GridInstant;
use crate::core::snapshot::EnergyBalance;

use super::super::element::RotationScalars;
use super::super::rotation::{cayley_spatial_differential, Quat};
use super::SpatialDeployment;

/// Below this `|d|^2` (the squared relative Cayley increment of an
/// element's two nodes, rad^2) the element's increment is a rigid rotation
/// to round-off and the ratio of (R6) is not formed (as (D6)'s
/// `RIGID_INCREMENT`).
const RIGID_INCREMENT: f64 = 1e-28;

/// An element's relative rotation at one state: the midpoint rotation
/// `R_m`, `psi = log(R_a^T R_b)` in the section frame and the functions
/// `rho`, `kappa` of its angle (E3 of [`super::super::element`]).
#[derive(Debug, Clone, Copy)]
struct Frame {
    mid: Quat<f64>,
    psi: [f64; 3],
    rho: f64,
    kappa: f64,
}

impl Frame {
    /// As the element's strains form it (`strains_generic`).
    fn of(qa: &Quat<f64>, qb: &Quat<f64>) -> Self {
        let relative = (qa.conj() * *qb).with_positive_scalar();
        let mid = *qa * relative.half();
        let psi = relative.log();
        let v = relative.v;
        let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let scalars = RotationScalars::new(relative.w, s);
        Self {
            mid,
            psi,
            rho: scalars.rho,
            kappa: scalars.kappa,
        }
    }

    fn at_rest() -> Self {
        Self {
            mid: Quat::identity(),
            psi: [0.0; 3],
            rho: 1.0,
            kappa: 0.0,
        }
    }

    /// `K = psi / l` (the section frame's components, the same in the
    /// frames of both nodes).
    fn curvature(&self, l: f64) -> [f64; 3] {
        let inv_l = 1.0 / l;
        self.psi.map(|p| p * inv_l)
    }

    /// The matrix of [`Self::moment`], `R_m S / l` (spatial from the
    /// section frame).
    fn moment_matrix(&self, l: f64) -> Matrix3<f64> {
        self.mid.matrix() * self.section_s() / l
    }

    /// `S = rho I + kappa psi psi^T` in the section frame.
    fn section_s(&self) -> Matrix3<f64> {
        let p = Vector3::from(self.psi);
        Matrix3::from_diagonal_element(self.rho) + self.kappa * p * p.transpose()
    }

    /// The moment on node a of the element energy `U(K)` whose gradient in
    /// `K` is `-x` (R5): `R_m S x / l`, `S = rho I + kappa psi psi^T`; node
    /// b carries its opposite.
    fn moment(&self, x: &[f64; 3], l: f64) -> Vector3<f64> {
        let p = &self.psi;
        let along = p[0] * x[0] + p[1] * x[1] + p[2] * x[2];
        let body = [0, 1, 2].map(|k| (self.rho * x[k] + self.kappa * along * p[k]) / l);
        Vector3::from(self.mid.rotate(&body))
    }
}

/// The transport's workspace, allocated once.
#[derive(Debug, Clone)]
pub(super) struct Workspace {
    /// The sub-step being solved carries the terms.
    pub on: bool,
    /// `c_i = V_h (1 - X_i / L_h)` on the midpoint grid, 1 per node.
    speed: Vec<f64>,
    /// The elements' relative rotations at the start and at the iterate.
    start: Vec<Frame>,
    end: Vec<Frame>,
    /// The nodes' body angular momenta `Pi_1 = R_1^T pi_1` and the
    /// iterate's mean `(Pi_1 + Pi_2)/2`.
    start_momentum: Vec<Vector3<f64>>,
    mean_momentum: Vec<Vector3<f64>>,
}

impl Workspace {
    pub fn new(elements: usize) -> Self {
        Self {
            on: false,
            speed: vec![0.0; elements + 1],
            start: vec![Frame::at_rest(); elements],
            end: vec![Frame::at_rest(); elements],
            start_momentum: vec![Vector3::zeros(); elements + 1],
            mean_momentum: vec![Vector3::zeros(); elements + 1],
        }
    }
}

impl SpatialDeployment {
    /// Whether the state on `grid` carries the rotary transport: the grid
    /// moves (`V != 0`), the root is clamped to a fixed base.
    pub(super) fn carries_transport(&self, grid: &GridInstant) -> bool {
        !self.released && !self.hub.moving && grid.speed != 0.0
    }

    /// `c_i = V (1 - i/n)` on `grid`.
    fn transport_speed(&self, grid: &GridInstant, i: usize) -> f64 {
        grid.speed * (1.0 - i as f64 / self.problem.elements as f64)
    }

    /// The root's curvature `K_0` (its element's) of the rotations `q` on
    /// elements of length `l`.
    fn root_curvature(q: &[Quat<f64>], l: f64) -> [f64; 3] {
        Frame::of(&q[0], &q[1]).curvature(l)
    }

    /// The kinetic energy `1/2 c_0^2 K_0 . J_0 K_0` of the material passing
    /// the clamped root on `grid` (R7), if the state there carries the
    /// transport.
    pub(super) fn root_transport_energy(&self, q: &[Quat<f64>], grid: &GridInstant) -> Option<f64> {
        if !self.carries_transport(grid) {
            return None;
        }
        let l = grid.element_length();
        let (c, k, j) = (
            grid.speed,
            Self::root_curvature(q, l),
            self.body_inertia(0, l),
        );
        Some(0.5 * c * c * (0..3).map(|m| j[m] * k[m] * k[m]).sum::<f64>())
    }

    /// Adds the clamped root's kinematic spin energy (R7) to the audit's
    /// rotational energies of the start and end states on the midpoint
    /// grid and of the end state on the `end` grid.
    pub(super) fn add_root_transport_energies(
        &self,
        rot: &mut (f64, f64, f64),
        mid: &GridInstant,
        end: &GridInstant,
    ) {
        for (energy, q, grid) in [
            (&mut rot.0, &self.q, mid),
            (&mut rot.1, &self.q2, mid),
            (&mut rot.2, &self.q2, end),
        ] {
            if let Some(root) = self.root_transport_energy(q, grid) {
                *energy += root;
            }
        }
    }

    /// The clamped root's material angular momentum `R_0 J_0 c_0 K_0` on
    /// `grid` (R2 at the root; zero where the grid stands).
    pub(super) fn root_transport_momentum(
        &self,
        q: &[Quat<f64>],
        grid: &GridInstant,
    ) -> Vector3<f64> {
        if !self.carries_transport(grid) {
            return Vector3::zeros();
        }
        let l = grid.element_length();
        let (k, j) = (Self::root_curvature(q, l), self.body_inertia(0, l));
        Vector3::from(q[0].rotate(&[0, 1, 2].map(|m| grid.speed * j[m] * k[m])))
    }

    /// The nodal curvature `K_i` of the rotations `q` on elements of length
    /// `l`: the mean of its elements' `psi / l` (R1); used by the
    /// observables.
    pub(super) fn nodal_curvature(&self, q: &[Quat<f64>], i: usize, l: f64) -> [f64; 3] {
        let n = self.problem.elements;
        let mut sum = [0.0; 3];
        let mut count = 0.0;
        for e in [i.wrapping_sub(1), i] {
            if e < n {
                let k = Frame::of(&q[e], &q[e + 1]).curvature(l);
                for m in 0..3 {
                    sum[m] += k[m];
                }
                count += 1.0;
            }
        }
        sum.map(|s| s / count)
    }

    /// The grid angular velocity `W_i = J_i^-1 Pi_i - c_i K_i` of node `i`
    /// in its body frame, from the material one `w` (R2), on the current
    /// grid; `w` unchanged where the state carries no transport.
    pub(super) fn grid_angular_velocity(&self, i: usize, w: [f64; 3]) -> [f64; 3] {
        let grid = self.grid();
        if !self.carries_transport(&grid) {
            return w;
        }
        if i == 0 {
            return [0.0; 3];
        }
        let c = self.transport_speed(&grid, i);
        let k = self.nodal_curvature(&self.q, i, grid.element_length());
        [0, 1, 2].map(|m| w[m] - c * k[m])
    }

    /// The sub-step's transport data on the midpoint grid `mid` (elements
    /// of length `lh`): whether it is on, the speeds `c_i`, the start
    /// state's element frames and body momenta.
    pub(super) fn prepare_transport(&mut self, mid: &GridInstant) {
        self.transport.on = self.carries_transport(mid);
        if !self.transport.on {
            return;
        }
        let n = self.problem.elements;
        for i in 0..=n {
            self.transport.speed[i] = self.transport_speed(mid, i);
            self.transport.start_momentum[i] =
                Vector3::from(self.q[i].rotate_back(&self.pi[i].into()));
        }
        for e in 0..n {
            self.transport.start[e] = Frame::of(&self.q[e], &self.q[e + 1]);
        }
    }

    /// The iterate's element frames (the end rotations `cay(tau) R_1`, as
    /// the element's end state forms them).
    pub(super) fn transport_end_frames(&mut self) {
        let n = self.problem.elements;
        // (Taken out and put back, so that the closure may read the rod:
        // no allocation.)
        let mut frames = std::mem::take(&mut self.transport.end);
        let end = |i: usize| {
            if !self.moves(i) {
                return self.q[i];
            }
            let tau = [self.z[6 * i + 3], self.z[6 * i + 4], self.z[6 * i + 5]];
            (Quat::cayley(&tau) * self.q[i]).normalized()
        };
        let mut qa = end(0);
        for (e, frame) in frames.iter_mut().enumerate().take(n) {
            let qb = end(e + 1);
            *frame = Frame::of(&qa, &qb);
            qa = qb;
        }
        self.transport.end = frames;
    }

    /// The mean of node `i`'s curvature over the two states, `Kbar_i =
    /// (K_i1 + K_i2)/2`, on elements of length `lh`.
    fn mean_nodal_curvature(&self, i: usize, lh: f64) -> [f64; 3] {
        let n = self.problem.elements;
        let t = &self.transport;
        let mut sum = [0.0; 3];
        let mut count = 0.0;
        for e in [i.wrapping_sub(1), i] {
            if e < n {
                let (k1, k2) = (t.start[e].curvature(lh), t.end[e].curvature(lh));
                for m in 0..3 {
                    sum[m] += k1[m] + k2[m];
                }
                count += 2.0;
            }
        }
        sum.map(|s| s / count)
    }

    /// Node `i`'s rigid body with the transport offset (R4): `pi_2 +=
    /// cay(tau) k c_i R_1 J_i Kbar_i`, `k = 1/theta = 2/(1 + chi)`, and its
    /// tangent at fixed `Kbar_i`, `-[cay(tau) b]x A(tau) / h`; records the
    /// node's mean body momentum for the elements' terms. Free interior
    /// nodes only (the tip's `c` is 0).
    pub(super) fn add_transport_to_rigid_body(
        &mut self,
        i: usize,
        tau: &[f64; 3],
        h: f64,
        lh: f64,
        body: (&mut Vector3<f64>, &mut Matrix3<f64>),
    ) {
        let (spin2, jr) = body;
        if i == 0 || i >= self.problem.elements {
            return;
        }
        let c = self.transport.speed[i];
        let kbar = self.mean_nodal_curvature(i, lh);
        let j = self.body_inertia(i, lh);
        let chi = self.problem.high_frequency_dissipation;
        let k = 2.0 / (1.0 + chi);
        let offset = self.q[i].rotate(&[0, 1, 2].map(|m| k * c * j[m] * kbar[m]));
        let cay = Quat::cayley(tau);
        let turned = Vector3::from(cay.rotate(&offset));
        *spin2 += turned;
        *jr -= turned.cross_matrix() * cayley_spatial_differential(tau) / h;
        let end_body = self.q[i].rotate_back(&cay.rotate_back(&(*spin2).into()));
        self.transport.mean_momentum[i] =
            0.5 * (self.transport.start_momentum[i] + Vector3::from(end_body));
    }

    /// `Lambda_e = sum_(i in e) c_i Pibar_i / 2` over the element's free
    /// interior nodes (R5).
    fn transport_load(&self, e: usize) -> [f64; 3] {
        let n = self.problem.elements;
        let t = &self.transport;
        let mut out = [0.0; 3];
        for i in [e, e + 1] {
            if i >= 1 && i < n {
                for (o, pibar) in out.iter_mut().zip(t.mean_momentum[i].iter()) {
                    *o += 0.5 * t.speed[i] * pibar;
                }
            }
        }
        out
    }

    /// The elements' discrete gradient of `U_e = -Lambda_e . K_e - 1/2 K_e .
    /// Q_e K_e` (R5, R6) into the rotation rows of `res` (the clamped
    /// root's too: the guide's reaction), the free rows' largest term into
    /// `scale[1]`.
    pub(super) fn add_transport_moments(
        &mut self,
        (h, lh): (f64, f64),
        tangent: bool,
        scale: &mut [f64; 2],
    ) {
        let n = self.problem.elements;
        let first = self.first_free();
        let root_q = {
            let (c, j) = (self.transport.speed[0], self.body_inertia(0, lh));
            j.map(|j| c * c * j)
        };
        for e in 0..n {
            let lambda = self.transport_load(e);
            let q = if e == 0 { root_q } else { [0.0; 3] };
            let (f1, f2) = (self.transport.start[e], self.transport.end[e]);
            let (k1, k2) = (f1.curvature(lh), f2.curvature(lh));
            let x1 = [0, 1, 2].map(|m| lambda[m] + q[m] * k1[m]);
            let x2 = [0, 1, 2].map(|m| lambda[m] + q[m] * k2[m]);
            let mean = 0.5 * (f1.moment(&x1, lh) + f2.moment(&x2, lh));
            let tau =
                |i: usize| Vector3::new(self.z[6 * i + 3], self.z[6 * i + 4], self.z[6 * i + 5]);
            let d = 0.5 * (tau(e + 1) - tau(e));
            let change: f64 = (0..3)
                .map(|m| {
                    let dk = k2[m] - k1[m];
                    -lambda[m] * dk - 0.5 * q[m] * dk * (k1[m] + k2[m])
                })
                .sum();
            let d2 = d.norm_squared();
            let moment = if d2 > RIGID_INCREMENT {
                let beta = (change + 2.0 * mean.dot(&d)) / (2.0 * d2);
                mean - beta * d
            } else {
                mean
            };
            if tangent {
                let dk = Vector3::from([0, 1, 2].map(|m| k2[m] - k1[m]));
                let mut dm = 0.5 * (f1.moment_matrix(lh) + f2.moment_matrix(lh));
                if d2 > RIGID_INCREMENT {
                    dm -= d * (2.0 * dm.transpose() * d - dk).transpose() / (2.0 * d2);
                }
                self.add_transport_tangent(e, (h, lh), &dm);
            }
            for (node, sign) in [(e, 1.0), (e + 1, -1.0)] {
                for m in 0..3 {
                    self.res[6 * node + 3 + m] += sign * moment[m];
                }
                if node >= first {
                    scale[1] = scale[1].max(moment.amax());
                }
            }
        }
    }

    /// Books the sub-step's `Phi_rot` change (R7) in `grid_kinetic`, if
    /// the sub-step carries the transport.
    pub(super) fn book_transport_flux(&self, balance: &mut EnergyBalance, lh: f64) {
        if self.transport.on {
            balance.grid_kinetic += self.transport_flux_change(lh);
        }
    }

    /// Element `e`'s part of the transport's tangent (R9): the elements'
    /// moments through `Lambda_e` of the nodes' momenta (`dm_e / dLambda_e =
    /// dm`, `dLambda_e / dtau_i = k c_i J_i R_1,i^T / (4 h)`), and the
    /// nodes' offsets through `Kbar_i` of the element's end curvature
    /// (`dK_e2 = S_2 R_m2^T (A_b dtau_b - A_a dtau_a) / l`, (E5)); free
    /// interior nodes only. The curvature's part in the elements' moments
    /// (of order `Lambda / l` against the stiffness `D / l`) is left out.
    fn add_transport_tangent(&mut self, e: usize, (h, lh): (f64, f64), dm: &Matrix3<f64>) {
        let n = self.problem.elements;
        let chi = self.problem.high_frequency_dissipation;
        let k = 2.0 / (1.0 + chi);
        let mut block = SMatrix::<f64, 12, 12>::zeros();
        let tau = |i: usize| [self.z[6 * i + 3], self.z[6 * i + 4], self.z[6 * i + 5]];
        let end = self.transport.end[e];
        let dk_dtheta = end.section_s() * end.mid.matrix().transpose() / lh;
        let diff = [
            -(dk_dtheta * cayley_spatial_differential(&tau(e))),
            dk_dtheta * cayley_spatial_differential(&tau(e + 1)),
        ];
        for (slot, i) in [(0, e), (1, e + 1)] {
            if i == 0 || i >= n {
                continue;
            }
            let c = self.transport.speed[i];
            let j = Matrix3::from_diagonal(&Vector3::from(self.body_inertia(i, lh)));
            let r1 = self.q[i].matrix();
            let load = dm * (k * c / (4.0 * h)) * j * r1.transpose();
            let offset = Quat::cayley(&tau(i)).matrix() * r1 * j * (k * c / (4.0 * h));
            for (other, sign) in [(0, 1.0), (1, -1.0)] {
                let mut view = block.fixed_view_mut::<3, 3>(6 * other + 3, 6 * slot + 3);
                view += sign * load;
            }
            for (other, d) in diff.iter().enumerate() {
                let mut view = block.fixed_view_mut::<3, 3>(6 * slot + 3, 6 * other + 3);
                view += offset * d;
            }
        }
        let zero = Matrix3::zeros();
        self.jac.add_element(e, &block, [&zero, &zero]);
    }

    /// `Phi_rot(z_2, g_h) - Phi_rot(z_1, g_h)` of the sub-step just solved
    /// (R7): `Phi_rot = sum_i c_i K_i . Pi_i` over the free interior nodes
    /// plus the clamped root's `c_0^2 K_0 . J_0 K_0`, both states on the
    /// midpoint grid (the end state's frames and momenta those of the last
    /// assembly, `q2`, `pi2`).
    fn transport_flux_change(&self, lh: f64) -> f64 {
        let n = self.problem.elements;
        let t = &self.transport;
        let mut sum = 0.0;
        for i in 1..n {
            let c = t.speed[i];
            let (k1, k2) = self.nodal_curvatures_of_step(i, lh);
            let pi1 = t.start_momentum[i];
            let pi2 = self.q2[i].rotate_back(&self.pi2[i].into());
            sum += c * (0..3).map(|m| k2[m] * pi2[m] - k1[m] * pi1[m]).sum::<f64>();
        }
        let (c, j) = (t.speed[0], self.body_inertia(0, lh));
        let (k1, k2) = (t.start[0].curvature(lh), t.end[0].curvature(lh));
        sum + c
            * c
            * (0..3)
                .map(|m| j[m] * (k2[m] - k1[m]) * (k1[m] + k2[m]))
                .sum::<f64>()
    }

    /// Node `i`'s curvature at the start and at the iterate, on `lh`.
    fn nodal_curvatures_of_step(&self, i: usize, lh: f64) -> ([f64; 3], [f64; 3]) {
        let n = self.problem.elements;
        let t = &self.transport;
        let (mut k1, mut k2) = ([0.0; 3], [0.0; 3]);
        let mut count = 0.0;
        for e in [i.wrapping_sub(1), i] {
            if e < n {
                let (a, b) = (t.start[e].curvature(lh), t.end[e].curvature(lh));
                for m in 0..3 {
                    k1[m] += a[m];
                    k2[m] += b[m];
                }
                count += 1.0;
            }
        }
        (k1.map(|k| k / count), k2.map(|k| k / count))
    }
}
