//! Sparse direct solution of symmetric (possibly indefinite) systems by faer's
//! supernodal `LDLᵀ` factorisation with a fill-reducing (AMD) ordering.
//!
//! Saddle-point systems `[A Bᵀ; B 0]` are quasi-definite once each pivot's sign is
//! prescribed (+ for velocity, − for pressure): faer's dynamic regularisation then
//! replaces a pivot of the wrong sign or tiny magnitude by `±δ`. The few perturbed
//! pivots are corrected by iterative refinement against the exact matrix, which
//! also guards against round-off: the solve stops when `‖b − A x‖ ≤ tol ‖b‖`.
//!
//! The symbolic analysis depends only on the sparsity pattern: it is computed once
//! per mesh and reused by every numeric factorisation.
//!
//! Scratch memory is faer's way: the solves take a [`DirectWorkspace`] that the
//! caller makes once (per mesh, beside the solver) and lends in, so a solve in the
//! time loop allocates nothing; the factorisations and [`SparseLu`]'s solves keep
//! their scratch in the solver, which is made once per mesh.
//!
//! The factors may be kept in single precision ([`FactorPrecision::Single`]): the
//! matrix is rounded to `f32` and factorised there, so the factors are those of a
//! matrix `A + δA` with `‖δA‖ ≈ ε₃₂‖A‖` (`ε₃₂ ≈ 6e-8`), and `M⁻¹A = I + E` with
//! `‖E‖ ≲ κ(A)ε₃₂`. Used as the preconditioner of refinement or FGMRES against the
//! exact `A` in double precision (mixed-precision iterative refinement), they give
//! the double-precision solution at half the memory and memory traffic of the
//! factors, which is what the triangular solves are bound by.

use super::{CsrMatrix, SparsityPattern};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::{LdltParams, LdltRegularization};
use faer::mat::MatMut;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LdltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, Par, Side, Spec};
use std::sync::Arc;

/// Why a direct solve failed.
#[derive(Debug, thiserror::Error)]
pub enum DirectError {
    /// faer refused the analysis or ran out of memory.
    #[error("sparse factorisation failed: {0}")]
    Factorisation(String),
    /// Iterative refinement did not reach the tolerance.
    #[error("direct solve reached only a relative residual of {residual:.3e} after {refinements} refinement steps (wanted {tolerance:.1e})")]
    NotConverged {
        /// Final relative residual.
        residual: f64,
        /// Refinement steps taken.
        refinements: usize,
        /// Requested tolerance.
        tolerance: f64,
    },
    /// `factorize` was not called before `solve`.
    #[error("solve called before factorize")]
    NotFactorised,
}

/// Statistics of one direct solve.
#[derive(Clone, Copy, Debug, Default)]
pub struct DirectStats {
    /// Refinement steps after the first solve.
    pub refinements: usize,
    /// Final relative residual `‖b − Ax‖/‖b‖`.
    pub relative_residual: f64,
}

/// The precision the `LDLᵀ` factors are computed and stored in (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FactorPrecision {
    /// `f64` factors.
    #[default]
    Double,
    /// `f32` factors.
    Single,
}

/// The numeric factor's values.
enum FactorValues {
    Double(Vec<f64>),
    Single(Vec<f32>),
}

/// faer's scratch memory: grown to the largest request so far, then reused.
#[derive(Default)]
struct Scratch {
    buffer: Option<MemBuffer>,
    held: Option<StackReq>,
}

impl Scratch {
    /// A stack of at least `req`.
    fn stack(&mut self, req: StackReq) -> Result<&mut MemStack, DirectError> {
        let want = self.held.map_or(req, |held| held.or(req));
        if self.held != Some(want) || self.buffer.is_none() {
            self.buffer = Some(MemBuffer::try_new(want).map_err(|_| {
                DirectError::Factorisation("out of memory for faer's workspace".into())
            })?);
            self.held = Some(want);
        }
        Ok(MemStack::new(self.buffer.as_mut().expect("made above")))
    }
}

