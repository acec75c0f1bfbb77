//! The mesher trait: a box with a closed particle surface in, a tagged conforming tetrahedral mesh out.
