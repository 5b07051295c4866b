//! The Newton system of one sub-step (Eqs. 43-46 with the discrete
//! internal force of [`crate::core::element`]).
//!
//! The grid of a sub-step is fixed during its Newton iterations, so the
//! kinetic coefficients of every element (`M2`, `M3` and the kinetic part
//! of `E`) are computed once per sub-step ([`ElementKinetics::of_grid`]),
//! and so are the start shapes of the elements. Each assembly is one pass
//! over the elements: the end shape of an element is advanced from its
//! start shape (no library call, see `ElementShape::advanced`), `a`, `b`
//! and the blocks of `E` of a node are accumulated while its two elements
//! are visited and, as soon as a node is complete, its residual and
//! `p2 = a + h/2 b` are written and its block row is handed to the linear
//! solver. The block Thomas elimination
//! ([`crate::core::linalg::BlockThomas`]) consumes the rows in that order,
//! so `E` is never stored; only the back substitution is left for after
//! the pass. faer's LU, which needs the whole matrix, gets the rows stored.

use nalgebra::{Matrix3, Vector2, Vector3};

use crate::core::element::{self, ElementShape, SectionStiffness, StressWeights};
use crate::core::grid::GridInstant;
#[cfg(feature = "faer-lu")]
use crate::core::linalg::BlockTridiagonal;
use crate::core::linalg::{BlockRow, BlockThomas};

/// Per-element kinetic coefficients of a sub-step: `M2 = [[-wa, wa], [-wb,
/// wb]]`, `M3 = s3 [1 -1; -1 1]` per unit density, and the kinetic part of
/// the tangent, `[[g_same, g_ab], [g_ba, g_same]]`.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct ElementKinetics {
    wa: f64,
    wb: f64,
    s3: f64,
    g_same: f64,
    g_ab: f64,
    g_ba: f64,
}

impl ElementKinetics {
    /// The coefficients of every element over a sub-step of length `h` on
    /// the midpoint grid `mid`: the kinetic matrices of Eq. (31) (see
    /// [`GridInstant::element_kinetic`]) written out, per unit density,
    /// `M1 = [l3 l6; l6 l3]`, `M2 = [[-wa, wa], [-wb, wb]]`,
    /// `M3 = s [1 -1; -1 1]`, the same for the three fields. Their part of
    /// the tangent, `G = -M1/h - M2/2 + M2^T/2 + h/4 M3`, is
    /// `[[g_same, g_ab], [g_ba, g_same]]`.
    ///
    /// With the high-frequency dissipation `chi` (module docs of
    /// [`super`]) the residual weighs `b` by `theta h`, `theta = (1 +
    /// chi)/2`, and gains `-chi/2 M2 (q2 - q1)`: the tangent's kinetic part
    /// is then `-M1/h - theta M2 + theta M2^T + theta h/2 M3` (at `chi = 0`
    /// the same numbers as above, bit for bit).
    pub fn of_grid(out: &mut [ElementKinetics], h: f64, mid: &GridInstant, theta: f64) {
        let l = mid.element_length();
        let inv_h = 1.0 / h;
        let quarter_h = 0.5 * theta * h;
        let (l3, l6) = (l / 3.0, l / 6.0);
        let inv_3l = 1.0 / (3.0 * l);
        let mut cb = mid.transport_speed(0);
        for (e, kinetics) in out.iter_mut().enumerate() {
            let ca = cb;
            cb = mid.transport_speed(e + 1);
            let wa = ca / 3.0 + cb / 6.0;
            let wb = ca / 6.0 + cb / 3.0;
            let s3 = (ca * ca + ca * cb + cb * cb) * inv_3l;
            *kinetics = ElementKinetics {
                wa,
                wb,
                s3,
                g_same: -l3 * inv_h + quarter_h * s3,
                g_ab: -l6 * inv_h - theta * (wa + wb) - quarter_h * s3,
                g_ba: -l6 * inv_h + theta * (wa + wb) - quarter_h * s3,
            };
        }
    }
}

/// Where the assembly puts each node's block row of the tangent `E` and
/// the right-hand side `-r` of the Newton system, as soon as the node's two
/// elements are done: returns what to keep in `r` for that node.
pub(super) trait TangentSink {
    /// Whether the tangent is wanted at all.
    const WANTS_TANGENT: bool;
    fn row(&mut self, row: BlockRow, residual: Vector3<f64>) -> Vector3<f64>;
    /// [`Self::row`] with three more right-hand sides `columns` (the
    /// projection's columns `U`, module docs of [`super`]): returns what to
    /// keep of each. A sink that stores the matrix keeps `columns` as they
    /// are, to be solved with the matrix afterwards.
    #[inline]
    fn row_with_columns(
        &mut self,
        row: BlockRow,
        residual: Vector3<f64>,
        columns: Matrix3<f64>,
    ) -> (Vector3<f64>, Matrix3<f64>) {
        (self.row(row, residual), columns)
    }
}

