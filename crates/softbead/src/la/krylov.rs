//! Preconditioned Krylov methods: CG and MINRES.
