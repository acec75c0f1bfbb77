//! Reference problems that are timed against other codes (the contracts of
//! `softbead bench`): the same set-up, mesh and tolerance as the peers' scripts.

pub mod stokes;