/// A residual-only assembly: `r` keeps the residual.
pub(super) struct NoTangent;

impl TangentSink for NoTangent {
    const WANTS_TANGENT: bool = false;
    #[inline]
    fn row(&mut self, _: BlockRow, residual: Vector3<f64>) -> Vector3<f64> {
        residual
    }
}

/// The block Thomas solve eliminates each row as it comes.
impl TangentSink for BlockThomas {
    const WANTS_TANGENT: bool = true;
    #[inline]
    fn row(&mut self, row: BlockRow, residual: Vector3<f64>) -> Vector3<f64> {
        self.eliminate(row, -residual)
    }
    #[inline]
    fn row_with_columns(
        &mut self,
        row: BlockRow,
        residual: Vector3<f64>,
        columns: Matrix3<f64>,
    ) -> (Vector3<f64>, Matrix3<f64>) {
        self.eliminate_with_columns(row, -residual, columns)
    }
}

/// faer's LU needs the whole matrix: the rows are stored.
#[cfg(feature = "faer-lu")]
impl TangentSink for BlockTridiagonal {
    const WANTS_TANGENT: bool = true;
    #[inline]
    fn row(&mut self, row: BlockRow, residual: Vector3<f64>) -> Vector3<f64> {
        self.set_row(row);
        -residual
    }
}

/// A tip body's part of the tip node's row (module docs of [`super`],
/// "The tip body").
#[derive(Debug, Clone, Copy)]
pub(super) struct TipLoad {
    /// `(m, m, Jz)`, lumped on the tip node's diagonal of `M1`.
    pub inertia: [f64; 3],
    /// Its weight `m g` [N].
    pub weight: Vector2<f64>,
}

/// The projection of the velocity term off the rigid motions in free
/// flight (module docs of [`super`], (P1)-(P4)) or about the axis of a
/// free hub ((P6)).
#[derive(Debug, Clone, Copy)]
pub(super) struct Projection<'a> {
    /// `M1 dq` of the iterate's translations, 3 per node (the rotation's
    /// entry unused), the tip body's mass included.
    pub m1dq: &'a [f64],
    /// The lumped masses `m_i` (rows of `M1` summed), 1 per node.
    pub mass: &'a [f64],
    /// The centre of mass's step `dc` of the iterate.
    pub centre: Vector2<f64>,
    /// The translations' rate `t = sum_i dw_i / M` of the iterate.
    pub translation: Vector2<f64>,
    /// The rotation's `beta` of the iterate (0 for increments all equal).
    pub beta: f64,
    /// On a free hub: the rotation about the hub axis of the free nodes'
    /// increments relative to the root's drag, `J (dq_j - s_j dq_0)`
    /// (module docs of [`super`], (P6); `s` in [`StepSystem::drag`]):
    /// `centre` and `translation` zero, `m1dq` of those increments, the
    /// prescribed root's rows and entries left out, and the moving grid's
    /// transport terms in the rotation's column of `C`.
    pub about_axis: bool,
    /// The root's step `dq_0` (free hub).
    pub root_step: Vector2<f64>,
}

/// Where a projected assembly puts the rank-3 part of its tangent, three
/// columns of `dofs` (3 per node) each, the rotation's first: `u` holds the
/// columns of `U` on entry and what the sink keeps of them on return; `c`
/// receives the columns of `C` (module docs of [`super`], (P4)).
pub(super) struct LowRank<'a> {
    pub u: &'a mut [f64],
    pub c: &'a mut [f64],
    pub dofs: usize,
}

