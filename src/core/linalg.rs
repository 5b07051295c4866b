//! Linear algebra of the Newton step (Eq. 45).
//!
//! With three unknowns per node and two-node elements, the tangent matrix
//! `E = A12 - h/2 df/dq2` (Eq. 46 with the discrete internal force of
//! [`super::element`]) is block tridiagonal with 3x3 blocks, and its
//! pattern never changes during a run because the node count is fixed (the
//! moving grid of the paper). It is solved by block Gaussian elimination
//! without inter-block pivoting (block Thomas algorithm, [`BlockThomas`]),
//! in O(n) work and in storage allocated once. The elimination takes the
//! block rows one at a time in node order, which lets the Newton assembly
//! feed it each row as soon as it is complete instead of storing the
//! matrix (see [`super::dynamics`]); [`BlockTridiagonal`] stores the matrix
//! for the static solve and for faer. Pivot blocks are inverted as adjugate
//! over determinant with a single division. Pivoting is not expected to be
//! needed: the dominant part of `E` is `-(M_1/h + h/4 K)`, definite while
//! the stiffness part is (a beam not buckled) and the deployment speed is
//! below the beam's wave speeds (`M_3` scales with `m c^2` against `EA`,
//! `GA`, `EI`). Neither is checked beforehand; a singular or non-finite
//! pivot block is reported as an error, never divided by, and the step
//! control then cuts the step.
//!
//! # Block Thomas against faer's sparse LU
//!
//! faer's sparse LU (`FaerSparseLu`, feature `faer-lu`: symbolic factorization of the fixed
//! pattern once per run, numeric factorization with partial pivoting per
//! Newton iteration into preallocated scratch) solves the same assembled
//! system. Measured with `cargo bench --no-default-features --features
//! faer-lu --bench solver`
//! (`linear_solver/*`, one whole step of paper example 1, 2 Newton
//! iterations, on the shared 2-core machine under load): 96 elements
//! 18 us (block Thomas, fed during the assembly) against 120 us (faer),
//! 1536 elements 0.31 ms against 2.0 ms. The general sparse LU pays for its
//! pivoting, its permutations and its indirect addressing on a matrix whose
//! bandwidth is 5 blocks, and needs the matrix stored; the block solve
//! stays the default ([`LinearSolverKind::BlockThomas`]).

use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3};

#[cfg(feature = "faer-lu")]
pub use faer_lu::FaerSparseLu;

/// Which linear solver the Newton step uses (both solve the same assembled
/// [`BlockTridiagonal`] system; see the module docs for the measurement).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinearSolverKind {
    /// Block Gaussian elimination without pivoting (the default).
    #[default]
    BlockThomas,
    /// faer's sparse LU with partial pivoting: symbolic factorization once,
    /// numeric factorization per Newton iteration (feature `faer-lu`).
    #[cfg(feature = "faer-lu")]
    FaerSparseLu,
}

/// The linear solver of a run, with its storage.
///
/// The block Thomas solver is fed block row by block row while the Newton
/// system is assembled (see [`BlockThomas`]), so the matrix itself is never
/// stored; faer's LU needs the whole matrix, which is then kept in a
/// [`BlockTridiagonal`].
#[derive(Debug, Clone)]
pub enum LinearSolver {
    BlockThomas(BlockThomas),
    #[cfg(feature = "faer-lu")]
    FaerSparseLu(Box<FaerSparseLu>, BlockTridiagonal),
}

impl LinearSolver {
    pub fn new(kind: LinearSolverKind, nodes: usize) -> Self {
        match kind {
            LinearSolverKind::BlockThomas => LinearSolver::BlockThomas(BlockThomas::new(nodes)),
            #[cfg(feature = "faer-lu")]
            LinearSolverKind::FaerSparseLu => LinearSolver::FaerSparseLu(
                Box::new(FaerSparseLu::new(nodes)),
                BlockTridiagonal::new(nodes),
            ),
        }
    }

    pub fn kind(&self) -> LinearSolverKind {
        match self {
            LinearSolver::BlockThomas(_) => LinearSolverKind::BlockThomas,
            #[cfg(feature = "faer-lu")]
            LinearSolver::FaerSparseLu(..) => LinearSolverKind::FaerSparseLu,
        }
    }
}

/// A singular (or non-finite) pivot block at the given node.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("singular pivot block at node {node}")]
pub struct SingularPivot {
    pub node: usize,
}

