//! The unstructured, particle-conforming mesher: gmsh run as a program.
