//! The block-tridiagonal Newton system of the spatial rod: one 6x6 block
//! per node and neighbour (position and rotation increments), solved by
//! block Gaussian elimination without pivoting (the block Thomas algorithm,
//! the 6x6 counterpart of [`crate::core::linalg::BlockThomas`]), with the
//! inertia of its symmetric part from the same factorization.
//!
//! ```text
//!   D'_i = D_i - L_i W_{i-1},   W_i = D'_i^{-1} U_i,   g_i = D'_i^{-1} (b_i - L_i g_{i-1})
//!   x_last = g_last,            x_i = g_i - W_i x_{i+1}
//! ```
//!
//! All storage is allocated once, in [`SpatialTridiagonal::new`].

use nalgebra::{Matrix6, SMatrix, SVector};

use crate::core::linalg::{zero_blocks, SingularPivot};

/// A block-tridiagonal matrix of 6x6 blocks: the symmetric part (the
/// Hessian of the energy) and a skew part on the diagonal blocks (the
/// consistent tangent's correction for the rotation update).
#[derive(Debug, Clone)]
pub struct SpatialTridiagonal {
    diag: Vec<Matrix6<f64>>,
    skew: Vec<Matrix6<f64>>,
    /// `lower[i]` couples node `i` to `i - 1`.
    lower: Vec<Matrix6<f64>>,
    /// `upper[i]` couples node `i` to `i + 1`.
    upper: Vec<Matrix6<f64>>,
    w: Vec<Matrix6<f64>>,
}

impl SpatialTridiagonal {
    pub fn new(nodes: usize) -> Self {
        let z = vec![Matrix6::zeros(); nodes];
        Self {
            diag: z.clone(),
            skew: z.clone(),
            lower: z.clone(),
            upper: z.clone(),
            w: z,
        }
    }

    pub fn nodes(&self) -> usize {
        self.diag.len()
    }

    pub fn clear(&mut self) {
        zero_blocks(&mut [
            &mut self.diag,
            &mut self.skew,
            &mut self.lower,
            &mut self.upper,
        ]);
    }

    /// Adds the 12x12 matrix of the element between nodes `e` and `e + 1`,
    /// its symmetric part `hessian` and a skew part on its diagonal blocks.
    pub fn add_element(
        &mut self,
        e: usize,
        hessian: &SMatrix<f64, 12, 12>,
        skew: [&nalgebra::Matrix3<f64>; 2],
    ) {
        self.diag[e] += hessian.fixed_view::<6, 6>(0, 0);
        self.upper[e] += hessian.fixed_view::<6, 6>(0, 6);
        self.lower[e + 1] += hessian.fixed_view::<6, 6>(6, 0);
        self.diag[e + 1] += hessian.fixed_view::<6, 6>(6, 6);
        for (node, s) in [(e, skew[0]), (e + 1, skew[1])] {
            let mut block = self.skew[node].fixed_view_mut::<3, 3>(3, 3);
            block += s;
        }
    }

    /// [`Self::add_element`] of `k` plus a translational mass: `own` on the
    /// translation diagonal of both nodes' blocks, `coupling` on that of
    /// the blocks between them (the fixed-length rod's consistent mass
    /// over `h^2`), added to `k` entry by entry before `k` is added to the
    /// blocks, as the sum `k + mass` would be, with no 12x12 copy.
    pub fn add_element_with_mass(
        &mut self,
        e: usize,
        k: &SMatrix<f64, 12, 12>,
        own: f64,
        coupling: f64,
    ) {
        let add = |block: &mut Matrix6<f64>, r: usize, c: usize, mass: f64| {
            for j in 0..6 {
                for i in 0..6 {
                    let m = if i == j && i < 3 { mass } else { 0.0 };
                    block[(i, j)] += k[(r + i, c + j)] + m;
                }
            }
        };
        add(&mut self.diag[e], 0, 0, own);
        add(&mut self.upper[e], 0, 6, coupling);
        add(&mut self.lower[e + 1], 6, 0, coupling);
        add(&mut self.diag[e + 1], 6, 6, own);
    }