/// The data of one sub-step's Newton system (Eqs. 43-46).
pub(super) struct StepSystem<'a> {
    pub q1: &'a [f64],
    pub q2: &'a [f64],
    pub p1: &'a [f64],
    pub kinetics: &'a [ElementKinetics],
    /// Element shapes of `q1`.
    pub shapes1: &'a [ElementShape],
    pub stiffness: &'a SectionStiffness,
    pub weights: StressWeights,
    pub density: &'a [f64; 3],
    /// Gravity load of half an element, lumped on each of its nodes.
    pub gravity_node: Vector2<f64>,
    /// The tip body, if any.
    pub tip: Option<TipLoad>,
    pub element_length: f64,
    pub h: f64,
    /// `theta h`, the weight of `b` in the residual (`h/2` for the
    /// conserving scheme).
    pub theta_h: f64,
    /// `chi/2` of the high-frequency dissipation (0: conserving).
    pub half_chi: f64,
    pub first: usize,
    /// On a free hub with `chi > 0`: the free grid velocities' response
    /// to a unit root velocity, `s_j`, 1 per node (module docs of
    /// [`super`], (P6)); empty otherwise.
    pub drag: &'a [f64],
    /// The projection in free flight or on a free hub with `chi > 0`
    /// (`None`: none).
    pub projection: Option<Projection<'a>>,
}

/// What an assembly measured: over the free nodes, the largest residual
/// and the largest of the terms `p1`, `a`, `h/2 b`, for translations `[0]`
/// and rotations `[1]` (`norm[2]` is the sum of all residual components,
/// finite exactly when they all are), and the residual of the root row
/// (the clamp's impulse, see [`super::Simulation`]).
pub(super) struct Assembled {
    pub norm: [f64; 3],
    pub scale: [f64; 2],
    pub root_residual: [f64; 3],
    /// `y . dw = sum_i (J dq_i) . dw_i` and `W = sum_i dw_i` over the free
    /// nodes (module docs of [`super`], (P2); on a free hub `W = sum_i s_i
    /// dw_i`, (P6)); zero unless dissipative.
    pub rotation_rate: f64,
    pub momentum_change: Vector2<f64>,
}

/// `acc.max(x)` for an accumulator that is never NaN (a NaN `x` is ignored,
/// as `f64::max` does), in one instruction. A NaN must therefore be caught
/// by a sum beside the maximum (the residual's `norm[2]`, the increment's
/// sum): a NaN confined to a few nodes would otherwise leave the norm
/// of the converged others, and a broken state could pass the convergence
/// test (`tests/step_control.rs` checks that it cannot).
#[inline(always)]
pub(super) fn max_into(acc: f64, x: f64) -> f64 {
    if x > acc {
        x
    } else {
        acc
    }
}

