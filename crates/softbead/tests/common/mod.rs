//! Set-up shared by the library's integration tests.

use softbead::mesh::mesher::MeshSizes;

/// The coarse mesh of the migration cases (`cases/migration-*.toml`): h 0.35 at the
/// particle, 1.0 far from it.
pub fn migration_case_mesh() -> MeshSizes {
    MeshSizes {
        at_particle: 0.35,
        far: 1.0,
        grading_distance: 2.0,
    }
}
