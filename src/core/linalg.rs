//! Linear algebra of the Newton step (Eq. 45).
//!
//! With three unknowns per node and two-node elements, the tangent matrix
//! `E = A12 - h/4 K_S` (Eq. 46) is block tridiagonal with 3x3 blocks, and its
//! pattern never changes during a run because the node count is fixed (the
//! moving grid of the paper). It is solved by block Gaussian elimination
//! without inter-block pivoting (block Thomas algorithm), in O(n) work and
//! in storage allocated once. Pivoting is not needed: the dominant part of
//! `E` is `-(M_1/h + h/4 K_S)`, definite for any step as long as the
//! deployment speed is below the beam's wave speeds (checked in `M_3`, which
//! scales with `m c^2` against `EA`, `GA`, `EI`); a singular pivot block is
//! reported as an error, never divided by.

use nalgebra::{Matrix3, Matrix6, Vector3};

/// A singular (or non-finite) pivot block at the given node.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("singular pivot block at node {node}")]
pub struct SingularPivot {
    pub node: usize,
}

/// Block-tridiagonal matrix over `nodes` nodes with 3x3 blocks.
#[derive(Debug, Clone)]
pub struct BlockTridiagonal {
    diag: Vec<Matrix3<f64>>,
    /// `lower[i]` couples row block i to column block i-1 (lower[0] unused).
    lower: Vec<Matrix3<f64>>,
    /// `upper[i]` couples row block i to column block i+1 (last unused).
    upper: Vec<Matrix3<f64>>,
    /// Factorization scratch: `D'_i^{-1} U_i`.
    w: Vec<Matrix3<f64>>,
    /// Factorization scratch: inverses of the reduced pivot blocks.
    pivot_inv: Vec<Matrix3<f64>>,
}

impl BlockTridiagonal {
    pub fn new(nodes: usize) -> Self {
        let z = vec![Matrix3::zeros(); nodes];
        Self {
            diag: z.clone(),
            lower: z.clone(),
            upper: z.clone(),
            w: z.clone(),
            pivot_inv: z,
        }
    }

    pub fn nodes(&self) -> usize {
        self.diag.len()
    }

    pub fn clear(&mut self) {
        for m in self
            .diag
            .iter_mut()
            .chain(self.lower.iter_mut())
            .chain(self.upper.iter_mut())
        {
            m.fill(0.0);
        }
    }

    /// Adds the 6x6 matrix of the element joining nodes `e` and `e + 1`.
    #[inline]
    pub fn add_element(&mut self, e: usize, k: &Matrix6<f64>) {
        self.diag[e] += k.fixed_view::<3, 3>(0, 0);
        self.upper[e] += k.fixed_view::<3, 3>(0, 3);
        self.lower[e + 1] += k.fixed_view::<3, 3>(3, 0);
        self.diag[e + 1] += k.fixed_view::<3, 3>(3, 3);
    }

    /// Adds `scale * k` (an element's stiffness, scaled) and the element's
    /// kinetic tangent of Eq. (46) to the blocks of the element joining
    /// nodes `e` and `e + 1`. The kinetic part couples each field with
    /// itself only: for field `f` of density `density[f]` it is
    /// `density[f] * [[g_same, g_ab], [g_ba, g_same]]` with
    /// `g = [g_same, g_ab, g_ba]`.
    #[inline]
    pub fn add_element_tangent(
        &mut self,
        e: usize,
        k: &Matrix6<f64>,
        scale: f64,
        density: &[f64; 3],
        g: [f64; 3],
    ) {
        let [g_same, g_ab, g_ba] = g;
        let (da, db) = self.diag.split_at_mut(e + 1);
        let (diag_a, diag_b) = (&mut da[e], &mut db[0]);
        let upper = &mut self.upper[e];
        let lower = &mut self.lower[e + 1];
        for j in 0..3 {
            for i in 0..3 {
                diag_a[(i, j)] += scale * k[(i, j)];
                upper[(i, j)] += scale * k[(i, j + 3)];
                lower[(i, j)] += scale * k[(i + 3, j)];
                diag_b[(i, j)] += scale * k[(i + 3, j + 3)];
            }
            let mu = density[j];
            diag_a[(j, j)] += mu * g_same;
            upper[(j, j)] += mu * g_ab;
            lower[(j, j)] += mu * g_ba;
            diag_b[(j, j)] += mu * g_same;
        }
    }

    /// Adds `value` to the diagonal entry of dof `dof` of node `node`.
    #[inline]
    pub fn add_diagonal(&mut self, node: usize, dof: usize, value: f64) {
        self.diag[node][(dof, dof)] += value;
    }

