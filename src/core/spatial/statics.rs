//! Static equilibrium of the clamped spatial rod at a fixed length: Newton
//! with adaptive load stepping on the 6x6 block-tridiagonal system, the
//! stability of the solution from the inertia of the tangent, and the way
//! from an unstable solution to a stable one.
//!
//! # Stability
//!
//! The count reported is that of the negative eigenvalues of the symmetric
//! part of the tangent on the free nodes, the Hessian `H` of the strain
//! energy in the increments `(du, dtheta)` (module docs of [`super`]),
//! from the pivot blocks of its block `LDL^T` factorization. Gravity and a
//! dead tip force have a potential (`-f . r`) with no second variation, so
//! for them zero negative eigenvalues is a strict local minimum of the
//! potential energy: stable. A dead moment in 3-D has no potential (its
//! work along a path of rotations depends on the path; Ziegler's
//! non-conservative moments): with one, the count is that of `H` along
//! the exponential-map chart at the solution, not a verdict of Lyapunov
//! stability. A ring rolled up by a dead moment about z reports two (printed
//! by `tests/spatial_statics.rs`).
//!
//! # Leaving an unstable equilibrium
//!
//! Under gravity and a dead tip force (no tip moment: then there is no
//! potential to descend on, and the solution is returned with its count),
//! an unstable solution is left for a stable one by the planar solve's own
//! descent (`core::statics`, whose module docs give the reasons; the load
//! stepping, Newton and the descent are written once there, over the
//! unknowns of either model): along a
//! direction `x` of negative curvature (`x^T H x < 0`: the eigenvector of
//! the most negative eigenvalue of the pivot blocks of `H`'s block `LDL^T`
//! factorization carried back through the factor), once on each side, by
//! a doubling line search on the potential `Pi = sum W_e - f . r`, then a
//! descent on `Pi` by proximal steps (backward Euler steps of the gradient
//! flow, each solved by Newton: `core::statics`), here with the matrix
//! `H + mu |diag H|`, the distance from the step's start `x - x_k` the sum of
//! its Newton increments, every update through the exponential map (with
//! the symmetric `H` in place of the consistent tangent the inner Newton
//! converges linearly off equilibrium; the consistent one, tried, saved
//! under a tenth of the steps); plain Newton is tried every eighth step
//! and whenever `H` is definite. Of the stable equilibria
//! found on the two sides the one of lower potential is kept, and the
//! solution says which unstable one it left
//! ([`SpatialStaticSolution::left_unstable`]). Checked against Greenhill's
//! self-weight column and Prandtl's lateral-torsional buckling of a strip
//! on edge (`tests/spatial_statics.rs`).
//!
//! # The symmetric descent
//!
//! The default strip of issue 21 stood upright at 2.5 m (`EA L^2 / EI` of
//! 2e7) is past its critical load in both planes (2.3 times `q L^3 / EI_z
//! = 7.837` in the plane, 1.9 times out of it): the straight solution has
//! two negative eigenvalues. With the imperfection in the plane the loads
//! are their own mirror image in the x-y plane (`z -> -z`), and so is the
//! saddle the load stepping reaches (`z`, `qx`, `qy` exact zeros). In
//! exact arithmetic the descent from it stays in that plane: the gradient
//! of a mirror-symmetric potential at a symmetric shape is symmetric, the
//! Hessian maps symmetric vectors to symmetric ones, and an eigenvector of
//! a simple eigenvalue is either symmetric or antisymmetric. In floating
//! point it did not: the eigenvector of the pivot block
//! (`symmetric_eigen` of a 6x6 block whose in-plane and out-of-plane
//! unknowns interleave) carries round-off out of the plane, the
//! out-of-plane mode, unstable along most of the in-plane path, amplified
//! it step by step to 1e-4 to 1e-3 in `z` and the rotations about x and y,
//! and the descent wandered between one, two and three negative
//! eigenvalues: about 2,650 steps on each side (2,640 and 2,667; at 4 m,
//! 4,059 and 4,103) where the planar solve needs 541 and 631 (1,320 at 4
//! m without the imperfection), and the Newton tries on the way left from
//! those points with first increments out of the plane of 10 to 5,000 (the
//! out-of-plane tangent near singular). The descent is now kept in the fixed-point subspace of
//! the symmetry, the way a symmetric bifurcation problem is solved on the
//! subspace its symmetry group leaves fixed (Healey 1988, "A
//! group-theoretic approach to computational bifurcation problems with
//! symmetry", Comput. Methods Appl. Mech. Engrg. 67, 257-295). The strain
//! energy is mirror symmetric in both planes through the straight rod's
//! axis and a section axis (the reflected shape `S r`, `S R S` has strains
//! `S Gamma` and `-S K`, and the section's stiffnesses are diagonal in its
//! axes); for each such plane that leaves the loads unchanged
//! (x-y when gravity, tip force and moment have no part that reverses
//! under `z -> -z`; x-z likewise under `y -> -y`) and each shape that is
//! exactly its own mirror image there, the direction of negative curvature
//! is made exactly symmetric or exactly antisymmetric (whichever part is
//! the larger: the other is round-off), and a descent step's reversed part
//! is set to zero. Leaving along an antisymmetric direction breaks the
//! symmetry, and from there on nothing is projected: only round-off is
//! ever removed. Measured (the upright default strip of
//! `tests/spatial_statics.rs`, the imperfection in the plane): 560 and 485
//! steps at 2.5 m, 1,311 and 1,236 at 4 m, the planar solve's counts; the
//! two descents' Newton iterations 5,557 before, 3,016 after at 2.5 m
//! (with the proximal steps of `core::statics`: 176 and 168 steps at 2.5
//! m, 272 and 269 at 4 m, the planar solve's 49 and 82; 1,895 Newton
//! iterations at 2.5 m). The
//! shape is the planar model's buckled shape to 1e-12 at every node, out
//! of the plane exactly zero (before: 1e-25).
//!
//! Where no mirror plane leaves the loads unchanged (an imperfection out
//! of the plane and in it, or one out of the plane only once the descent
//! has left along the in-plane mode), the path is a spatial one. With the
//! Levenberg-Marquardt descent of before it took about 2,650 steps a side
//! at 2.5 m (2,731 with the imperfection out of the plane, 2,624 and 2,621
//! with it in both) and about 4,150 at 4 m (4,126; 4,095 and 4,188), the
//! first out-of-plane Newton increments of its tries 10 to 5,000 (the
//! out-of-plane tangent near singular along the way) against 0.04-0.3 in
//! the plane, and a limit of 8,000 steps. With the proximal steps of
//! `core::statics`: 283 a side at 2.5 m (283 and 283 out of the plane,
//! 293 and 296 in both), 452 at 4 m (452; 451 and 448), at 4.7 to 5
//! Newton iterations each (2.5 m, both: 2,766 iterations for the two
//! sides, 5,444 before); the strip on edge at 1.3 times Prandtl's load,
//! whose descent leaves the plane along its lateral-torsional mode, 429
//! (628 before). The limit is now 1,000 steps a side. The stable shape
//! is near the in-plane buckled one (`z` of the tip 3e-3 m at 2.5 m), its
//! in-plane difference from the planar model's shape of second order in
//! the imperfection out of the plane (`tests/spatial_statics.rs`).

