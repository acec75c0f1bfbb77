//! Post-processing of the particle: shape metrics (volume, centroid, second moments, D, θ).

pub mod shape;
