//! Mesh quality measures (dihedral angles, radius ratio) and the acceptance threshold.