//! Newton from the previous load step's equilibrium is a total-position
//! Newton: its first increment is the linear solution, which stretches the
//! stiff axis for large rotations (`EA L^2 / EI` of 10^4 and more) and
//! takes up to about 20 iterations before the quadratic convergence sets in
//! (the ring: about 23 per load step of pi/4); the load stepping keeps such
//! steps, and grows its increment only after an easy one.

use nalgebra::{Matrix6, SMatrix, Vector6};

use super::element::{force_and_tangent, ElementState, SpatialSection};
use super::linalg::SpatialTridiagonal;
use super::rotation::Quat;
use crate::core::statics::{
    follow, largest_relative_entry, leave_if_unstable, LoadFactor, StaticSystem,
};

/// Dead loads of a spatial static solve, multiplied together by the load
/// factor; components in the axes of `boom_base` (x along the guide, y up,
/// z out of the plane).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialLoad {
    /// Gravitational acceleration [m/s^2].
    pub gravity: [f64; 3],
    /// Force at the tip node \[N\].
    pub tip_force: [f64; 3],
    /// Moment at the tip node (a dead moment: its vector is fixed in
    /// space) [N m].
    pub tip_moment: [f64; 3],
}

/// A clamped spatial rod of given length and mesh, straight along x in its
/// reference state, section axes those of `boom_base` at the root.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialStaticProblem {
    pub section: SpatialSection,
    /// [kg/m]
    pub mass_per_length: f64,
    /// \[m\]
    pub length: f64,
    pub elements: usize,
    pub load: SpatialLoad,
    /// Relative Newton tolerance on residual and increment.
    pub tolerance: f64,
    pub max_iterations: u32,
}