/// Sets every block of the lists `blocks` to zero (a block-tridiagonal
/// matrix's storage before an assembly).
pub(crate) fn zero_blocks<const D: usize>(blocks: &mut [&mut Vec<SMatrix<f64, D, D>>]) {
    for m in blocks.iter_mut().flat_map(|list| list.iter_mut()) {
        m.fill(0.0);
    }
}

/// Block-tridiagonal matrix over `nodes` nodes with 3x3 blocks.
#[derive(Debug, Clone)]
pub struct BlockTridiagonal {
    diag: Vec<Matrix3<f64>>,
    /// `lower[i]` couples row block i to column block i-1 (lower[0] unused).
    lower: Vec<Matrix3<f64>>,
    /// `upper[i]` couples row block i to column block i+1 (last unused).
    upper: Vec<Matrix3<f64>>,
    /// Factorization scratch.
    factor: BlockThomas,
}

impl BlockTridiagonal {
    pub fn new(nodes: usize) -> Self {
        let z = vec![Matrix3::zeros(); nodes];
        Self {
            diag: z.clone(),
            lower: z.clone(),
            upper: z,
            factor: BlockThomas::new(nodes),
        }
    }

    pub fn nodes(&self) -> usize {
        self.diag.len()
    }

    pub fn clear(&mut self) {
        zero_blocks(&mut [&mut self.diag, &mut self.lower, &mut self.upper]);
    }

    /// Adds the 6x6 matrix of the element joining nodes `e` and `e + 1`.
    #[inline]
    pub fn add_element(&mut self, e: usize, k: &Matrix6<f64>) {
        self.diag[e] += k.fixed_view::<3, 3>(0, 0);
        self.upper[e] += k.fixed_view::<3, 3>(0, 3);
        self.lower[e + 1] += k.fixed_view::<3, 3>(3, 0);
        self.diag[e + 1] += k.fixed_view::<3, 3>(3, 3);
    }

    /// Sets the blocks of a block row (`lower` is ignored on the first
    /// node, `upper` on the last).
    #[cfg(feature = "faer-lu")]
    #[inline]
    pub fn set_row(&mut self, row: BlockRow) {
        self.diag[row.node] = *row.diag;
        self.lower[row.node] = *row.lower;
        self.upper[row.node] = *row.upper;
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
        self.factor.begin(first);
        for i in first..n {
            let row = BlockRow {
                node: i,
                diag: &self.diag[i],
                lower: &self.lower[i],
                upper: &self.upper[i],
            };
            let g = self.factor.eliminate(
                row,
                Vector3::new(rhs[3 * i], rhs[3 * i + 1], rhs[3 * i + 2]),
            );
            rhs[3 * i..3 * i + 3].copy_from_slice(g.as_slice());
        }
        self.factor.back_substitute(rhs)
    }
}

/// The inertia of a symmetric block-tridiagonal matrix restricted to its
/// free nodes ([`BlockTridiagonal::inertia`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    /// The number of negative eigenvalues.
    pub negative: usize,
    /// `v^T D'_i v` of the direction written out (the most negative
    /// eigenvalue of the pivot blocks); `0` when `negative == 0`.
    pub curvature: f64,
}

impl BlockTridiagonal {
    /// Adds `shift * |A_jj|` to each diagonal entry of the nodes `first..`
    /// (a shift scaled per unknown, so that positions and angles are
    /// shifted alike, each in its own units).
    pub fn shift_diagonal(&mut self, first: usize, shift: f64) {
        for d in &mut self.diag[first..] {
            for j in 0..3 {
                d[(j, j)] += shift * d[(j, j)].abs();
            }
        }
    }