/// The scratch of [`SymmetricDirectSolver`]'s solves (the triangular solves'
/// stack, the single-precision copy of a right-hand side, the refinement's
/// residual), owned by the caller and lent to each solve. It grows on first use.
#[derive(Default)]
pub struct DirectWorkspace {
    stack: Scratch,
    single: Vec<f32>,
    residual: Vec<f64>,
}

impl DirectWorkspace {
    /// An empty workspace.
    pub fn new() -> Self {
        Self::default()
    }
}

/// A reusable `LDLᵀ` solver for one sparsity pattern.
pub struct SymmetricDirectSolver {
    pattern: Arc<SparsityPattern>,
    col_ptr: Vec<u32>,
    row_idx: Vec<u32>,
    signs: Vec<i8>,
    symbolic: SymbolicCholesky<u32>,
    factor: FactorValues,
    factorised: bool,
    /// The numeric factorisation's scratch.
    scratch: Scratch,
    /// Relative residual at which refinement stops.
    pub tolerance: f64,
    /// Maximum refinement steps.
    pub max_refinements: usize,
}

impl SymmetricDirectSolver {
    /// Symbolic analysis of a structurally symmetric pattern; `signs[i]` is the
    /// expected sign (+1 or −1) of pivot `i`.
    pub fn analyse(pattern: Arc<SparsityPattern>, signs: Vec<i8>) -> Result<Self, DirectError> {
        Self::analyse_with_ordering(pattern, signs, None)
    }