/// Position and section orientation of one node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialNodePose {
    /// `[x, y, z]` \[m\].
    pub position: [f64; 3],
    /// The section's rotation from the axes of `boom_base` as a unit
    /// quaternion `[w, x, y, z]`, `w >= 0`.
    pub rotation: [f64; 4],
}

impl SpatialNodePose {
    /// The section rotation as a matrix (columns: the section's axes).
    pub fn rotation_matrix(&self) -> nalgebra::Matrix3<f64> {
        let [w, x, y, z] = self.rotation;
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z))
            .to_rotation_matrix()
            .into_inner()
    }
}

/// The stress resultants of one element in its section frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialElementForces {
    /// `C Gamma`: normal force, shear along y, shear along z \[N\].
    pub force: [f64; 3],
    /// `D K`: torque, bending moment about y, about z [N m].
    pub moment: [f64; 3],
}

/// Equilibrium shape and stress resultants.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialStaticSolution {
    pub length: f64,
    /// Root first.
    pub nodes: Vec<SpatialNodePose>,
    pub elements: Vec<SpatialElementForces>,
    pub load_steps: u32,
    pub newton_iterations: u32,
    /// The strain energy `sum W_e` of the shape \[J\].
    pub strain_energy: f64,
    /// The number of negative eigenvalues of the symmetric tangent (the
    /// Hessian of the strain energy in the nodal increments) on the free
    /// nodes: 0 for a stable equilibrium. A singular pivot block counts as
    /// one.
    pub negative_eigenvalues: usize,
    /// The unstable equilibrium the load stepping reached first, when this
    /// stable one was found by leaving it along its unstable mode.
    pub left_unstable: Option<SpatialUnstableEquilibrium>,
}

/// An unstable equilibrium the spatial static solve left for a stable one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialUnstableEquilibrium {
    /// Its number of negative eigenvalues of the symmetric tangent.
    pub negative_eigenvalues: usize,
    pub tip: SpatialNodePose,
}

impl SpatialStaticSolution {
    pub fn tip(&self) -> SpatialNodePose {
        *self.nodes.last().expect("at least two nodes")
    }

    pub fn is_stable(&self) -> bool {
        self.negative_eigenvalues == 0
    }
}

/// The load stepping could not reach the full load.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "spatial static solve failed at load factor {load_factor:.4}: scaled residual \
     {residual:.3e} after {iterations} Newton iterations (load increment cut to {increment:.2e})"
)]
pub struct SpatialStaticError {
    pub load_factor: f64,
    pub residual: f64,
    pub iterations: u32,
    pub increment: f64,
}

/// Positions and rotations of all nodes.
#[derive(Debug, Clone, PartialEq, Default)]
struct Configuration {
    r: Vec<[f64; 3]>,
    q: Vec<Quat<f64>>,
}