impl StepSystem<'_> {
    /// One pass over the elements: with each element's end shape at the
    /// current iterate (advanced from its start shape,
    /// [`ElementShape::advanced`]), `a`, `b` (see the module docs of [`super`]) of each node are
    /// accumulated as its two elements are visited, then the node's residual
    /// `r = p1 - a + h/2 b` and `p2 = a + h/2 b` are written and its block
    /// row of `E` goes to `sink`.
    #[inline]
    pub fn assemble<S: TangentSink>(
        &self,
        r: &mut [f64],
        p2: &mut [f64],
        sink: &mut S,
    ) -> Assembled {
        // The conserving scheme's pass carries none of the dissipative
        // terms (its own instance, so that its cost does not change).
        let mut none = LowRank {
            u: &mut [],
            c: &mut [],
            dofs: 0,
        };
        if self.half_chi > 0.0 {
            self.assemble_pass::<S, true, false>(r, p2, sink, &mut none)
        } else {
            self.assemble_pass::<S, false, false>(r, p2, sink, &mut none)
        }
    }

    /// [`Self::assemble`] with the projection `self.projection` (which
    /// must be set) in the residual and, with the tangent, its local part
    /// in the blocks and its rank-3 part in `low_rank`.
    #[inline]
    pub fn assemble_projected<S: TangentSink>(
        &self,
        r: &mut [f64],
        p2: &mut [f64],
        sink: &mut S,
        low_rank: &mut LowRank,
    ) -> Assembled {
        assert!(self.projection.is_some() && self.half_chi > 0.0);
        self.assemble_pass::<S, true, true>(r, p2, sink, low_rank)
    }

    /// [`Self::assemble`], with the high-frequency dissipation's terms
    /// (`DISSIPATIVE`) or without, and with its projection (`PROJECTED`).
    #[inline(always)]
    fn assemble_pass<S: TangentSink, const DISSIPATIVE: bool, const PROJECTED: bool>(
        &self,
        r: &mut [f64],
        p2: &mut [f64],
        sink: &mut S,
        low_rank: &mut LowRank,
    ) -> Assembled {
        let nodes = self.kinetics.len() + 1;
        assert!(
            self.shapes1.len() == nodes - 1
                && self.q1.len() == 3 * nodes
                && self.q2.len() == 3 * nodes
                && self.p1.len() == 3 * nodes
                && r.len() == 3 * nodes
                && p2.len() == 3 * nodes
        );
        let mut out = Assembled {
            norm: [0.0; 3],
            scale: [0.0; 2],
            root_residual: [0.0; 3],
            rotation_rate: 0.0,
            momentum_change: Vector2::zeros(),
        };
        let mut output = RowOutput {
            r,
            p2,
            out: &mut out,
            low_rank,
        };
        // The sums of the node shared with the previous element, and its
        // diagonal and lower blocks.
        let mut carry = NodeSums::default();
        let mut carry_diag = Matrix3::zeros();
        let mut carry_lower = Matrix3::zeros();
        for (e, (kin, s1)) in self.kinetics.iter().zip(self.shapes1).enumerate() {
            let base = 3 * e;
            let q1: &[f64; 6] = self.q1[base..base + 6].try_into().unwrap();
            let q2: &[f64; 6] = self.q2[base..base + 6].try_into().unwrap();
            let s2 = &ElementShape::advanced(q2, s1);
            let mut sums = [carry, NodeSums::default()];
            self.add_kinetic_terms::<DISSIPATIVE>(kin, q1, q2, &mut sums);
            let discrete = element::discrete_force(self.stiffness, s1, s2, self.weights);
            let [diag_a, upper, lower, diag_b] = if S::WANTS_TANGENT {
                let mut blocks =
                    element_tangent(&discrete, kin, self.density, self.theta_h, carry_diag);
                if PROJECTED {
                    self.add_projection_tangent(e, kin, &discrete, &mut blocks, output.low_rank);
                }
                blocks
            } else {
                [
                    carry_diag,
                    Matrix3::zeros(),
                    Matrix3::zeros(),
                    Matrix3::zeros(),
                ]
            };
            self.add_force_and_weight(&discrete.force, &mut sums);
            // Node e has seen both its elements.
            let row = BlockRow {
                node: e,
                diag: &diag_a,
                lower: &carry_lower,
                upper: &upper,
            };
            sums[0].finish::<S, DISSIPATIVE, PROJECTED>(self, row, &mut output, sink);
            carry = sums[1];
            (carry_diag, carry_lower) = (diag_b, lower);
        }
        if let Some(tip) = &self.tip {
            self.add_tip_body::<S>(tip, &mut carry, &mut carry_diag);
            if PROJECTED && S::WANTS_TANGENT {
                add_rotation_block(&mut carry_diag, self.local_projection(tip.inertia[0]));
            }
        }
        let row = BlockRow {
            node: nodes - 1,
            diag: &carry_diag,
            lower: &carry_lower,
            upper: &Matrix3::zeros(),
        };
        carry.finish::<S, DISSIPATIVE, PROJECTED>(self, row, &mut output, sink);
        out
    }

    /// `-chi/2 beta m`: the local part of the projection's tangent
    /// (module docs of [`super`], (P4)) per unit of `J` for a mass `m`
    /// coupling two nodes.
    #[inline(always)]
    fn local_projection(&self, mass: f64) -> f64 {
        let beta = self.projection.map_or(0.0, |p| p.beta);
        -self.half_chi * beta * mass
    }

    /// `J dq` of node `i` (the rotation's entry zero): the rigid rotation's
    /// field at the iterate (zero on a prescribed root: the free nodes'
    /// field, (P6)).
    #[inline(always)]
    fn rotation_field(&self, i: usize) -> Vector3<f64> {
        let b = 3 * i;
        if i < self.first {
            return Vector3::zeros();
        }
        Vector3::new(
            -(self.q2[b + 1] - self.q1[b + 1]),
            self.q2[b] - self.q1[b],
            0.0,
        )
    }

    /// `J (dq_i - dc)` of node `i`: the rigid rotation's field about the
    /// centre of mass (`J dq` without a projection); on a free hub `J (dq_i
    /// - s_i dq_0)`, zero on the prescribed root (P6).
    #[inline(always)]
    fn relative_rotation_field(&self, i: usize) -> Vector3<f64> {
        let dc = match self.projection {
            None => Vector2::zeros(),
            Some(p) if p.about_axis => {
                if i < self.first {
                    return Vector3::zeros();
                }
                p.root_step * self.drag[i]
            }
            Some(p) => p.centre,
        };
        self.rotation_field(i) - Vector3::new(-dc.y, dc.x, 0.0)
    }

    /// Element `e`'s part of the projection's tangent (module docs of
    /// [`super`], (P4)): the local `-chi/2 beta M1 J` in its `blocks`
    /// `(aa, ab, ba, bb)`, its part `y'^T h db/dq2` of the rotation's
    /// column of `C` and `h d(sum_i b_i)/dq2` of the translations'.
    #[inline(always)]
    fn add_projection_tangent(
        &self,
        e: usize,
        kin: &ElementKinetics,
        discrete: &element::DiscreteForce,
        blocks: &mut [Matrix3<f64>; 4],
        low_rank: &mut LowRank,
    ) {
        let l = self.element_length;
        let mu = self.density[0];
        let (same, other) = (
            self.local_projection(mu * l / 3.0),
            self.local_projection(mu * l / 6.0),
        );
        let [aa, ab, ba, bb] = blocks;
        add_rotation_block(aa, same);
        add_rotation_block(bb, same);
        add_rotation_block(ab, other);
        add_rotation_block(ba, other);
        // h db/dq2 = -h df/dq2 (b carries -f; no transport in free flight).
        let [faa, fab, fba, fbb] = discrete.jacobian.blocks(-self.h);
        let (ya, yb) = (
            self.relative_rotation_field(e),
            self.relative_rotation_field(e + 1),
        );
        let mut ca = faa.tr_mul(&ya) + fba.tr_mul(&yb);
        let mut cb = fab.tr_mul(&ya) + fbb.tr_mul(&yb);
        let dofs = low_rank.dofs;
        let c = &mut *low_rank.c;
        if self.projection.is_some_and(|p| p.about_axis) {
            // (P6): the moving grid's part of d(dw)/dq2 = M2^T - M2 + h/2
            // M3 - h df/dq2 (the translations share one density), and no
            // translations' columns; the prescribed root's entries stay 0.
            let (mu, half_s3) = (self.density[0], 0.5 * self.h * kin.s3);
            let (d_aa, d_ab) = (mu * half_s3, -mu * (kin.wa + kin.wb + half_s3));
            let (d_ba, d_bb) = (mu * (kin.wa + kin.wb - half_s3), mu * half_s3);
            for k in 0..2 {
                ca[k] += ya[k] * d_aa + yb[k] * d_ba;
                cb[k] += ya[k] * d_ab + yb[k] * d_bb;
            }
            for k in 0..3 {
                if e >= self.first {
                    c[3 * e + k] += ca[k];
                }
                c[3 * e + 3 + k] += cb[k];
            }
            return;
        }
        for k in 0..3 {
            c[3 * e + k] += ca[k];
            c[3 * e + 3 + k] += cb[k];
            for t in 0..2 {
                let column = (1 + t) * dofs;
                c[column + 3 * e + k] += faa[(t, k)] + fba[(t, k)];
                c[column + 3 * e + 3 + k] += fab[(t, k)] + fbb[(t, k)];
            }
        }
    }

    /// Adds the kinetic terms of element `kin` between the states `q1`,
    /// `q2` of its nodes to `a`, `b` (and, dissipative, `M2 (q2 - q1)`) of
    /// its first node (`sums[0]`) and its second (`sums[1]`).
    #[inline(always)]
    fn add_kinetic_terms<const DISSIPATIVE: bool>(
        &self,
        kin: &ElementKinetics,
        q1: &[f64; 6],
        q2: &[f64; 6],
        sums: &mut [NodeSums; 2],
    ) {
        let l = self.element_length;
        let inv_h = 1.0 / self.h;
        let (l3, l6) = (l / 3.0, l / 6.0);
        let [node_a, node_b] = sums;
        for k in 0..3 {
            let mu = self.density[k];
            let (q1a, q1b) = (q1[k], q1[3 + k]);
            let (q2a, q2b) = (q2[k], q2[3 + k]);
            let (qda, qdb) = ((q2a - q1a) * inv_h, (q2b - q1b) * inv_h);
            let slope = 0.5 * (q1b + q2b) - 0.5 * (q1a + q2a);
            let transport = kin.wa * qda + kin.wb * qdb;
            node_a.a[k] += mu * (l3 * qda + l6 * qdb + kin.wa * slope);
            node_b.a[k] += mu * (l6 * qda + l3 * qdb + kin.wb * slope);
            node_a.b[k] += mu * (-transport - kin.s3 * slope);
            node_b.b[k] += mu * (transport + kin.s3 * slope);
            if DISSIPATIVE {
                let change = (q2b - q1b) - (q2a - q1a);
                (node_a.m2_change[k], node_b.m2_change[k]) = (
                    node_a.m2_change[k] + mu * kin.wa * change,
                    mu * kin.wb * change,
                );
            }
        }
    }

    /// Subtracts an element's internal force `force` from `b` of its two
    /// nodes and adds the lumped weight.
    #[inline(always)]
    fn add_force_and_weight(&self, force: &nalgebra::Vector6<f64>, sums: &mut [NodeSums; 2]) {
        let [node_a, node_b] = sums;
        for i in 0..3 {
            node_a.b[i] -= force[i];
            node_b.b[i] -= force[3 + i];
        }
        node_a.b[0] += self.gravity_node.x;
        node_a.b[1] += self.gravity_node.y;
        node_b.b[0] += self.gravity_node.x;
        node_b.b[1] += self.gravity_node.y;
    }

    /// The tip body's part of the tip node (module docs of [`super`], "The
    /// tip body"): `T (q2 - q1)/h` in `a`, the weight in `b`, `-T/h` in the
    /// tangent's diagonal block `diag`.
    #[inline(always)]
    fn add_tip_body<S: TangentSink>(
        &self,
        tip: &TipLoad,
        sums: &mut NodeSums,
        diag: &mut Matrix3<f64>,
    ) {
        let inv_h = 1.0 / self.h;
        let base = self.q1.len() - 3;
        for k in 0..3 {
            let velocity = (self.q2[base + k] - self.q1[base + k]) * inv_h;
            sums.a[k] += tip.inertia[k] * velocity;
            if S::WANTS_TANGENT {
                diag[(k, k)] -= tip.inertia[k] * inv_h;
            }
        }
        sums.b[0] += tip.weight.x;
        sums.b[1] += tip.weight.y;
    }
}