    /// Adds `block` to the rotation rows and columns of node `node`'s
    /// diagonal block (the nodal rigid body's part of the dynamics'
    /// tangent; no symmetry assumed).
    pub fn add_rotation_block(&mut self, node: usize, block: &nalgebra::Matrix3<f64>) {
        let mut view = self.diag[node].fixed_view_mut::<3, 3>(3, 3);
        view += block;
    }

    /// Solves `A x = b` in place for the nodes `first..` (the blocks and
    /// entries of the nodes before `first` are ignored and left as they
    /// are), with `A` the full (consistent, nonsymmetric) matrix.
    pub fn solve_in_place(&mut self, first: usize, b: &mut [f64]) -> Result<(), SingularPivot> {
        debug_assert_eq!(b.len(), 6 * self.nodes());
        let mut columns = Columns {
            b,
            u: &mut [],
            dofs: 0,
        };
        self.solve_columns::<1>(first, &mut columns)
    }

    /// The block Thomas elimination and back substitution of [`Self::solve_in_place`]
    /// on `K` right-hand sides at once (`b` and the first `K - 1` columns of
    /// `u`), each solved in place: the one sweep of both solves.
    fn solve_columns<const K: usize>(
        &mut self,
        first: usize,
        columns: &mut Columns,
    ) -> Result<(), SingularPivot> {
        let n = self.nodes();
        // Forward elimination, the intermediate `g_i` kept in place of the
        // right-hand sides.
        let mut previous = SMatrix::<f64, 6, K>::zeros();
        for i in first..n {
            let mut d = self.diag[i] + self.skew[i];
            let mut rhs = columns.load::<K>(i);
            if i > first {
                d -= self.lower[i] * self.w[i - 1];
                rhs -= self.lower[i] * previous;
            }
            // Forward and back substitution with the LU factors, not the
            // inverse: half the work of forming `D'^-1` and multiplying.
            let lu = d.lu();
            if !lu.is_invertible() {
                return Err(SingularPivot { node: i });
            }
            if i + 1 < n {
                self.w[i] = self.upper[i];
                lu.solve_mut(&mut self.w[i]);
            }
            lu.solve_mut(&mut rhs);
            columns.store(i, &rhs);
            previous = rhs;
        }
        let mut next = SMatrix::<f64, 6, K>::zeros();
        for i in (first..n).rev() {
            let mut x = columns.load::<K>(i);
            if i + 1 < n {
                x -= self.w[i] * next;
            }
            columns.store(i, &x);
            next = x;
        }
        Ok(())
    }

    /// The number of negative eigenvalues of the symmetric part on the
    /// nodes `first..` (Sylvester's law of inertia on its block `LDL^T`
    /// factorization: the eigenvalues of the symmetric 6x6 pivot blocks
    /// `D'_i`, see [`crate::core::linalg::BlockTridiagonal::inertia`]). A
    /// singular pivot block counts as one.
    pub fn negative_eigenvalues(&mut self, first: usize) -> usize {
        let n = self.nodes();
        let mut negative = 0;
        for i in first..n {
            let mut d = self.diag[i];
            if i > first {
                d -= self.lower[i] * self.w[i - 1];
            }
            let sym = (d + d.transpose()) * 0.5;
            negative += sym
                .symmetric_eigen()
                .eigenvalues
                .iter()
                .filter(|&&v| v < 0.0)
                .count();
            let Some(inv) = sym.try_inverse() else {
                return negative + 1;
            };
            if i + 1 < n {
                self.w[i] = inv * self.upper[i];
            }
        }
        negative
    }
}

/// The right-hand sides of one sweep: `b` and the columns of `u` (column
/// `k` at `[dofs k, dofs (k + 1))`).
struct Columns<'a> {
    b: &'a mut [f64],
    u: &'a mut [f64],
    dofs: usize,
}