impl Configuration {
    fn element(&self, e: usize) -> ElementState {
        ElementState {
            ra: self.r[e],
            qa: self.q[e],
            rb: self.r[e + 1],
            qb: self.q[e + 1],
        }
    }

    /// Whether the shape is its own mirror image in `reflection` exactly:
    /// its components that the reflection reverses all zero.
    fn is_mirror_symmetric(&self, reflection: Reflection) -> bool {
        let [p, a, b] = reflection.reversed();
        self.r.iter().all(|r| r[p] == 0.0)
            && self.q.iter().all(|q| {
                let v = q.to_array();
                v[a - 2] == 0.0 && v[b - 2] == 0.0
            })
    }

    /// `r += t dr`, `R -> exp(t dtheta) R` for the nodes `1..`.
    fn update(&mut self, dx: &[f64], t: f64) {
        for i in 1..self.r.len() {
            for k in 0..3 {
                self.r[i][k] += t * dx[6 * i + k];
            }
            let dtheta = [6 * i + 3, 6 * i + 4, 6 * i + 5].map(|j| t * dx[j]);
            self.q[i] = (Quat::exp(&dtheta) * self.q[i]).normalized();
        }
    }
}

/// A mirror plane through the rod's straight axis (module docs, "The
/// symmetric descent").
#[derive(Debug, Clone, Copy, PartialEq)]
enum Reflection {
    /// `z -> -z`: the guide's x-y plane.
    OutOfPlane,
    /// `y -> -y`: the x-z plane.
    InPlane,
}

impl Reflection {
    /// The unknowns of a node (`dx, dy, dz, dtheta_x, dtheta_y, dtheta_z`)
    /// that the reflection reverses: the position across the plane and
    /// the two rotations about axes in it (a rotation's axial vector
    /// reflects as `-S theta`).
    fn reversed(self) -> [usize; 3] {
        match self {
            Self::OutOfPlane => [2, 3, 4],
            Self::InPlane => [1, 3, 5],
        }
    }

    /// The reflections that leave the loads unchanged (with a tip moment,
    /// the components of the moment, an axial vector, as above).
    fn of_load(load: &SpatialLoad) -> Vec<Self> {
        let [g, f, m] = [load.gravity, load.tip_force, load.tip_moment];
        let mut mirrors = Vec::new();
        if g[2] == 0.0 && f[2] == 0.0 && m[0] == 0.0 && m[1] == 0.0 {
            mirrors.push(Self::OutOfPlane);
        }
        if g[1] == 0.0 && f[1] == 0.0 && m[0] == 0.0 && m[2] == 0.0 {
            mirrors.push(Self::InPlane);
        }
        mirrors
    }

    /// The larger entry of `v`'s part that the reflection reverses and of
    /// the part it keeps (positions relative to `length`, angles in
    /// radians), over the nodes `1..`; `scratch` is overwritten.
    fn parts(self, v: &[f64], length: f64, scratch: &mut [f64]) -> (f64, f64) {
        let mut part = |odd: bool| {
            scratch.clone_from_slice(v);
            self.clear(scratch, !odd);
            largest_relative_entry(scratch, 6, 3, length)
        };
        (part(true), part(false))
    }

    /// Sets `v`'s reversed part (`odd`) or kept part to zero.
    fn clear(self, v: &mut [f64], odd: bool) {
        let reversed = self.reversed();
        for (i, x) in v.iter_mut().enumerate() {
            if reversed.contains(&(i % 6)) == odd {
                *x = 0.0;
            }
        }
    }
}