/// Adds `k J`, `J = [0 -1; 1 0]`, to the translations of `block`.
#[inline(always)]
fn add_rotation_block(block: &mut Matrix3<f64>, k: f64) {
    block[(0, 1)] -= k;
    block[(1, 0)] += k;
}

/// One element's blocks `(aa, ab, ba, bb)` of the tangent `E = A12 -
/// theta h df/dq2` (Eq. 46 with the discrete force; `theta h = h/2` for the
/// conserving scheme): the force Jacobian scaled by `-theta h` and the
/// kinetic part, which couples each field with itself only; `aa` added to
/// `carry`, the first node's diagonal block from the element before.
#[inline(always)]
fn element_tangent(
    discrete: &element::DiscreteForce,
    kin: &ElementKinetics,
    density: &[f64; 3],
    theta_h: f64,
    carry: Matrix3<f64>,
) -> [Matrix3<f64>; 4] {
    let [aa, mut ab, mut ba, mut bb] = discrete.jacobian.blocks(-theta_h);
    let mut aa = carry + aa;
    for i in 0..3 {
        let mu = density[i];
        let (same, g_ab, g_ba) = (mu * kin.g_same, mu * kin.g_ab, mu * kin.g_ba);
        aa[(i, i)] += same;
        bb[(i, i)] += same;
        ab[(i, i)] += g_ab;
        ba[(i, i)] += g_ba;
    }
    [aa, ab, ba, bb]
}

