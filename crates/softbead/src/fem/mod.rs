//! Finite elements on tetrahedra: quadrature, P1/P2 bases, isoparametric geometry,
//! dofmaps with periodic identification, and the assembled operators.