/// Solves the spatial static problem.
pub fn solve_spatial_static(
    problem: &SpatialStaticProblem,
) -> Result<SpatialStaticSolution, SpatialStaticError> {
    let n = problem.elements;
    let mut system = System::new(problem);
    let l = system.l;
    let mut config = Configuration {
        r: (0..=n).map(|i| [i as f64 * l, 0.0, 0.0]).collect(),
        q: vec![Quat::identity(); n + 1],
    };
    let (load_steps, mut newton_iterations) =
        follow(&mut system, &mut config).map_err(|f| SpatialStaticError {
            load_factor: f.load_factor,
            residual: f.residual,
            iterations: f.iterations,
            increment: f.increment,
        })?;
    let mut negative_eigenvalues = system.inertia(&config).0;
    // A dead moment has no potential to descend on (module docs).
    let conservative = problem.load.tip_moment == [0.0; 3];
    let left = conservative
        .then(|| leave_if_unstable(&mut system, &mut config, negative_eigenvalues))
        .flatten();
    let left_unstable = left.map(|left| {
        newton_iterations += left.iterations;
        negative_eigenvalues = 0;
        SpatialUnstableEquilibrium {
            negative_eigenvalues: left.negative_eigenvalues,
            tip: pose(&left.saddle, n),
        }
    });
    let nodes = (0..=n).map(|i| pose(&config, i)).collect();
    let elements = (0..n)
        .map(|e| {
            let (force, moment) = config.element(e).strains(l).resultants(&problem.section);
            SpatialElementForces { force, moment }
        })
        .collect();
    let strain_energy = (0..n)
        .map(|e| config.element(e).energy(&problem.section, l))
        .sum();
    Ok(SpatialStaticSolution {
        length: problem.length,
        nodes,
        elements,
        load_steps,
        newton_iterations,
        strain_energy,
        negative_eigenvalues,
        left_unstable,
    })
}

fn pose(config: &Configuration, i: usize) -> SpatialNodePose {
    SpatialNodePose {
        position: config.r[i],
        rotation: config.q[i].with_positive_scalar().to_array(),
    }
}

/// The discrete problem and the storage of its Newton iterations, allocated
/// once (`clone_from` between equal lengths reuses the storage).
struct System<'a> {
    problem: &'a SpatialStaticProblem,
    l: f64,
    /// The full load, lumped at the nodes (6 per node), and the current
    /// step's.
    loads: LoadFactor,
    jac: SpatialTridiagonal,
    /// The symmetric part of `jac` (the Hessian `H`), for the inertia, the
    /// direction of negative curvature and the descent.
    hessian: SymmetricBlocks,
    /// A direction of negative curvature after [`Self::inertia`].
    direction: Vec<f64>,
    /// The residual `S - load`, then Newton's increment.
    r: Vec<f64>,
    /// The step of the descent.
    step: Vec<f64>,
    /// The mirror planes of the loads (module docs, "The symmetric
    /// descent").
    mirrors: Vec<Reflection>,
    /// The proximal step's metric `|diag H|` and accumulated increment.
    metric: Vec<f64>,
    offset: Vec<f64>,
}

impl<'a> System<'a> {
    fn new(problem: &'a SpatialStaticProblem) -> Self {
        let n = problem.elements;
        let l = problem.length / n as f64;
        let dofs = 6 * (n + 1);
        let mut f_ext = vec![0.0; dofs];
        let weight = problem.mass_per_length * 0.5 * l;
        for e in 0..n {
            for node in [e, e + 1] {
                for k in 0..3 {
                    f_ext[6 * node + k] += weight * problem.load.gravity[k];
                }
            }
        }
        for k in 0..3 {
            f_ext[6 * n + k] += problem.load.tip_force[k];
            f_ext[6 * n + 3 + k] += problem.load.tip_moment[k];
        }
        Self {
            problem,
            l,
            loads: LoadFactor::new(f_ext),
            jac: SpatialTridiagonal::new(n + 1),
            hessian: SymmetricBlocks::new(n + 1),
            direction: vec![0.0; dofs],
            r: vec![0.0; dofs],
            step: vec![0.0; dofs],
            mirrors: Reflection::of_load(&problem.load),
            metric: vec![0.0; dofs],
            offset: vec![0.0; dofs],
        }
    }

