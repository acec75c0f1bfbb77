//! Constitutive models: the neo-Hookean particle (an upper-convected Maxwell
//! fluid with infinite relaxation time) and, later, the viscoelastic liquids.

pub mod particle;
pub mod tensor;
