//! Constitutive models: the neo-Hookean particle (an upper-convected Maxwell
//! fluid with infinite relaxation time) and the viscoelastic liquid (Giesekus,
//! Oldroyd-B, UCM) in the log-conformation representation.

pub mod giesekus;
pub mod particle;
