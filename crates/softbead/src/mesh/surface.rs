//! Closed triangulated surfaces: the box boundary with matching periodic faces, and the particle surface.
