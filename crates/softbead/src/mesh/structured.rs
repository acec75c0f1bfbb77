//! Structured box meshes for tests and benchmarks.
//!
//! The box is cut into `nx × ny × nz` hexahedra and each hexahedron into the six
//! Kuhn tetrahedra that share its main diagonal from the lower to the upper corner.
//! Every hexahedron face is then split along the same diagonal direction, so the
//! triangulations of opposite periodic faces are identical, as periodicity requires.

use super::{BoxDomain, Point, Subdomain, TetMesh};

/// Permutations of the axes; each gives one Kuhn tetrahedron.
const AXIS_ORDERS: [[usize; 3]; 6] = [
    [0, 1, 2],
    [0, 2, 1],
    [1, 0, 2],
    [1, 2, 0],
    [2, 0, 1],
    [2, 1, 0],
];

/// A structured tetrahedral mesh of `domain` with `counts = [nx, ny, nz]` hexahedra;
/// cells whose centroid satisfies `in_particle` are tagged [`Subdomain::Particle`].
pub fn box_mesh(
    domain: BoxDomain,
    counts: [usize; 3],
    in_particle: impl Fn(Point) -> bool,
) -> TetMesh {
    let [nx, ny, nz] = counts;
    assert!(
        nx >= 1 && ny >= 1 && nz >= 1,
        "box_mesh needs at least one cell per direction"
    );
    let lo = domain.min();
    let hi = domain.max();
    let coord = |i: usize, n: usize, axis: usize| {
        if i == n {
            hi[axis]
        } else {
            lo[axis] + (hi[axis] - lo[axis]) * (i as f64) / (n as f64)
        }
    };
    let index = |i: usize, j: usize, k: usize| (i + (nx + 1) * (j + (ny + 1) * k)) as u32;
    let mut vertices = Vec::with_capacity((nx + 1) * (ny + 1) * (nz + 1));
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                vertices.push([coord(i, nx, 0), coord(j, ny, 1), coord(k, nz, 2)]);
            }
        }
    }
    let mut cells = Vec::with_capacity(6 * nx * ny * nz);
    let mut tags = Vec::with_capacity(6 * nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                for order in AXIS_ORDERS {
                    let mut ijk = [i, j, k];
                    let mut cell = [index(i, j, k), 0, 0, 0];
                    for (step, axis) in order.iter().enumerate() {
                        ijk[*axis] += 1;
                        cell[step + 1] = index(ijk[0], ijk[1], ijk[2]);
                    }
                    let centroid = centroid(cell.map(|v| vertices[v as usize]));
                    tags.push(if in_particle(centroid) {
                        Subdomain::Particle
                    } else {
                        Subdomain::Matrix
                    });
                    cells.push(cell);
                }
            }
        }
    }
    TetMesh::new(domain, vertices, cells, tags)
}

fn centroid(p: [Point; 4]) -> Point {
    let mut c = [0.0; 3];
    for q in p {
        for a in 0..3 {
            c[a] += 0.25 * q[a];
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::signed_volume;

    #[test]
    fn volumes_add_up_and_cells_are_positive() {
        let d = BoxDomain::new(8.0, 4.0, 6.0);
        let m = box_mesh(d, [4, 3, 5], |_| false);
        assert_eq!(m.num_cells(), 6 * 60);
        let mut total = 0.0;
        for c in 0..m.num_cells() {
            let p = m.cell_points(c);
            let v = signed_volume(p[0], p[1], p[2], p[3]);
            assert!(v > 0.0);
            total += v;
        }
        assert!((total - d.volume()).abs() < 1e-12 * d.volume());
    }

    #[test]
    fn tags_every_boundary_face() {
        let d = BoxDomain::new(2.0, 2.0, 2.0);
        let m = box_mesh(d, [2, 2, 2], |p| {
            p[0] * p[0] + p[1] * p[1] + p[2] * p[2] < 0.5
        });
        let faces = m.tagged_faces();
        let count = |t| faces.iter().filter(|f| f.tag == t).count();
        use crate::mesh::FaceTag::*;
        for t in [LowerWall, UpperWall, XMin, XMax, ZMin, ZMax] {
            assert_eq!(count(t), 8, "{t:?}");
        }
        assert!(count(Interface) > 0);
    }
}