/// The sums `a`, `b` of one node, as its elements are visited.
#[derive(Debug, Clone, Copy, Default)]
struct NodeSums {
    a: [f64; 3],
    b: [f64; 3],
    /// `[M2 (q2 - q1)]` of the node (zero unless dissipative).
    m2_change: [f64; 3],
}

/// Where the assembly writes: the residual (or what the sink keeps of
/// it), `p2`, and the norms.
struct RowOutput<'a, 'b> {
    r: &'a mut [f64],
    p2: &'a mut [f64],
    out: &'a mut Assembled,
    /// The rank-3 part of a projected assembly (empty otherwise).
    low_rank: &'a mut LowRank<'b>,
}

impl NodeSums {
    /// With the node complete: writes its residual and `p2`, updates the
    /// residual norm and scale, and hands its block row to `sink`.
    #[inline(always)]
    fn finish<S: TangentSink, const DISSIPATIVE: bool, const PROJECTED: bool>(
        &self,
        system: &StepSystem,
        row: BlockRow,
        output: &mut RowOutput,
        sink: &mut S,
    ) {
        let theta_h = system.theta_h;
        let base = 3 * row.node;
        let p1: &[f64; 3] = system.p1[base..base + 3].try_into().unwrap();
        let p2: &mut [f64; 3] = (&mut output.p2[base..base + 3]).try_into().unwrap();
        let mut residual = Vector3::zeros();
        let rest_h = system.h - theta_h;
        for k in 0..3 {
            // r = p1 - a + theta h b - chi/2 M2 dq, p2 = p1 + h b - r
            // (at chi = 0: p1 - a + h/2 b and a + h/2 b).
            let theta_b = theta_h * self.b[k];
            residual[k] = p1[k] - self.a[k] + theta_b;
            p2[k] = self.a[k] + rest_h * self.b[k];
            if DISSIPATIVE {
                let kinematic = system.half_chi * self.m2_change[k];
                residual[k] -= kinematic;
                p2[k] += kinematic;
            }
        }
        if DISSIPATIVE {
            let (out, low_rank) = (&mut *output.out, &mut *output.low_rank);
            self.add_projection::<S, PROJECTED>(
                system,
                row.node,
                (&mut residual, p2),
                out,
                low_rank,
            );
        }
        let out = &mut *output.out;
        if row.node >= system.first {
            for k in 0..3 {
                let kind = usize::from(k == 2);
                out.norm[kind] = max_into(out.norm[kind], residual[k].abs());
                out.norm[2] += residual[k];
                let term = max_into(
                    max_into(p1[k].abs(), self.a[k].abs()),
                    (theta_h * self.b[k]).abs(),
                );
                out.scale[kind] = max_into(out.scale[kind], term);
            }
        } else if row.node == 0 {
            out.root_residual = [residual[0], residual[1], residual[2]];
        }
        let kept = if PROJECTED {
            let (u, dofs) = (&mut *output.low_rank.u, output.low_rank.dofs);
            let columns = Matrix3::from_fn(|r, k| u[k * dofs + base + r]);
            let (kept, kept_u) = sink.row_with_columns(row, residual, columns);
            for k in 0..3 {
                for r in 0..3 {
                    u[k * dofs + base + r] = kept_u[(r, k)];
                }
            }
            kept
        } else {
            sink.row(row, residual)
        };
        output.r[base..base + 3].copy_from_slice(kept.as_slice());
    }

