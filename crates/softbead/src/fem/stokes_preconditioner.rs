//! The block-diagonal preconditioner of the Stokes saddle-point system for MINRES.
//!
//! For `[A Bᵀ; B 0]` with `A` the viscous block, the ideal block-diagonal
//! preconditioner `diag(A, S)` with the Schur complement `S = B A⁻¹ Bᵀ` is
//! spectrally equivalent to `diag(L, M_p/μ)` (Silvester & Wathen 1994), where
//! - `L` is the scalar P2 viscous Laplacian `∫ μ ∇φᵢ·∇φⱼ` applied to each velocity
//!   component (Korn's inequality makes it equivalent to the `2μ ε:ε` form), and
//! - `M_p/μ` is the P1 pressure mass matrix weighted by the inverse viscosity of
//!   each cell (robust to viscosity jumps, Grinevich & Olshanskii 2009).
//!
//! `L⁻¹` is approximated by one V-cycle of smoothed-aggregation AMG per component,
//! `(M_p/μ)⁻¹` by Chebyshev–Jacobi iterations (the Jacobi-scaled P1 mass matrix has
//! its spectrum in `[1/2, 5/2]` on tetrahedra, Wathen 1987). MINRES needs the
//! preconditioner symmetric positive definite, which both pieces are.

use super::assembly::{assemble, ElementBlock, SharedTarget};
use super::element::{MapAtPoint, Tabulation, P2_NODES};
use super::quadrature::Quadrature;
use super::stokes::{StokesSpace, FIXED};
use crate::la::{CsrMatrix, SparsityPattern};
use crate::mesh::QuadraticMesh;
use std::sync::Arc;

/// The two preconditioner matrices: the scalar viscous Laplacian on the free
/// velocity nodes, and the inverse-viscosity-weighted pressure mass matrix (its
/// pinned row, if any, replaced by the identity).
pub struct StokesPreconditionerMatrices {
    /// `∫ μ ∇φᵢ·∇φⱼ` over the free P2 nodes.
    pub laplacian: CsrMatrix,
    /// `∫ ψᵢ ψⱼ / μ` over the pressure dofs.
    pub pressure_mass: CsrMatrix,
}

/// Assembles the preconditioner matrices for the viscosity `viscosity` (per cell).
pub fn assemble_preconditioner_matrices(
    space: &StokesSpace,
    mesh: &QuadraticMesh,
    viscosity: &[f64],
) -> StokesPreconditionerMatrices {
    let nf = space.num_free_nodes;
    let np = space.pressure.num_dofs();
    let mut lap_rows = vec![Vec::new(); nf];
    let mut mass_rows = vec![Vec::new(); np];
    for c in 0..mesh.num_cells() {
        let vd = space.velocity.cell(c);
        for &a in vd {
            let ba = space.velocity_block[a as usize];
            if ba == FIXED {
                continue;
            }
            lap_rows[ba as usize].extend(
                vd.iter()
                    .map(|&b| space.velocity_block[b as usize])
                    .filter(|&bb| bb != FIXED),
            );
        }
        let pd = space.pressure.cell(c);
        for &p in pd {
            mass_rows[p as usize].extend_from_slice(pd);
        }
    }
    let mut laplacian = CsrMatrix::zeros(Arc::new(SparsityPattern::from_rows(nf, lap_rows)));
    let mut pressure_mass = CsrMatrix::zeros(Arc::new(SparsityPattern::from_rows(np, mass_rows)));
    let affine = Tabulation::new(Quadrature::tetrahedron(2));
    let curved = Tabulation::new(Quadrature::tetrahedron(5));
    let pinned = space
        .pinned_unknown()
        .map(|u| u - space.num_velocity_unknowns());
    {
        let lap = SharedTarget::new(Some(&mut laplacian), None);
        let mass = SharedTarget::new(Some(&mut pressure_mass), None);
        let kernel = |c: usize, (k, m): &mut (ElementBlock<P2_NODES, 0>, ElementBlock<4, 0>)| {
            let x = mesh.cell_geometry(c);
            let tab = if mesh.is_affine(c) { &affine } else { &curved };
            let mu = viscosity[c];
            k.dofs.copy_from_slice(space.velocity.cell(c));
            m.dofs.copy_from_slice(space.pressure.cell(c));
            let mut grads = [[0.0; 3]; P2_NODES];
            for q in 0..tab.len() {
                let map = MapAtPoint::new(&x, &tab.p2_grad[q]);
                let w = tab.rule.weights[q] * map.det_j;
                for (g, rg) in grads.iter_mut().zip(&tab.p2_grad[q]) {
                    *g = map.gradient(*rg);
                }
                for i in 0..P2_NODES {
                    for j in 0..P2_NODES {
                        k.matrix[i][j] += w
                            * mu
                            * (grads[i][0] * grads[j][0]
                                + grads[i][1] * grads[j][1]
                                + grads[i][2] * grads[j][2]);
                    }
                }
                let psi = &tab.p1[q];
                for i in 0..4 {
                    for j in 0..4 {
                        m.matrix[i][j] += w * psi[i] * psi[j] / mu;
                    }
                }
            }
        };
        // The sink leaves out the prescribed velocity nodes and the pinned pressure.
        let sink = |_c: usize, (k, m): &(ElementBlock<P2_NODES, 0>, ElementBlock<4, 0>)| {
            for i in 0..P2_NODES {
                let bi = space.velocity_block[k.dofs[i] as usize];
                if bi == FIXED {
                    continue;
                }
                for j in 0..P2_NODES {
                    let bj = space.velocity_block[k.dofs[j] as usize];
                    if bj != FIXED {
                        lap.add_matrix(bi as usize, bj, k.matrix[i][j]);
                    }
                }
            }
            let pd = &m.dofs;
            for i in 0..4 {
                if Some(pd[i] as usize) == pinned {
                    continue;
                }
                for j in 0..4 {
                    if Some(pd[j] as usize) != pinned {
                        mass.add_matrix(pd[i] as usize, pd[j], m.matrix[i][j]);
                    }
                }
            }
        };
        assemble(&space.colouring, Default::default, kernel, sink);
        if let Some(p) = pinned {
            mass.add_matrix(p, p as u32, 1.0);
        }
    }
    StokesPreconditionerMatrices {
        laplacian,
        pressure_mass,
    }
}