    /// Assembles the tangent into `jac` and `r = S - load`; returns the
    /// residual scaled by the larger of the applied load, the internal force
    /// and the round-off level of the internal force (as the planar solve).
    fn assemble(&mut self, config: &Configuration) -> f64 {
        let (s, l) = (&self.problem.section, self.l);
        let roundoff = 64.0 * f64::EPSILON / self.problem.tolerance;
        let stiffest = s
            .axial
            .max(s.shear_y)
            .max(s.shear_z)
            .max(s.torsion.max(s.bending_y).max(s.bending_z) / l);
        let load_scale = self
            .loads
            .current
            .iter()
            .fold(0.0f64, |acc, v| acc.max(v.abs()))
            .max(roundoff * (self.problem.length / l) * stiffest);
        self.jac.clear();
        self.hessian.clear();
        self.r.fill(0.0);
        let mut internal_scale: f64 = 0.0;
        for e in 0..self.problem.elements {
            let t = force_and_tangent(s, &config.element(e), l);
            for i in 0..12 {
                self.r[6 * e + i] += t.force[i];
                internal_scale = internal_scale.max(t.force[i].abs());
            }
            self.jac.add_element(e, &t.hessian, [&t.skew_a, &t.skew_b]);
            self.hessian.add_element(e, &t.hessian);
        }
        for (r, f) in self.r.iter_mut().zip(&self.loads.current) {
            *r -= f;
        }
        self.r[6..].iter().fold(0.0f64, |acc, v| acc.max(v.abs())) / load_scale.max(internal_scale)
    }
}

impl System<'_> {
    /// Keeps the descent's step from a mirror-symmetric shape symmetric: its
    /// reversed part, round-off where the loads and the shape are mirror
    /// symmetric, set to zero (module docs, "The symmetric descent").
    fn keep_symmetric(&self, config: &Configuration, step: &mut [f64]) {
        for &mirror in &self.mirrors {
            if config.is_mirror_symmetric(mirror) {
                mirror.clear(step, true);
            }
        }
    }

    /// The direction of negative curvature from a mirror-symmetric shape
    /// made exactly symmetric or exactly antisymmetric, whichever part of
    /// it is the larger (an eigenvector of the symmetric problem is one or
    /// the other; the other part is round-off).
    fn purify_direction(&mut self, config: &Configuration) {
        for &mirror in &self.mirrors {
            if config.is_mirror_symmetric(mirror) {
                let (odd, even) =
                    mirror.parts(&self.direction, self.problem.length, &mut self.step);
                mirror.clear(&mut self.direction, odd <= even);
            }
        }
    }

    /// The number of negative eigenvalues of `H` at `config` under the full
    /// load, with a direction of negative curvature in `self.direction`
    /// (and the scaled residual there). A singular pivot block counts as
    /// one negative eigenvalue.
    fn inertia(&mut self, config: &Configuration) -> (usize, f64) {
        self.set_full_load();
        let residual = self.assemble(config);
        let negative = self.jac.negative_eigenvalues(1);
        if negative > 0 && self.hessian.factor(0.0, &mut self.direction).is_none() {
            // A singular pivot block: no direction to leave along.
            self.direction.fill(0.0);
        }
        (negative, residual)
    }

    /// The potential energy `sum W_e - f . r` under the full load (gravity
    /// and the tip force; a dead moment has none, see the module docs).
    fn potential(&self, config: &Configuration) -> f64 {
        self.strain_energy(config) - self.load_work(config).0
    }

    fn strain_energy(&self, config: &Configuration) -> f64 {
        (0..self.problem.elements)
            .map(|e| config.element(e).energy(&self.problem.section, self.l))
            .sum()
    }

    /// `f . r` over the nodes, and the sum of its terms' magnitudes.
    fn load_work(&self, config: &Configuration) -> (f64, f64) {
        let (mut signed, mut absolute) = (0.0, 0.0);
        for (i, r) in config.r.iter().enumerate() {
            for (k, x) in r.iter().enumerate() {
                let w = self.loads.full[6 * i + k] * x;
                signed += w;
                absolute += w.abs();
            }
        }
        (signed, absolute)
    }
}

