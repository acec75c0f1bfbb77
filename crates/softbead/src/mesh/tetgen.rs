//! The unstructured, particle-conforming mesher: TetGen run as a program.