impl Columns<'_> {
    fn load<const K: usize>(&self, i: usize) -> SMatrix<f64, 6, K> {
        SMatrix::<f64, 6, K>::from_fn(|r, k| {
            if k == 0 {
                self.b[6 * i + r]
            } else {
                self.u[(k - 1) * self.dofs + 6 * i + r]
            }
        })
    }

    fn store<const K: usize>(&mut self, i: usize, x: &SMatrix<f64, 6, K>) {
        for r in 0..6 {
            self.b[6 * i + r] = x[(r, 0)];
            for k in 1..K {
                self.u[(k - 1) * self.dofs + 6 * i + r] = x[(r, k)];
            }
        }
    }
}

/// The rank of the update [`SpatialTridiagonal::solve_with_low_rank_update`]
/// takes: the six rigid motions of the rod (three rotations, three
/// translations) the high-frequency dissipation's velocity term is
/// projected off in free flight.
pub const LOW_RANK: usize = 6;

impl SpatialTridiagonal {
    /// Solves `(A + U C^T) x = b` in place for the nodes `first..`, `A` the
    /// block-tridiagonal matrix, `U` and `C` of [`LOW_RANK`] columns each
    /// (column `k` at `[6 n k, 6 n (k + 1))` of `u` and `c`, `n` the nodes;
    /// their entries before node `first` ignored): the
    /// Sherman-Morrison-Woodbury formula on the block factorization with
    /// the columns of `U` as more right-hand sides of the same sweep,
    ///
    /// ```text
    ///   Z = A^-1 U,   x0 = A^-1 b,   (I + C^T Z) t = C^T x0,   x = x0 - Z t,
    /// ```
    ///
    /// linear in the nodes. `u` is overwritten with `Z`. A singular
    /// capacitance `I + C^T Z` is refused as a singular pivot at node `n`
    /// (one past the last: the low-rank coupling of all nodes).
    pub fn solve_with_low_rank_update(
        &mut self,
        first: usize,
        b: &mut [f64],
        u: &mut [f64],
        c: &[f64],
    ) -> Result<(), SingularPivot> {
        const COLUMNS: usize = LOW_RANK + 1;
        let n = self.nodes();
        let dofs = 6 * n;
        debug_assert_eq!(b.len(), dofs);
        debug_assert_eq!(u.len(), LOW_RANK * dofs);
        debug_assert_eq!(c.len(), LOW_RANK * dofs);
        self.solve_columns::<COLUMNS>(first, &mut Columns { b, u, dofs })?;
        let mut capacitance = SMatrix::<f64, LOW_RANK, LOW_RANK>::identity();
        let mut projected = SVector::<f64, LOW_RANK>::zeros();
        for k in 0..LOW_RANK {
            let ck = &c[k * dofs + 6 * first..(k + 1) * dofs];
            projected[k] = ck.iter().zip(&b[6 * first..]).map(|(a, x)| a * x).sum();
            for l in 0..LOW_RANK {
                let zl = &u[l * dofs + 6 * first..(l + 1) * dofs];
                capacitance[(k, l)] += ck.iter().zip(zl).map(|(a, z)| a * z).sum::<f64>();
            }
        }
        let lu = capacitance.lu();
        if !lu.is_invertible() {
            return Err(SingularPivot { node: n });
        }
        let Some(t) = lu.solve(&projected) else {
            return Err(SingularPivot { node: n });
        };
        for j in 6 * first..dofs {
            b[j] -= (0..LOW_RANK).map(|l| u[l * dofs + j] * t[l]).sum::<f64>();
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A singular pivot block is refused with its node.
    #[test]
    fn a_singular_pivot_block_is_refused_with_its_node() {
        let mut a = SpatialTridiagonal::new(3);
        let h = SMatrix::<f64, 12, 12>::identity();
        let z = nalgebra::Matrix3::zeros();
        a.add_element(0, &h, [&z, &z]);
        let mut b = vec![1.0; 18];
        let err = a.solve_in_place(1, &mut b).unwrap_err();
        assert_eq!(err.node, 2, "the last node has no element of its own");
    }

    /// Adds the element matrix `h` between nodes `e` and `e + 1`, with a
    /// fixed skew block on both nodes' rotations, to `a` and to its dense
    /// copy `dense`.
    fn add_to_both(
        a: &mut SpatialTridiagonal,
        dense: &mut nalgebra::DMatrix<f64>,
        e: usize,
        h: &SMatrix<f64, 12, 12>,
    ) {
        let s = nalgebra::Matrix3::new(0.0, 0.1, -0.2, -0.1, 0.0, 0.3, 0.2, -0.3, 0.0);
        a.add_element(e, h, [&s, &s]);
        let mut view = dense.view_mut((6 * e, 6 * e), (12, 12));
        view += h;
        for node in [e, e + 1] {
            let mut v = dense.view_mut((6 * node + 3, 6 * node + 3), (3, 3));
            v += s;
        }
    }

    /// Pivot blocks whose diagonal entries are zero or tiny (blocks that
    /// elimination without row exchanges cannot factor, or factors with
    /// large growth) are solved through the row exchanges of the blocks'
    /// LU: the solution is nalgebra's dense LU of the same matrix to
    /// round-off. (A guard for any faster block solve: a 6x6 elimination
    /// without pivoting would fail here.)
    #[test]
    fn pivot_blocks_needing_row_exchanges_agree_with_a_dense_solve() {
        let nodes = 3;
        let mut a = SpatialTridiagonal::new(nodes);
        let mut dense = nalgebra::DMatrix::<f64>::zeros(6 * nodes, 6 * nodes);
        for e in 0..nodes - 1 {
            // Unknowns exchanged in pairs (2k, 2k + 1), plus a small
            // symmetric part: every diagonal entry is 1e-12 or 0, the
            // eigenvalues about +-3 per element.
            let h = SMatrix::<f64, 12, 12>::from_fn(|i, j| {
                let exchange = if i / 2 == j / 2 && i != j { 3.0 } else { 0.0 };
                let small = 0.01 * (((i + j + e) * 7) % 5) as f64;
                exchange + if i == j { 1e-12 } else { small }
            });
            add_to_both(&mut a, &mut dense, e, &h);
        }
        let b: Vec<f64> = (0..6 * nodes).map(|k| (k as f64 * 0.7).sin()).collect();
        let mut x = b.clone();
        a.solve_in_place(0, &mut x).unwrap();
        let exact = dense
            .clone()
            .lu()
            .solve(&nalgebra::DVector::from_column_slice(&b))
            .unwrap();
        let residual = &dense * nalgebra::DVector::from_column_slice(&x)
            - nalgebra::DVector::from_column_slice(&b);
        assert!(residual.amax() < 1e-12, "residual {}", residual.amax());
        for k in 0..exact.len() {
            assert!(
                (x[k] - exact[k]).abs() < 1e-10 * (1.0 + exact[k].abs()),
                "{k}: {} against {}",
                x[k],
                exact[k]
            );
        }
    }

    /// A random diagonally dominant block-tridiagonal system: the block
    /// Thomas solve agrees with nalgebra's dense LU of the same matrix, and
    /// the inertia of a shifted symmetric matrix with nalgebra's dense
    /// symmetric eigenvalues.
    #[test]
    fn block_thomas_and_inertia_agree_with_dense_linear_algebra() {
        let nodes = 5;
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        for shift in [3.0, 0.0, -0.5, -1.5] {
            let mut a = SpatialTridiagonal::new(nodes);
            let mut dense = nalgebra::DMatrix::<f64>::zeros(6 * nodes, 6 * nodes);
            for e in 0..nodes - 1 {
                let m = SMatrix::<f64, 12, 12>::from_fn(|_, _| rnd());
                let mut h = (m + m.transpose()) * 0.5;
                for k in 0..12 {
                    h[(k, k)] += shift + 1.0;
                }
                add_to_both(&mut a, &mut dense, e, &h);
            }
            let sym_free = {
                let d = dense
                    .view((6, 6), (6 * nodes - 6, 6 * nodes - 6))
                    .into_owned();
                (d.clone() + d.transpose()) * 0.5
            };
            let expected = sym_free
                .symmetric_eigen()
                .eigenvalues
                .iter()
                .filter(|&&v| v < 0.0)
                .count();
            assert_eq!(a.negative_eigenvalues(1), expected, "shift {shift}");
            if shift > 0.0 {
                let b: Vec<f64> = (0..6 * nodes).map(|_| rnd()).collect();
                let mut x = b.clone();
                a.solve_in_place(1, &mut x).unwrap();
                let free = dense
                    .view((6, 6), (6 * nodes - 6, 6 * nodes - 6))
                    .into_owned();
                let rhs = nalgebra::DVector::from_column_slice(&b[6..]);
                let exact = free.lu().solve(&rhs).unwrap();
                for k in 0..exact.len() {
                    assert!((x[6 + k] - exact[k]).abs() < 1e-12, "{k}");
                }
            }
        }
    }

    /// The low-rank update: `(A + U C^T) x = b` by Sherman-Morrison-Woodbury
    /// on the block factorization agrees with nalgebra's dense LU of the
    /// assembled matrix `A + U C^T` (an independent solve).
    #[test]
    fn low_rank_update_solve_agrees_with_a_dense_solve() {
        let nodes = 6;
        let dofs = 6 * nodes;
        let mut seed = 987654321u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        for first in [0, 1] {
            let mut a = SpatialTridiagonal::new(nodes);
            let mut dense = nalgebra::DMatrix::<f64>::zeros(dofs, dofs);
            for e in 0..nodes - 1 {
                let mut k = SMatrix::<f64, 12, 12>::from_fn(|_, _| rnd());
                for d in 0..12 {
                    k[(d, d)] += 8.0;
                }
                let s = nalgebra::Matrix3::new(0.0, 0.1, -0.2, -0.1, 0.0, 0.3, 0.2, -0.3, 0.0);
                a.add_element(e, &k, [&s, &s]);
                let mut view = dense.view_mut((6 * e, 6 * e), (12, 12));
                view += k;
                for node in [e, e + 1] {
                    let mut v = dense.view_mut((6 * node + 3, 6 * node + 3), (3, 3));
                    v += s;
                }
            }
            let mut u: Vec<f64> = (0..LOW_RANK * dofs).map(|_| rnd()).collect();
            let c: Vec<f64> = (0..LOW_RANK * dofs).map(|_| rnd()).collect();
            let b: Vec<f64> = (0..dofs).map(|_| rnd()).collect();
            let free = dofs - 6 * first;
            let mut full = dense
                .view((6 * first, 6 * first), (free, free))
                .into_owned();
            for r in 0..free {
                for col in 0..free {
                    full[(r, col)] += (0..LOW_RANK)
                        .map(|k| u[k * dofs + 6 * first + r] * c[k * dofs + 6 * first + col])
                        .sum::<f64>();
                }
            }
            let exact = full
                .lu()
                .solve(&nalgebra::DVector::from_column_slice(&b[6 * first..]))
                .unwrap();
            let mut x = b.clone();
            a.solve_with_low_rank_update(first, &mut x, &mut u, &c)
                .unwrap();
            for k in 0..free {
                assert!(
                    (x[6 * first + k] - exact[k]).abs() < 1e-12 * (1.0 + exact[k].abs()),
                    "first {first}, dof {k}: {} against {}",
                    x[6 * first + k],
                    exact[k]
                );
            }
        }
    }
}