impl StaticSystem for System<'_> {
    type State = Configuration;

    fn newton_limits(&self) -> (f64, u32) {
        (self.problem.tolerance, self.problem.max_iterations)
    }

    fn loads(&mut self) -> &mut LoadFactor {
        &mut self.loads
    }

    fn assemble(&mut self, config: &Configuration) -> f64 {
        System::assemble(self, config)
    }

    fn newton_update(&mut self, config: &mut Configuration) -> Option<f64> {
        for v in self.r.iter_mut() {
            *v = -*v;
        }
        self.jac.solve_in_place(1, &mut self.r).ok()?;
        config.update(&self.r, 1.0);
        Some(largest_relative_entry(&self.r, 6, 3, self.problem.length))
    }

    fn descent_inertia(&mut self, config: &Configuration) -> Option<(usize, f64)> {
        let (negative, residual) = self.inertia(config);
        residual.is_finite().then_some((negative, residual))
    }

    fn negative_eigenvalues(&mut self, config: &Configuration) -> usize {
        self.inertia(config).0
    }

    fn potential(&self, config: &Configuration) -> f64 {
        System::potential(self, config)
    }

    fn potential_round_off(&self, config: &Configuration) -> f64 {
        64.0 * f64::EPSILON * (self.strain_energy(config) + self.load_work(config).1)
    }

    fn begin_proximal(&mut self, config: &Configuration) {
        self.set_full_load();
        self.assemble(config);
        for (i, d) in self.hessian.diag.iter().enumerate() {
            for j in 0..6 {
                self.metric[6 * i + j] = d[(j, j)].abs();
            }
        }
        self.offset.fill(0.0);
    }

    fn proximal_update(&mut self, config: &mut Configuration, shift: f64) -> Option<Option<f64>> {
        if !self.assemble(config).is_finite() {
            return None;
        }
        for ((s, r), (d, x)) in self
            .step
            .iter_mut()
            .zip(&self.r)
            .zip(self.metric.iter().zip(&self.offset))
        {
            *s = -(r + shift * d * x);
        }
        if self.hessian.factor(shift, &mut self.direction) != Some(0) {
            return Some(None);
        }
        self.hessian.solve_in_place(&mut self.step);
        let mut step = std::mem::take(&mut self.step);
        self.keep_symmetric(config, &mut step);
        self.step = step;
        config.update(&self.step, 1.0);
        for (o, d) in self.offset.iter_mut().zip(&self.step) {
            *o += d;
        }
        Some(Some(largest_relative_entry(
            &self.step,
            6,
            3,
            self.problem.length,
        )))
    }

    fn direction_size(&self) -> f64 {
        largest_relative_entry(&self.direction, 6, 3, self.problem.length)
    }

    fn displace(&mut self, config: &Configuration, t: f64, trial: &mut Configuration) {
        self.purify_direction(config);
        trial.clone_from(config);
        trial.update(&self.direction, t);
    }
}

/// The symmetric block-tridiagonal Hessian `H` of the free nodes `1..`
/// (6x6 blocks), its block `LDL^T` factorization `H = P D P^T`, `P^T = I +
/// superdiag(W_i)`, `D = diag(D'_i)` (the block Thomas elimination of a
/// symmetric matrix), and from it the inertia (Sylvester's law: the
/// negative eigenvalues of the pivot blocks `D'_i`), a direction of
/// negative curvature and the solve.
struct SymmetricBlocks {
    diag: Vec<Matrix6<f64>>,
    /// `lower[i]` couples node `i` to `i - 1`.
    lower: Vec<Matrix6<f64>>,
    /// The factorization: the pivot blocks' LU and `W_i = D'_i^-1 U_i`.
    pivots: Vec<nalgebra::LU<f64, nalgebra::Const<6>, nalgebra::Const<6>>>,
    w: Vec<Matrix6<f64>>,
}

