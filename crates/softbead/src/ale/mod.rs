//! Arbitrary Lagrangian–Eulerian machinery: mesh motion, remeshing, field transfer.

pub(crate) mod jacobian;
pub mod motion;
pub mod remesh;
pub mod surface_remesh;
pub mod symmetric_surface;
pub mod transfer;
pub mod untangle;

/// Whether `SOFTBEAD_TRACE_REMESH` is set: then every remesh prints why it was
/// needed, and every refused fresh mesh its worst cells, through the `log`
/// facade at level `info` (the `softbead` program prints them on standard
/// error; a diagnostic for people working on the remesher, not part of any
/// output contract).
pub(crate) fn trace_remesh() -> bool {
    static TRACE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *TRACE.get_or_init(|| std::env::var_os("SOFTBEAD_TRACE_REMESH").is_some())
}
