//! VTU (VTK unstructured grid, XML) and PVD writers for quadratic tetrahedra.