impl SymmetricBlocks {
    fn new(nodes: usize) -> Self {
        Self {
            diag: vec![Matrix6::zeros(); nodes],
            lower: vec![Matrix6::zeros(); nodes],
            pivots: Vec::with_capacity(nodes),
            w: vec![Matrix6::zeros(); nodes],
        }
    }

    fn clear(&mut self) {
        for m in self.diag.iter_mut().chain(&mut self.lower) {
            m.fill(0.0);
        }
    }

    fn add_element(&mut self, e: usize, hessian: &SMatrix<f64, 12, 12>) {
        self.diag[e] += hessian.fixed_view::<6, 6>(0, 0);
        self.lower[e + 1] += hessian.fixed_view::<6, 6>(6, 0);
        self.diag[e + 1] += hessian.fixed_view::<6, 6>(6, 6);
    }

    /// Factors `H + shift |diag H|` on the nodes `1..`: the number of its
    /// negative eigenvalues, `None` for a singular pivot block. Where there
    /// are some, `direction` receives `x` with `P^T x = z`, `z` zero but for
    /// the eigenvector `v` of the most negative eigenvalue `lambda` of the
    /// pivot blocks, so that `x^T (H + shift |diag H|) x = lambda < 0`.
    fn factor(&mut self, shift: f64, direction: &mut [f64]) -> Option<usize> {
        let n = self.diag.len();
        self.pivots.clear();
        let (mut negative, mut most) = (0, (0.0, 0, Vector6::zeros()));
        for i in 1..n {
            let mut d = self.diag[i];
            for j in 0..6 {
                d[(j, j)] += shift * self.diag[i][(j, j)].abs();
            }
            if i > 1 {
                d -= self.lower[i] * self.w[i - 1];
            }
            let d = (d + d.transpose()) * 0.5;
            let eigen = d.symmetric_eigen();
            for (k, &lambda) in eigen.eigenvalues.iter().enumerate() {
                if lambda < 0.0 {
                    negative += 1;
                    if lambda < most.0 {
                        most = (lambda, i, eigen.eigenvectors.column(k).into_owned());
                    }
                }
            }
            let lu = d.lu();
            if !lu.is_invertible() {
                return None;
            }
            if i + 1 < n {
                self.w[i] = self.lower[i + 1].transpose();
                lu.solve_mut(&mut self.w[i]);
            }
            self.pivots.push(lu);
        }
        direction.fill(0.0);
        if negative > 0 {
            let (_, k, v) = most;
            direction[6 * k..6 * k + 6].copy_from_slice(v.as_slice());
            for i in (1..k).rev() {
                let next = Vector6::from_column_slice(&direction[6 * (i + 1)..6 * i + 12]);
                let x = -(self.w[i] * next);
                direction[6 * i..6 * i + 6].copy_from_slice(x.as_slice());
            }
        }
        Some(negative)
    }

    /// Solves with the last factorization, in place, on the nodes `1..`
    /// (the root's entries set to zero).
    fn solve_in_place(&self, b: &mut [f64]) {
        let n = self.diag.len();
        b[..6].fill(0.0);
        let mut previous = Vector6::zeros();
        for i in 1..n {
            let mut g = Vector6::from_column_slice(&b[6 * i..6 * i + 6]);
            if i > 1 {
                g -= self.lower[i] * previous;
            }
            self.pivots[i - 1].solve_mut(&mut g);
            b[6 * i..6 * i + 6].copy_from_slice(g.as_slice());
            previous = g;
        }
        let mut next = Vector6::zeros();
        for i in (1..n).rev() {
            let mut x = Vector6::from_column_slice(&b[6 * i..6 * i + 6]);
            if i + 1 < n {
                x -= self.w[i] * next;
            }
            b[6 * i..6 * i + 6].copy_from_slice(x.as_slice());
            next = x;
        }
    }
}