    /// The dissipative node's share of `y . dw` and `W` (module docs of
    /// [`super`], (P2)) and, `PROJECTED`, the projection `-chi/2 (beta M1 y'
    /// + m_i t)` in its residual and `p2` and its share of the columns of
    /// `C` (P4).
    #[inline(always)]
    fn add_projection<S: TangentSink, const PROJECTED: bool>(
        &self,
        system: &StepSystem,
        node: usize,
        (residual, p2): (&mut Vector3<f64>, &mut [f64; 3]),
        out: &mut Assembled,
        low_rank: &mut LowRank,
    ) {
        let dw = [
            system.h * self.b[0] - self.m2_change[0],
            system.h * self.b[1] - self.m2_change[1],
        ];
        if node < system.first {
            // A prescribed root keeps its row as it is (the clamp's
            // impulse); the projection is of the free nodes (P6).
            return;
        }
        let y = system.rotation_field(node);
        out.rotation_rate += y[0] * dw[0] + y[1] * dw[1];
        match system.drag.get(node) {
            None => out.momentum_change += Vector2::new(dw[0], dw[1]),
            Some(s) => out.momentum_change += Vector2::new(dw[0], dw[1]) * *s,
        }
        if !PROJECTED {
            return;
        }
        let Some(projection) = system.projection else {
            return;
        };
        let base = 3 * node;
        let m = projection.mass[node];
        let (dc, t) = (projection.centre, projection.translation);
        // v' = M1 dq' = M1 dq - m dc; M1 y' = J v' (M1 is the same for
        // both translations).
        let v = [
            projection.m1dq[base] - m * dc.x,
            projection.m1dq[base + 1] - m * dc.y,
        ];
        let scale = system.half_chi * projection.beta;
        let term = [
            -v[1] * scale + system.half_chi * m * t.x,
            v[0] * scale + system.half_chi * m * t.y,
        ];
        for k in 0..2 {
            residual[k] -= term[k];
            p2[k] += term[k];
        }
        if S::WANTS_TANGENT {
            // The rotation's column: d(y' . dw) by dq gives J^T (dw - m t),
            // d(y'^T M1 y') gives 2 v'; the translations': -beta m J.
            let (beta, dofs) = (projection.beta, low_rank.dofs);
            let c = &mut *low_rank.c;
            c[base] += (dw[1] - m * t.y) - 2.0 * beta * v[0];
            c[base + 1] += -(dw[0] - m * t.x) - 2.0 * beta * v[1];
            if !projection.about_axis {
                c[dofs + base + 1] += beta * m;
                c[2 * dofs + base] -= beta * m;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    //! The assembled tangent against central differences of the assembled
    //! residual (an oracle independent of the hand-derived blocks), on a
    //! moving grid, deformed and moving states, with and without the
    //! high-frequency dissipation and damping.
    use super::*;
    use crate::core::grid::TransportModel;

    /// Keeps every block row.
    struct Rows(Vec<[Matrix3<f64>; 3]>);

    impl TangentSink for Rows {
        const WANTS_TANGENT: bool = true;
        fn row(&mut self, row: BlockRow, residual: Vector3<f64>) -> Vector3<f64> {
            self.0[row.node] = [*row.lower, *row.diag, *row.upper];
            residual
        }
    }

    #[test]
    fn tangent_is_the_residual_gradient_with_and_without_dissipation() {
        let n = 4;
        let (h, l1, l2) = (2e-3, 0.9, 0.9006);
        let mid = GridInstant {
            length: 0.5 * (l1 + l2),
            speed: 0.3,
            elements: n,
            transport: TransportModel::RelativeToGrid,
        };
        let wave = |j: usize, a: f64| (0.7 * j as f64 + a).sin();
        let q1: Vec<f64> = (0..3 * (n + 1))
            .map(|j| match j % 3 {
                0 => (j / 3) as f64 * 0.225 + 0.01 * wave(j, 0.1),
                1 => 0.05 * wave(j, 0.4),
                _ => 0.3 * wave(j, 1.1),
            })
            .collect();
        let q2: Vec<f64> = q1
            .iter()
            .enumerate()
            .map(|(j, q)| q + 2e-3 * wave(j, 2.0))
            .collect();
        let p1: Vec<f64> = (0..q1.len()).map(|j| 0.01 * wave(j, 0.3)).collect();
        let shapes1: Vec<ElementShape> = (0..n)
            .map(|e| ElementShape::of(q1[3 * e..3 * e + 6].try_into().unwrap()))
            .collect();
        let stiffness = SectionStiffness {
            axial: 900.0,
            shear: 450.0,
            bending: 0.8,
        };
        let density = [0.4, 0.4, 2e-4];
        let tip = Some(TipLoad {
            inertia: [0.3, 0.3, 5e-4],
            weight: Vector2::new(0.03, -2.9),
        });
        for (chi, eta, tip) in [
            (0.0, 0.0, None),
            (0.6, 0.0, None),
            (1.0, 3e-3, None),
            (0.0, 0.0, tip),
            (0.6, 3e-3, tip),
        ] {
            let mut kinetics = vec![ElementKinetics::default(); n];
            ElementKinetics::of_grid(&mut kinetics, h, &mid, 0.5 * (1.0 + chi));
            let lh = mid.element_length();
            let weights =
                StressWeights::new(eta + 0.5 * chi * h, h, [l1 / n as f64, lh, l2 / n as f64]);
            let residual = |q2: &[f64]| {
                let system = StepSystem {
                    q1: &q1,
                    q2,
                    p1: &p1,
                    kinetics: &kinetics,
                    shapes1: &shapes1,
                    stiffness: &stiffness,
                    weights,
                    density: &density,
                    gravity_node: Vector2::new(0.1, -0.5),
                    tip,
                    element_length: lh,
                    h,
                    theta_h: 0.5 * (1.0 + chi) * h,
                    half_chi: 0.5 * chi,
                    first: 0,
                    drag: &[],
                    projection: None,
                };
                let (mut r, mut p2) = (vec![0.0; q1.len()], vec![0.0; q1.len()]);
                let mut rows = Rows(vec![[Matrix3::zeros(); 3]; n + 1]);
                system.assemble(&mut r, &mut p2, &mut rows);
                (r, rows.0)
            };
            let rows = residual(&q2).1;
            for j in 0..q2.len() {
                let step = 1e-7;
                let (mut up, mut down) = (q2.clone(), q2.clone());
                up[j] += step;
                down[j] -= step;
                let (ru, rd) = (residual(&up).0, residual(&down).0);
                for i in 0..q2.len() {
                    let fd = (ru[i] - rd[i]) / (2.0 * step);
                    let (node, col_node) = (i / 3, j / 3);
                    let exact = match col_node as isize - node as isize {
                        -1 => rows[node][0][(i % 3, j % 3)],
                        0 => rows[node][1][(i % 3, j % 3)],
                        1 => rows[node][2][(i % 3, j % 3)],
                        _ => 0.0,
                    };
                    let scale = 1.0 + fd.abs().max(exact.abs());
                    assert!(
                        (fd - exact).abs() <= 1e-6 * scale,
                        "chi {chi}, eta {eta}, tip {}: E[{i},{j}] = {exact} against {fd} by differences",
                        tip.is_some()
                    );
                }
            }
        }
    }
}