    /// The inertia of this matrix, taken symmetric, on the nodes `first..`
    /// (Sylvester's law of inertia), and a direction of negative curvature.
    ///
    /// For a symmetric matrix (`L_{i+1} = U_i^T`) the block elimination of
    /// [`BlockThomas`] is a block `LDL^T` factorization `A = P D P^T`,
    /// `P^T = I + superdiag(W_i)`, `D = diag(D'_i)`: the pivot blocks `D'_i`
    /// are the Schur complements, and `A` has as many negative eigenvalues as
    /// the `D'_i` have together (each a symmetric 3x3, its eigenvalues
    /// computed directly). Where there are some, `direction` receives the
    /// solution `x` of `P^T x = z`, with `z` zero but for the eigenvector
    /// `v` of the most negative eigenvalue `lambda` of the pivot blocks: then
    /// `x^T A x = z^T D z = lambda < 0` (a back substitution, nothing else).
    /// The entries of the nodes before `first` are zero.
    pub fn inertia(
        &mut self,
        first: usize,
        direction: &mut [f64],
    ) -> Result<Inertia, SingularPivot> {
        let n = self.nodes();
        debug_assert_eq!(direction.len(), 3 * n);
        direction.fill(0.0);
        let mut inertia = Inertia {
            negative: 0,
            curvature: 0.0,
        };
        self.factor.begin(first);
        let mut most_negative = None;
        for i in first..n {
            let mut d = self.diag[i];
            if i > first {
                d -= self.lower[i] * self.factor.w[i - 1];
            }
            let eigen = ((d + d.transpose()) * 0.5).symmetric_eigen();
            for (k, &lambda) in eigen.eigenvalues.iter().enumerate() {
                if lambda < 0.0 {
                    inertia.negative += 1;
                    if lambda < inertia.curvature {
                        inertia.curvature = lambda;
                        most_negative = Some((i, eigen.eigenvectors.column(k).into_owned()));
                    }
                }
            }
            let inv = inverse(&d).ok_or(SingularPivot { node: i })?;
            if i + 1 < n {
                self.factor.w[i] = inv * self.upper[i];
            }
        }
        if let Some((i, v)) = most_negative {
            direction[3 * i..3 * i + 3].copy_from_slice(v.as_slice());
            self.factor.back_substitute(direction)?;
        }
        Ok(inertia)
    }
}

/// Block Gaussian elimination without pivoting (block Thomas algorithm) of
/// a block-tridiagonal system `L_i x_{i-1} + D_i x_i + U_i x_{i+1} = b_i`,
/// fed one block row at a time in node order:
///
/// ```text
///   D'_i = D_i - L_i W_{i-1},   W_i = D'_i^{-1} U_i,   g_i = D'_i^{-1} (b_i - L_i g_{i-1})
///   x_last = g_last,            x_i = g_i - W_i x_{i+1}
/// ```
///
/// A row needs only its own blocks and what the previous row left behind
/// (`W_{i-1}`, `g_{i-1}`), so the Newton assembly hands each node's blocks
/// over as soon as its two elements are done and the matrix is never stored;
/// only the `W_i` are kept for the back substitution.
#[derive(Debug, Clone)]
pub struct BlockThomas {
    /// `W_i = D'_i^{-1} U_i` per node.
    w: Vec<Matrix3<f64>>,
    /// First unknown node (the nodes before it are prescribed).
    first: usize,
    /// `g` of the previous row.
    previous: Vector3<f64>,
    /// `g` of the previous row of the three more right-hand sides
    /// ([`Self::eliminate_with_columns`]).
    previous_columns: Matrix3<f64>,
    singular: Option<SingularPivot>,
}

/// Block row `node` of a block-tridiagonal matrix: the blocks left of
/// (`lower`), on (`diag`) and right of (`upper`) its diagonal.
#[derive(Debug, Clone, Copy)]
pub struct BlockRow<'a> {
    pub node: usize,
    pub diag: &'a Matrix3<f64>,
    pub lower: &'a Matrix3<f64>,
    pub upper: &'a Matrix3<f64>,
}

impl BlockThomas {
    pub fn new(nodes: usize) -> Self {
        Self {
            w: vec![Matrix3::zeros(); nodes],
            first: 0,
            previous: Vector3::zeros(),
            previous_columns: Matrix3::zeros(),
            singular: None,
        }
    }

    /// Starts a new system whose unknowns are the nodes `first..`.
    #[inline]
    pub fn begin(&mut self, first: usize) {
        self.first = first;
        self.singular = None;
    }

    /// Eliminates a block row (rows must come in node order; rows before
    /// `first` are skipped, `lower` is ignored on the row `first` and `upper`
    /// on the last row) with right-hand side `rhs`, and returns its reduced
    /// right-hand side `g`, which the caller keeps in the solution vector
    /// for [`Self::back_substitute`]. After a singular pivot the remaining
    /// rows are skipped and the back substitution reports it.
    #[inline]
    pub fn eliminate(&mut self, row: BlockRow, rhs: Vector3<f64>) -> Vector3<f64> {
        let Some((inv, carried)) = self.reduce_pivot(&row) else {
            return rhs;
        };
        let g = if carried {
            rhs - row.lower * self.previous
        } else {
            rhs
        };
        self.previous = inv * g;
        self.previous
    }

