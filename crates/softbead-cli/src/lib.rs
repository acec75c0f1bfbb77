//! The parts of the `softbead` program that its tests (and other programs)
//! use as a library: the config layer (`[domain]`, `[particle]`, … with their
//! key reference, the `--set` overrides and the messages of bad input).

pub mod config;
