//! Smoothed-aggregation algebraic multigrid for symmetric positive definite matrices.