    /// [`Self::eliminate`] of the same block row for four right-hand sides
    /// at once, `rhs` and the three `columns` of a low-rank update (their
    /// `g` carried beside the first's): returns the reduced right-hand
    /// sides; each column is then finished by its own
    /// [`Self::back_substitute`]. A row sequence must use this function
    /// throughout or [`Self::eliminate`] throughout.
    #[inline]
    pub fn eliminate_with_columns(
        &mut self,
        row: BlockRow,
        rhs: Vector3<f64>,
        columns: Matrix3<f64>,
    ) -> (Vector3<f64>, Matrix3<f64>) {
        let Some((inv, carried)) = self.reduce_pivot(&row) else {
            return (rhs, columns);
        };
        let (g, g2) = if carried {
            (
                rhs - row.lower * self.previous,
                columns - row.lower * self.previous_columns,
            )
        } else {
            (rhs, columns)
        };
        self.previous = inv * g;
        self.previous_columns = inv * g2;
        (self.previous, self.previous_columns)
    }

    /// The pivot of a block row, shared by both eliminations: `None` for a
    /// row skipped (before `first`, or after a singular pivot, which it
    /// records); else the inverse of `diag - lower w_{node-1}` (with
    /// `w_node` stored) and whether the previous row's `g` is carried in.
    #[inline]
    fn reduce_pivot(&mut self, row: &BlockRow) -> Option<(Matrix3<f64>, bool)> {
        let node = row.node;
        if node < self.first || self.singular.is_some() {
            return None;
        }
        let carried = node > self.first;
        let mut d = *row.diag;
        if carried {
            d -= row.lower * self.w[node - 1];
        }
        match inverse(&d) {
            Some(inv) => {
                if node + 1 < self.w.len() {
                    self.w[node] = inv * row.upper;
                }
                Some((inv, carried))
            }
            None => {
                self.singular = Some(SingularPivot { node });
                None
            }
        }
    }

    /// Back substitution over `rhs` (3 entries per node, the free ones
    /// holding the `g` returned by [`Self::eliminate`]); on return the free
    /// entries hold `x`, the prescribed ones are untouched.
    pub fn back_substitute(&self, rhs: &mut [f64]) -> Result<(), SingularPivot> {
        if let Some(singular) = self.singular {
            return Err(singular);
        }
        let n = self.w.len();
        debug_assert_eq!(rhs.len(), 3 * n);
        for i in (self.first..n.saturating_sub(1)).rev() {
            let xn = Vector3::new(rhs[3 * i + 3], rhs[3 * i + 4], rhs[3 * i + 5]);
            let corr = self.w[i] * xn;
            rhs[3 * i] -= corr.x;
            rhs[3 * i + 1] -= corr.y;
            rhs[3 * i + 2] -= corr.z;
        }
        Ok(())
    }
}

/// The inverse of a 3x3 block as its adjugate over its determinant (one
/// division), or `None` if the block is singular or the inverse is not
/// finite.
#[inline]
fn inverse(m: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let (m00, m01, m02) = (m[(0, 0)], m[(0, 1)], m[(0, 2)]);
    let (m10, m11, m12) = (m[(1, 0)], m[(1, 1)], m[(1, 2)]);
    let (m20, m21, m22) = (m[(2, 0)], m[(2, 1)], m[(2, 2)]);
    // Cofactors of the first row, then the others.
    let c00 = m11 * m22 - m12 * m21;
    let c01 = m12 * m20 - m10 * m22;
    let c02 = m10 * m21 - m11 * m20;
    let determinant = m00 * c00 + m01 * c01 + m02 * c02;
    if determinant == 0.0 {
        return None;
    }
    let inv_det = 1.0 / determinant;
    let c10 = m02 * m21 - m01 * m22;
    let c11 = m00 * m22 - m02 * m20;
    let c12 = m01 * m20 - m00 * m21;
    let c20 = m01 * m12 - m02 * m11;
    let c21 = m02 * m10 - m00 * m12;
    let c22 = m00 * m11 - m01 * m10;
    // inverse = adjugate / det, adjugate = cofactors transposed.
    let inv = Matrix3::new(
        c00 * inv_det,
        c10 * inv_det,
        c20 * inv_det,
        c01 * inv_det,
        c11 * inv_det,
        c21 * inv_det,
        c02 * inv_det,
        c12 * inv_det,
        c22 * inv_det,
    );
    // A non-finite entry makes the sum non-finite.
    inv.sum().is_finite().then_some(inv)
}