    /// As [`SymmetricDirectSolver::analyse`], with a given fill-reducing ordering
    /// `perm[new] = old` (e.g. from [`super::ordering::nested_dissection`]); AMD
    /// when `None`.
    pub fn analyse_with_ordering(
        pattern: Arc<SparsityPattern>,
        signs: Vec<i8>,
        perm: Option<Vec<u32>>,
    ) -> Result<Self, DirectError> {
        let n = pattern.nrows();
        assert_eq!(n, pattern.ncols());
        assert_eq!(signs.len(), n);
        // The matrix is symmetric, so its CSR arrays are also its CSC arrays; keep
        // the upper triangle only (what faer reads with Side::Upper).
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(pattern.nnz() / 2 + n);
        col_ptr.push(0u32);
        for j in 0..n {
            row_idx.extend(pattern.row(j).iter().copied().filter(|&i| i as usize <= j));
            col_ptr.push(u32::try_from(row_idx.len()).map_err(|_| {
                DirectError::Factorisation("more than 2^32 nonzeros in the upper triangle".into())
            })?);
        }
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let inverse = perm.as_ref().map(|p| {
            let mut inv = vec![0u32; p.len()];
            for (new, &old) in p.iter().enumerate() {
                inv[old as usize] = new as u32;
            }
            inv
        });
        let ordering = match (&perm, &inverse) {
            (Some(p), Some(inv)) => {
                SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(p, inv, n))
            }
            _ => SymmetricOrdering::Amd,
        };
        let symbolic = factorize_symbolic_cholesky(
            sym,
            Side::Upper,
            ordering,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| DirectError::Factorisation(format!("{e:?}")))?;
        Ok(SymmetricDirectSolver {
            pattern,
            col_ptr,
            row_idx,
            signs,
            symbolic,
            factor: FactorValues::Double(Vec::new()),
            factorised: false,
            scratch: Scratch::default(),
            tolerance: 1e-12,
            max_refinements: 10,
        })
    }

    /// Number of entries in the factor.
    pub fn factor_nnz(&self) -> usize {
        self.symbolic.len_val()
    }

    /// Bytes held by the factor.
    pub fn memory_bytes(&self) -> usize {
        let value_bytes = match self.factor {
            FactorValues::Double(_) => 8,
            FactorValues::Single(_) => 4,
        };
        self.symbolic.len_val() * value_bytes + (self.col_ptr.len() + self.row_idx.len()) * 4
    }

    /// Numeric factorisation of `matrix` (whose pattern must be the analysed one).
    pub fn factorize(&mut self, matrix: &CsrMatrix) -> Result<(), DirectError> {
        self.factorize_in(matrix, FactorPrecision::Double)
    }

    /// [`Self::factorize`] with factors of the given precision.
    pub fn factorize_in(
        &mut self,
        matrix: &CsrMatrix,
        precision: FactorPrecision,
    ) -> Result<(), DirectError> {
        assert!(
            Arc::ptr_eq(matrix.pattern(), &self.pattern) || **matrix.pattern() == *self.pattern
        );
        let n = matrix.nrows();
        let upper: Vec<f64> = (0..n)
            .flat_map(|j| {
                let (cols, vals) = matrix.row(j);
                cols.iter()
                    .zip(vals)
                    .filter(move |(&i, _)| i as usize <= j)
                    .map(|(_, &v)| v)
            })
            .collect();
        let scale = upper.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
        // The old values' buffer is reused when the precision stays.
        let old = std::mem::replace(&mut self.factor, FactorValues::Double(Vec::new()));
        self.factor = match precision {
            FactorPrecision::Double => {
                let mut values = match old {
                    FactorValues::Double(v) => v,
                    FactorValues::Single(_) => Vec::new(),
                };
                self.factorize_as(&upper, &mut values, 1e-10 * scale, 1e-13 * scale)?;
                FactorValues::Double(values)
            }
            FactorPrecision::Single => {
                let mut values = match old {
                    FactorValues::Single(v) => v,
                    FactorValues::Double(_) => Vec::new(),
                };
                let upper: Vec<f32> = upper.iter().map(|&v| v as f32).collect();
                let scale = scale as f32;
                self.factorize_as(&upper, &mut values, 1e-7 * scale, 1e-9 * scale)?;
                FactorValues::Single(values)
            }
        };
        self.factorised = true;
        Ok(())
    }

    /// The numeric `LDLᵀ` of the upper triangle `upper` (the analysed pattern) into
    /// `values`, pivots of the wrong sign or below `epsilon` replaced by `±delta`.
    fn factorize_as<T: faer::traits::ComplexField<Real = T> + Copy>(
        &mut self,
        upper: &[T],
        values: &mut Vec<T>,
        delta: T,
        epsilon: T,
    ) -> Result<(), DirectError> {
        let n = self.pattern.nrows();
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx),
            upper,
        );
        values.resize(self.symbolic.len_val(), T::zero_impl());
        let par = Par::rayon(0);
        let params: Spec<LdltParams, T> = Default::default();
        let stack = self.scratch.stack(
            self.symbolic
                .factorize_numeric_ldlt_scratch::<T>(par, params),
        )?;
        self.symbolic
            .factorize_numeric_ldlt(
                values,
                a,
                Side::Upper,
                LdltRegularization {
                    dynamic_regularization_signs: Some(&self.signs),
                    dynamic_regularization_delta: delta,
                    dynamic_regularization_epsilon: epsilon,
                },
                par,
                stack,
                params,
            )
            .map_err(|e| DirectError::Factorisation(format!("{e:?}")))?;
        Ok(())
    }

    /// Size of the (square) matrix.
    pub fn num_rows(&self) -> usize {
        self.pattern.nrows()
    }

    /// Applies the factorisation once: `x = (LDLᵀ)⁻¹ b`, in place, with the scratch
    /// of `workspace`.
    pub fn apply_factor_in_place(
        &self,
        x: &mut [f64],
        workspace: &mut DirectWorkspace,
    ) -> Result<(), DirectError> {
        if !self.factorised {
            return Err(DirectError::NotFactorised);
        }
        match &self.factor {
            FactorValues::Double(values) => self.solve_with(values, x, &mut workspace.stack)?,
            FactorValues::Single(values) => {
                // Scaled so that no entry under- or overflows in f32.
                let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                if scale == 0.0 {
                    return Ok(());
                }
                let y = &mut workspace.single;
                y.clear();
                y.extend(x.iter().map(|&v| (v / scale) as f32));
                self.solve_with(values, y, &mut workspace.stack)?;
                for (xi, yi) in x.iter_mut().zip(y.iter()) {
                    *xi = f64::from(*yi) * scale;
                }
            }
        }
        Ok(())
    }

    /// `x ← (LDLᵀ)⁻¹ x` with the factor values `values`, in their precision.
    fn solve_with<T: faer::traits::ComplexField<Real = T> + Copy>(
        &self,
        values: &[T],
        x: &mut [T],
        scratch: &mut Scratch,
    ) -> Result<(), DirectError> {
        // One thread: a single right-hand side's triangular solves are bound by
        // memory traffic, and splitting them costs more in synchronisation than
        // the second core adds (measured: 10–14 % faster on one thread).
        let par = Par::Seq;
        let ldlt = LdltRef::new(&self.symbolic, values);
        let stack = scratch.stack(self.symbolic.solve_in_place_scratch::<T>(1, par))?;
        let rhs = MatMut::from_column_major_slice_mut(x, x.len(), 1);
        ldlt.solve_in_place_with_conj(Conj::No, rhs, par, stack);
        Ok(())
    }

    /// Solves `A x = b` with iterative refinement against `a` (the factorised
    /// matrix, or one close to it: the factorisation then acts as a preconditioner
    /// of the refinement).
    /// The scratch is lent in by `workspace`.
    pub fn solve_into(
        &self,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
        workspace: &mut DirectWorkspace,
    ) -> Result<DirectStats, DirectError> {
        let bnorm = super::norm2(b).max(1e-300);
        x.copy_from_slice(b);
        self.apply_factor_in_place(x, workspace)?;
        let mut r = std::mem::take(&mut workspace.residual);
        r.resize(b.len(), 0.0);
        let result = self.refine(a, b, x, &mut r, bnorm, workspace);
        workspace.residual = r;
        result
    }

    /// The refinement loop of [`Self::solve_into`], with the residual in `r`.
    fn refine(
        &self,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
        r: &mut [f64],
        bnorm: f64,
        workspace: &mut DirectWorkspace,
    ) -> Result<DirectStats, DirectError> {
        let mut stats = DirectStats::default();
        loop {
            a.mul_vec_into(x, r);
            for (ri, bi) in r.iter_mut().zip(b) {
                *ri = bi - *ri;
            }
            stats.relative_residual = super::norm2(r) / bnorm;
            if stats.relative_residual <= self.tolerance {
                return Ok(stats);
            }
            if stats.refinements == self.max_refinements {
                return Err(DirectError::NotConverged {
                    residual: stats.relative_residual,
                    refinements: stats.refinements,
                    tolerance: self.tolerance,
                });
            }
            self.apply_factor_in_place(r, workspace)?;
            super::axpy(1.0, r, x);
            stats.refinements += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_small_saddle_point_system() {
        // [2 1 1; 1 3 1; 1 1 0]: a 2×2 SPD block with one constraint row.
        let t = [
            (0, 0, 2.0),
            (0, 1, 1.0),
            (1, 0, 1.0),
            (1, 1, 3.0),
            (0, 2, 1.0),
            (2, 0, 1.0),
            (1, 2, 1.0),
            (2, 1, 1.0),
            (2, 2, 0.0),
        ];
        let a = CsrMatrix::from_triplets(3, 3, &t);
        let mut s = SymmetricDirectSolver::analyse(a.pattern().clone(), vec![1, 1, -1]).unwrap();
        s.factorize(&a).unwrap();
        let x_exact = [1.0, -2.0, 0.5];
        let b = a.mul_vec(&x_exact);
        let mut x = vec![0.0; 3];
        let stats = s
            .solve_into(&a, &b, &mut x, &mut DirectWorkspace::new())
            .unwrap();
        assert!(stats.relative_residual < 1e-12);
        for i in 0..3 {
            assert!((x[i] - x_exact[i]).abs() < 1e-12);
        }
    }
}

/// A reusable sparse LU factorisation (faer, with partial pivoting and a
/// fill-reducing column ordering) for general square matrices of one pattern.
///
/// The CSR arrays of `A` are the CSC arrays of `Aᵀ`; faer factorises `Aᵀ` and
/// solves with its transpose, so no copy of the pattern is made.
pub struct SparseLu {
    pattern: Arc<SparsityPattern>,
    col_ptr: Vec<u32>,
    symbolic: faer::sparse::linalg::lu::SymbolicLu<u32>,
    numeric: Option<faer::sparse::linalg::lu::NumericLu<u32, f64>>,
    /// The factorisation's and the solves' scratch.
    scratch: Scratch,
}

impl SparseLu {
    /// Symbolic analysis of `pattern`.
    pub fn analyse(pattern: Arc<SparsityPattern>) -> Result<Self, DirectError> {
        let n = pattern.nrows();
        assert_eq!(n, pattern.ncols());
        let col_ptr = pattern
            .row_ptr()
            .iter()
            .map(|&p| {
                u32::try_from(p)
                    .map_err(|_| DirectError::Factorisation("more than 2^32 nonzeros".into()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, pattern.col_idx());
        let symbolic = faer::sparse::linalg::lu::factorize_symbolic_lu(sym, Default::default())
            .map_err(|e| DirectError::Factorisation(format!("{e:?}")))?;
        Ok(SparseLu {
            pattern,
            col_ptr,
            symbolic,
            numeric: None,
            scratch: Scratch::default(),
        })
    }

    /// Numeric factorisation of `matrix` (with the analysed pattern).
    pub fn factorize(&mut self, matrix: &CsrMatrix) -> Result<(), DirectError> {
        assert!(
            Arc::ptr_eq(matrix.pattern(), &self.pattern) || **matrix.pattern() == *self.pattern
        );
        let n = matrix.nrows();
        let at = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, self.pattern.col_idx()),
            matrix.values(),
        );
        // As faer's `Lu::try_new_with_symbolic`, with the scratch kept.
        self.numeric = None;
        let mut numeric = faer::sparse::linalg::lu::NumericLu::new();
        let par = faer::get_global_parallelism();
        let stack = self.scratch.stack(
            self.symbolic
                .factorize_numeric_lu_scratch::<f64>(par, Default::default()),
        )?;
        self.symbolic
            .factorize_numeric_lu(&mut numeric, at, par, stack, Default::default())
            .map_err(|e| DirectError::Factorisation(format!("{e:?}")))?;
        self.numeric = Some(numeric);
        Ok(())
    }

    /// Solves `A X = B` in place for the columns of `rhs` (column-major, `n × k`).
    pub fn solve_in_place(&mut self, rhs: &mut [f64], num_rhs: usize) -> Result<(), DirectError> {
        let numeric = self.numeric.as_ref().ok_or(DirectError::NotFactorised)?;
        let n = self.pattern.nrows();
        assert_eq!(rhs.len(), n * num_rhs);
        let m = MatMut::from_column_major_slice_mut(rhs, n, num_rhs);
        let par = faer::get_global_parallelism();
        let stack = self.scratch.stack(
            self.symbolic
                .solve_transpose_in_place_scratch::<f64>(num_rhs, par),
        )?;
        faer::sparse::linalg::lu::LuRef::new_unchecked(&self.symbolic, numeric)
            .solve_transpose_in_place_with_conj(Conj::No, m, par, stack);
        Ok(())
    }
}

#[cfg(test)]
mod lu_tests {
    use super::*;

    #[test]
    fn lu_solves_a_nonsymmetric_system_with_two_right_hand_sides() {
        let t = [
            (0, 0, 4.0),
            (0, 1, 1.0),
            (1, 0, -2.0),
            (1, 1, 3.0),
            (1, 2, 1.0),
            (2, 1, 0.5),
            (2, 2, 2.0),
        ];
        let a = CsrMatrix::from_triplets(3, 3, &t);
        let mut lu = SparseLu::analyse(a.pattern().clone()).unwrap();
        lu.factorize(&a).unwrap();
        let x1 = [1.0, 2.0, 3.0];
        let x2 = [-1.0, 0.5, 0.25];
        let mut rhs: Vec<f64> = a.mul_vec(&x1).into_iter().chain(a.mul_vec(&x2)).collect();
        lu.solve_in_place(&mut rhs, 2).unwrap();
        for i in 0..3 {
            assert!((rhs[i] - x1[i]).abs() < 1e-13 && (rhs[3 + i] - x2[i]).abs() < 1e-13);
        }
    }
}