    /// Solves `A x = b` for the nodes `first..nodes` (the rows and columns
    /// of nodes before `first` are treated as eliminated, i.e. prescribed).
    /// `rhs` holds 3 entries per node for all nodes; the entries of the
    /// eliminated nodes are left untouched. On return the free entries of
    /// `rhs` hold `x`.
    pub fn solve_in_place(&mut self, first: usize, rhs: &mut [f64]) -> Result<(), SingularPivot> {
        let n = self.nodes();
        debug_assert_eq!(rhs.len(), 3 * n);
        if first >= n {
            return Ok(());
        }
        // Forward elimination.
        for i in first..n {
            let mut d = self.diag[i];
            let mut g = Vector3::new(rhs[3 * i], rhs[3 * i + 1], rhs[3 * i + 2]);
            if i > first {
                let l = self.lower[i];
                d -= l * self.w[i - 1];
                let gp = Vector3::new(rhs[3 * i - 3], rhs[3 * i - 2], rhs[3 * i - 1]);
                g -= l * gp;
            }
            let inv = d
                .try_inverse()
                .filter(|m| m.iter().all(|v| v.is_finite()))
                .ok_or(SingularPivot { node: i })?;
            self.pivot_inv[i] = inv;
            if i + 1 < n {
                self.w[i] = inv * self.upper[i];
            }
            let gi = inv * g;
            rhs[3 * i] = gi.x;
            rhs[3 * i + 1] = gi.y;
            rhs[3 * i + 2] = gi.z;
        }
        // Back substitution.
        for i in (first..n.saturating_sub(1)).rev() {
            let xn = Vector3::new(rhs[3 * i + 3], rhs[3 * i + 4], rhs[3 * i + 5]);
            let corr = self.w[i] * xn;
            rhs[3 * i] -= corr.x;
            rhs[3 * i + 1] -= corr.y;
            rhs[3 * i + 2] -= corr.z;
        }
        Ok(())
    }
}

/// Solves the scalar tridiagonal system of the consistent mass matrix of a
/// uniform grid of linear elements (`l/6 [2 1; 1 2]` per element, times a
/// density) for the nodes `first..n`, in place, with `scratch` of length n.
pub fn solve_consistent_mass(
    element_length: f64,
    density: f64,
    first: usize,
    rhs: &mut [f64],
    scratch: &mut [f64],
) {
    let n = rhs.len();
    if first >= n {
        return;
    }
    let off = density * element_length / 6.0;
    let diag = |i: usize| {
        let ends = usize::from(i == 0) + usize::from(i == n - 1);
        // Interior nodes get 2 elements' worth (4 l/6), end nodes one (2 l/6).
        density * element_length * (2.0 - ends as f64) / 3.0
    };
    // Thomas algorithm.
    let mut prev_c = 0.0;
    for i in first..n {
        let a = if i > first { off } else { 0.0 };
        let denom = diag(i) - a * prev_c;
        let c = if i + 1 < n { off / denom } else { 0.0 };
        scratch[i] = c;
        let prev = if i > first { rhs[i - 1] } else { 0.0 };
        rhs[i] = (rhs[i] - a * prev) / denom;
        prev_c = c;
    }
    for i in (first..n - 1).rev() {
        rhs[i] -= scratch[i] * rhs[i + 1];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    #[test]
    fn block_thomas_matches_dense_lu() {
        let nodes = 5;
        let mut a = BlockTridiagonal::new(nodes);
        let mut dense = DMatrix::<f64>::zeros(3 * nodes, 3 * nodes);
        for e in 0..nodes - 1 {
            let mut k = Matrix6::from_fn(|i, j| ((i * 7 + j * 3 + e) % 5) as f64 * 0.1);
            k += Matrix6::identity() * 4.0;
            a.add_element(e, &k);
            for i in 0..6 {
                for j in 0..6 {
                    dense[(3 * e + i, 3 * e + j)] += k[(i, j)];
                }
            }
        }
        let b: Vec<f64> = (0..3 * nodes).map(|i| (i as f64).sin()).collect();
        // Node 0 prescribed: solve the trailing block only.
        let sub = dense
            .view((3, 3), (3 * nodes - 3, 3 * nodes - 3))
            .into_owned();
        let x_ref = sub
            .lu()
            .solve(&nalgebra::DVector::from_column_slice(&b[3..]))
            .unwrap();
        let mut x = b.clone();
        a.solve_in_place(1, &mut x).unwrap();
        for i in 0..x_ref.len() {
            assert!((x[3 + i] - x_ref[i]).abs() < 1e-12);
        }
        assert_eq!(&x[..3], &b[..3]);
    }

    #[test]
    fn consistent_mass_solve_inverts_mass() {
        let n = 6;
        let (l, rho) = (0.3, 2.0);
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).cos()).collect();
        let mut b = vec![0.0; n];
        for e in 0..n - 1 {
            b[e] += rho * l * (x[e] / 3.0 + x[e + 1] / 6.0);
            b[e + 1] += rho * l * (x[e] / 6.0 + x[e + 1] / 3.0);
        }
        let mut scratch = vec![0.0; n];
        solve_consistent_mass(l, rho, 0, &mut b, &mut scratch);
        for i in 0..n {
            assert!((b[i] - x[i]).abs() < 1e-12);
        }
    }
}