/// faer's sparse LU, kept to be measured against the block solve.
#[cfg(feature = "faer-lu")]
mod faer_lu {
    use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
    use faer::sparse::linalg::lu::{factorize_symbolic_lu, NumericLu, SymbolicLu};
    use faer::sparse::{SparseColMat, Triplet};
    use faer::{Conj, MatMut, Par};

    use super::{BlockTridiagonal, SingularPivot};

    /// Where a value of the sparse matrix comes from.
    const FROM_ZERO: u32 = u32::MAX;
    const FROM_ONE: u32 = u32::MAX - 1;

    /// faer's sparse LU on the block-tridiagonal pattern of all `3 nodes` dofs.
    ///
    /// The pattern (every entry of the diagonal and off-diagonal blocks) is
    /// fixed for the run, so its symbolic factorization is computed once here;
    /// each solve copies the block values into the CSC values and refactors
    /// numerically with preallocated scratch. A prescribed root (`first == 1`)
    /// keeps the pattern: its rows and columns become those of the identity and
    /// its right-hand side is set aside.
    pub struct FaerSparseLu {
        matrix: SparseColMat<usize, f64>,
        /// For each CSC value, its index into the flattened blocks
        /// (`diag`, `lower`, `upper`, each node's 3x3 column-major) when all
        /// nodes are free, and when the root is prescribed.
        source_free: Vec<u32>,
        source_clamped: Vec<u32>,
        symbolic: SymbolicLu<usize>,
        numeric: NumericLu<usize, f64>,
        scratch_req: StackReq,
        scratch: MemBuffer,
    }

    impl Clone for FaerSparseLu {
        fn clone(&self) -> Self {
            Self {
                matrix: self.matrix.clone(),
                source_free: self.source_free.clone(),
                source_clamped: self.source_clamped.clone(),
                symbolic: self.symbolic.clone(),
                numeric: self.numeric.clone(),
                scratch_req: self.scratch_req,
                scratch: MemBuffer::new(self.scratch_req),
            }
        }
    }

    impl std::fmt::Debug for FaerSparseLu {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.debug_struct("FaerSparseLu")
                .field("dofs", &self.matrix.nrows())
                .field("nonzeros", &self.source_free.len())
                .finish_non_exhaustive()
        }
    }

    impl FaerSparseLu {
        pub fn new(nodes: usize) -> Self {
            let block_len = 9 * nodes;
            let mut triplets = Vec::with_capacity(27 * nodes);
            for bi in 0..nodes {
                for bj in bi.saturating_sub(1)..(bi + 2).min(nodes) {
                    let (kind, node) = if bj == bi {
                        (0, bi)
                    } else if bj + 1 == bi {
                        (1, bi)
                    } else {
                        (2, bi)
                    };
                    for j in 0..3 {
                        for i in 0..3 {
                            let source = kind * block_len + 9 * node + 3 * j + i;
                            triplets.push(Triplet::new(3 * bi + i, 3 * bj + j, source as f64));
                        }
                    }
                }
            }
            let dofs = 3 * nodes;
            let matrix = SparseColMat::<usize, f64>::try_new_from_triplets(dofs, dofs, &triplets)
                .expect("block-tridiagonal pattern");
            let mut source_free = Vec::with_capacity(matrix.val().len());
            let mut source_clamped = Vec::with_capacity(matrix.val().len());
            {
                let m = matrix.as_ref();
                for col in 0..dofs {
                    let rows = m.symbolic().row_idx_of_col_raw(col);
                    let vals = m.val_of_col(col);
                    for (&row, &v) in rows.iter().zip(vals) {
                        source_free.push(v as u32);
                        source_clamped.push(if row < 3 || col < 3 {
                            if row == col {
                                FROM_ONE
                            } else {
                                FROM_ZERO
                            }
                        } else {
                            v as u32
                        });
                    }
                }
            }
            let symbolic = factorize_symbolic_lu(matrix.symbolic(), Default::default())
                .expect("symbolic LU of the block-tridiagonal pattern");
            let scratch_req = StackReq::any_of(&[
                symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
                symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
            ]);
            Self {
                matrix,
                source_free,
                source_clamped,
                symbolic,
                numeric: NumericLu::new(),
                scratch_req,
                scratch: MemBuffer::new(scratch_req),
            }
        }

        /// Refactors with the values of `blocks` and solves, with the contract of
        /// [`BlockTridiagonal::solve_in_place`] for `first` in {0, 1}.
        pub fn solve_in_place(
            &mut self,
            blocks: &BlockTridiagonal,
            first: usize,
            rhs: &mut [f64],
        ) -> Result<(), SingularPivot> {
            let nodes = blocks.nodes();
            if first >= nodes {
                return Ok(());
            }
            debug_assert!(first <= 1);
            let source = if first == 0 {
                &self.source_free
            } else {
                &self.source_clamped
            };
            let block_len = 9 * nodes;
            let value_of = |index: u32| -> f64 {
                match index {
                    FROM_ZERO => 0.0,
                    FROM_ONE => 1.0,
                    _ => {
                        let index = index as usize;
                        let (kind, rest) = (index / block_len, index % block_len);
                        let m = match kind {
                            0 => &blocks.diag[rest / 9],
                            1 => &blocks.lower[rest / 9],
                            _ => &blocks.upper[rest / 9],
                        };
                        m.as_slice()[rest % 9]
                    }
                }
            };
            for (v, &s) in self.matrix.val_mut().iter_mut().zip(source) {
                *v = value_of(s);
            }
            let lu = self
                .symbolic
                .factorize_numeric_lu(
                    &mut self.numeric,
                    self.matrix.as_ref(),
                    Par::Seq,
                    MemStack::new(&mut self.scratch),
                    Default::default(),
                )
                .map_err(|_| SingularPivot { node: first })?;
            let kept = [rhs[0], rhs[1], rhs[2]];
            if first == 1 {
                rhs[..3].fill(0.0);
            }
            let len = rhs.len();
            lu.solve_in_place_with_conj(
                Conj::No,
                MatMut::from_column_major_slice_mut(rhs, len, 1),
                Par::Seq,
                MemStack::new(&mut self.scratch),
            );
            if first == 1 {
                rhs[..3].copy_from_slice(&kept);
            }
            if rhs.iter().all(|v| v.is_finite()) {
                Ok(())
            } else {
                Err(SingularPivot { node: first })
            }
        }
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

    /// A right-hand side and three more columns eliminated together, fed
    /// row by row as the Newton assembly does, against four dense LU
    /// solves of the same unsymmetric matrix (node 0 prescribed).
    #[test]
    fn four_right_hand_sides_eliminated_together_match_dense_lu() {
        let nodes = 6;
        let mut a = BlockTridiagonal::new(nodes);
        let mut dense = DMatrix::<f64>::zeros(3 * nodes, 3 * nodes);
        for e in 0..nodes - 1 {
            let mut k =
                Matrix6::from_fn(|i, j| (((i * 5 + j * 11 + 3 * e) % 7) as f64 * 0.7).cos());
            k += Matrix6::identity() * 5.0;
            a.add_element(e, &k);
            for i in 0..6 {
                for j in 0..6 {
                    dense[(3 * e + i, 3 * e + j)] += k[(i, j)];
                }
            }
        }
        let b: Vec<f64> = (0..3 * nodes).map(|i| (0.9 * i as f64).sin()).collect();
        let dofs = 3 * nodes;
        let u: Vec<Vec<f64>> = (0..3)
            .map(|k| {
                (0..dofs)
                    .map(|i| (1.3 * i as f64 + k as f64).cos())
                    .collect()
            })
            .collect();
        let mut thomas = BlockThomas::new(nodes);
        thomas.begin(1);
        let (mut x, mut z) = (b.clone(), u.clone());
        for i in 0..nodes {
            let row = BlockRow {
                node: i,
                diag: &a.diag[i],
                lower: &a.lower[i],
                upper: &a.upper[i],
            };
            let (g, g2) = thomas.eliminate_with_columns(
                row,
                Vector3::from_column_slice(&b[3 * i..3 * i + 3]),
                Matrix3::from_fn(|r, k| u[k][3 * i + r]),
            );
            x[3 * i..3 * i + 3].copy_from_slice(g.as_slice());
            for (k, column) in z.iter_mut().enumerate() {
                for r in 0..3 {
                    column[3 * i + r] = g2[(r, k)];
                }
            }
        }
        thomas.back_substitute(&mut x).unwrap();
        for column in z.iter_mut() {
            thomas.back_substitute(column).unwrap();
        }
        let lu = dense
            .view((3, 3), (3 * nodes - 3, 3 * nodes - 3))
            .into_owned()
            .lu();
        for (solved, rhs) in [(&x, &b), (&z[0], &u[0]), (&z[1], &u[1]), (&z[2], &u[2])] {
            let reference = lu
                .solve(&nalgebra::DVector::from_column_slice(&rhs[3..]))
                .unwrap();
            for i in 0..reference.len() {
                assert!((solved[3 + i] - reference[i]).abs() < 1e-12);
            }
            assert_eq!(&solved[..3], &rhs[..3]);
        }
    }

    /// A symmetric block-tridiagonal matrix with `negative` eigenvalues
    /// below zero: a sum of element matrices `B^T diag B` with mixed signs.
    fn symmetric_indefinite(nodes: usize, shift: f64) -> (BlockTridiagonal, DMatrix<f64>) {
        let mut a = BlockTridiagonal::new(nodes);
        let mut dense = DMatrix::<f64>::zeros(3 * nodes, 3 * nodes);
        for e in 0..nodes - 1 {
            let b = Matrix6::from_fn(|i, j| (((i * 5 + j * 3 + 2 * e) % 7) as f64 * 0.3).sin());
            let mut k = b.transpose() * b + Matrix6::identity() * shift;
            k[(0, 0)] += (e as f64 * 1.7).cos();
            a.add_element(e, &k);
            for i in 0..6 {
                for j in 0..6 {
                    dense[(3 * e + i, 3 * e + j)] += k[(i, j)];
                }
            }
        }
        (a, dense)
    }

    #[test]
    fn inertia_counts_the_negative_eigenvalues_of_dense_symmetric_eigen() {
        let nodes = 8;
        let mut seen = std::collections::BTreeSet::new();
        for shift in [0.5, 0.0, -0.3, -0.8, -1.5, -3.0] {
            let (mut a, dense) = symmetric_indefinite(nodes, shift);
            let free = dense
                .view((3, 3), (3 * nodes - 3, 3 * nodes - 3))
                .into_owned();
            let eigenvalues = free.clone().symmetric_eigen().eigenvalues;
            let negative = eigenvalues.iter().filter(|&&l| l < 0.0).count();
            let mut x = vec![0.0; 3 * nodes];
            let inertia = a.inertia(1, &mut x).unwrap();
            assert_eq!(inertia.negative, negative, "shift {shift}: {eigenvalues}");
            seen.insert(negative);
            assert_eq!(&x[..3], &[0.0; 3]);
            if negative > 0 {
                // x^T A x is the pivot block's eigenvalue, and negative.
                let xv = nalgebra::DVector::from_column_slice(&x[3..]);
                let curvature = (xv.transpose() * &free * &xv)[(0, 0)];
                assert!(curvature < 0.0);
                assert!(
                    (curvature - inertia.curvature).abs()
                        <= 1e-12 * free.norm() * xv.norm_squared(),
                    "{curvature} vs {}",
                    inertia.curvature
                );
            } else {
                assert!(x.iter().all(|&v| v == 0.0));
            }
        }
        assert!(
            seen.len() >= 3,
            "the shifts must give several counts: {seen:?}"
        );
    }

    #[test]
    #[cfg(feature = "faer-lu")]
    fn faer_sparse_lu_matches_block_thomas() {
        let nodes = 7;
        let mut a = BlockTridiagonal::new(nodes);
        for e in 0..nodes - 1 {
            let mut k = Matrix6::from_fn(|i, j| ((i * 5 + j * 3 + 2 * e) % 7) as f64 * 0.1 - 0.2);
            k += Matrix6::identity() * 3.0;
            a.add_element(e, &k);
        }
        let b: Vec<f64> = (0..3 * nodes).map(|i| (i as f64 * 0.37).cos()).collect();
        let mut lu = FaerSparseLu::new(nodes);
        for first in [0, 1] {
            let mut x_ref = b.clone();
            a.clone().solve_in_place(first, &mut x_ref).unwrap();
            let mut x = b.clone();
            lu.solve_in_place(&a, first, &mut x).unwrap();
            for i in 0..x.len() {
                assert!((x[i] - x_ref[i]).abs() < 1e-12, "first {first}, dof {i}");
            }
        }
    }
}
