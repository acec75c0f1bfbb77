//! The mesher interface: a box and a closed particle surface in, a conforming,
//! tagged, periodic tetrahedral mesh out.
//!
//! Contract of every [`Mesher`]:
//! - every particle triangle is a face of the volume mesh, shared by one
//!   [`Subdomain::Particle`] cell and one [`Subdomain::Matrix`] cell, and no other face
//!   separates the subdomains (the surface is kept exactly as given, never remeshed);
//! - the particle surface's points are the mesh's first vertices, in the same order
//!   and with bit-identical coordinates (vertex `i` of the mesh is
//!   `particle.points[i]`), so surface fields carry over without search;
//! - opposite periodic faces carry identical triangulations ([`PeriodicMap::new`]
//!   succeeds) and boundary vertices lie exactly on the box planes;
//! - the cells fill the box: their volumes add up to `Lx·H·Lz`, and the particle
//!   cells' to the volume enclosed by the surface (both to 1e-10 relative).
//!
//! [`verify_mesh`] checks all of this; meshers call it before returning.
//! Mesh quality is not part of the contract: callers decide with
//! [`super::quality::check_quality`]. Since the surface is kept, the cells touching
//! it can only be as good as its triangles allow: a surface triangulation that is
//! far from Delaunay (a sphere's triangulation stretched into an elongated body)
//! yields flat cells with four surface vertices;
//! [`SurfaceMesh::flip_to_delaunay`] repairs that before meshing.

pub use super::error::MeshError;
use super::periodic::PeriodicMap;
use super::surface::SurfaceMesh;
use super::{signed_volume, BoxDomain, FaceTag, Point, Subdomain, TetMesh, TET_FACES};
use std::collections::HashMap;

/// Generates a particle-conforming tetrahedral mesh of the box.
pub trait Mesher {
    /// Meshes `domain` around (and inside) the closed, outward-oriented surface
    /// `particle`, with element sizes `sizes`, honouring the contract in the
    /// [module docs](self).
    fn mesh(
        &self,
        domain: &BoxDomain,
        particle: &SurfaceMesh,
        sizes: &MeshSizes,
    ) -> Result<TetMesh, MeshError>;

    /// As [`Mesher::mesh`], with `inside` (points strictly inside the particle)
    /// to be made mesh vertices: where the particle is thinner than the mesh size
    /// (the tips of a strongly deformed one) the mesher may otherwise fill it with
    /// cells spanning four surface vertices. A mesher that cannot embed points
    /// meshes without them (the default).
    fn mesh_with_points(
        &self,
        domain: &BoxDomain,
        particle: &SurfaceMesh,
        sizes: &MeshSizes,
        inside: &[Point],
    ) -> Result<TetMesh, MeshError> {
        let _ = inside;
        self.mesh(domain, particle, sizes)
    }
}

/// Target element sizes (edge lengths), in particle radii like every length.
///
/// The gmsh mesher produces volume edges within about 10 % of these targets; its
/// wall and periodic-face triangles come out somewhat finer (≈ 0.75×).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSizes {
    /// Edge length on the particle surface and throughout the particle's interior.
    /// Default 0.15; the particle's own triangles should have about this size.
    pub at_particle: f64,
    /// Edge length far from the particle (walls and periodic faces away from it).
    /// Default 0.6; at least `at_particle`.
    pub far: f64,
    /// Distance from the particle surface over which the size grows linearly from
    /// `at_particle` to `far`. Default 2.0; positive.
    pub grading_distance: f64,
}

impl Default for MeshSizes {
    fn default() -> Self {
        MeshSizes {
            at_particle: 0.15,
            far: 0.6,
            grading_distance: 2.0,
        }
    }
}

impl MeshSizes {
    /// Checks that all sizes are positive and finite and `at_particle ≤ far`.
    pub fn validate(&self) -> Result<(), MeshError> {
        let positive = |name, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(MeshError::InvalidParameter {
                    name,
                    value,
                    expected: "a positive finite length",
                })
            }
        };
        positive("at_particle", self.at_particle)?;
        positive("far", self.far)?;
        positive("grading_distance", self.grading_distance)?;
        if self.far < self.at_particle {
            return Err(MeshError::InvalidParameter {
                name: "far",
                value: self.far,
                expected: "at least at_particle",
            });
        }
        Ok(())
    }
}

/// The smallest allowed gap between the particle and any box face, as a fraction of
/// [`MeshSizes::at_particle`]. Narrower gaps would force cells much flatter than the
/// surface triangles above them.
pub const MIN_GAP_FRACTION: f64 = 0.25;

/// Checks that the sizes and the box are valid and that `particle` is a closed,
/// outward surface lying inside `domain` with at least
/// `MIN_GAP_FRACTION · at_particle` clearance from every box face. Self-intersection
/// is not checked here (gmsh reports it).
pub fn check_particle_in_box(
    domain: &BoxDomain,
    particle: &SurfaceMesh,
    sizes: &MeshSizes,
) -> Result<(), MeshError> {
    sizes.validate()?;
    for (name, value) in [
        ("domain.length_x", domain.length_x),
        ("domain.height", domain.height),
        ("domain.length_z", domain.length_z),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return Err(MeshError::InvalidParameter {
                name,
                value,
                expected: "a positive finite length",
            });
        }
    }
    for value in domain.centre_xz {
        if !value.is_finite() {
            return Err(MeshError::InvalidParameter {
                name: "domain.centre_xz",
                value,
                expected: "finite coordinates",
            });
        }
    }
    particle.check_closed_outward()?;
    let (lo, hi) = (domain.min(), domain.max());
    let required = MIN_GAP_FRACTION * sizes.at_particle;
    let faces = [
        [FaceTag::XMin, FaceTag::XMax],
        [FaceTag::LowerWall, FaceTag::UpperWall],
        [FaceTag::ZMin, FaceTag::ZMax],
    ];
    // (gap, vertex) of the closest point to each face.
    let mut closest = [[(f64::INFINITY, 0usize); 2]; 3];
    for (vertex, p) in particle.points.iter().enumerate() {
        for axis in 0..3 {
            if !(p[axis] > lo[axis] && p[axis] < hi[axis]) {
                return Err(MeshError::ParticleOutsideBox {
                    vertex,
                    point: *p,
                    min: lo,
                    max: hi,
                });
            }
            let gaps = [p[axis] - lo[axis], hi[axis] - p[axis]];
            for (side, gap) in gaps.into_iter().enumerate() {
                if gap < closest[axis][side].0 {
                    closest[axis][side] = (gap, vertex);
                }
            }
        }
    }
    for (closest_pair, face_pair) in closest.iter().zip(faces) {
        for (&(gap, vertex), face) in closest_pair.iter().zip(face_pair) {
            if gap < required {
                return Err(MeshError::ParticleTooClose {
                    face,
                    vertex,
                    gap,
                    required,
                });
            }
        }
    }
    Ok(())
}

/// Checks the [`Mesher`] contract (module docs) for `mesh` generated around
/// `particle`, and returns the periodic map.
pub fn verify_mesh(mesh: &TetMesh, particle: &SurfaceMesh) -> Result<PeriodicMap, MeshError> {
    let invalid = |reason: String| MeshError::InvalidMesh { reason };
    let nv = mesh.num_vertices();
    if mesh.cell_subdomain.len() != mesh.num_cells() {
        return Err(invalid("cell and subdomain counts differ".into()));
    }
    if particle.num_points() > nv {
        return Err(invalid("fewer mesh vertices than particle points".into()));
    }
    for (i, (p, q)) in particle.points.iter().zip(&mesh.vertices).enumerate() {
        if p != q {
            return Err(invalid(format!(
                "mesh vertex {i} at {q:?} is not particle point {i} at {p:?}"
            )));
        }
    }
    // Volumes.
    let mut total = 0.0;
    let mut inside = 0.0;
    for (c, cell) in mesh.cells.iter().enumerate() {
        if cell.iter().any(|&v| v as usize >= nv) {
            return Err(invalid(format!(
                "cell {c} {cell:?} refers to a missing vertex"
            )));
        }
        let p = mesh.cell_points(c);
        let v = signed_volume(p[0], p[1], p[2], p[3]);
        if v.is_nan() || v <= 0.0 {
            return Err(invalid(format!("cell {c} {cell:?} has volume {v:e}")));
        }
        total += v;
        if mesh.cell_subdomain[c] == Subdomain::Particle {
            inside += v;
        }
    }
    let relative = |a: f64, b: f64| (a - b).abs() / b.abs();
    let box_volume = mesh.domain.volume();
    if relative(total, box_volume) > 1e-10 {
        return Err(invalid(format!(
            "cell volumes add up to {total}, the box has {box_volume}"
        )));
    }
    let enclosed = particle.volume();
    if relative(inside, enclosed) > 1e-10 {
        return Err(invalid(format!(
            "particle cells' volume is {inside}, the surface encloses {enclosed}"
        )));
    }
    // Faces: interior faces shared by two cells; boundary faces on the box planes;
    // interface faces exactly the particle triangles, oriented out of the particle.
    let mut open: HashMap<[u32; 3], (u32, u8)> = HashMap::with_capacity(2 * mesh.num_cells());
    let mut interface: HashMap<[u32; 3], [u32; 3]> = HashMap::new();
    for (c, cell) in mesh.cells.iter().enumerate() {
        for (l, f) in TET_FACES.iter().enumerate() {
            let face = [cell[f[0]], cell[f[1]], cell[f[2]]];
            let mut key = face;
            key.sort_unstable();
            match open.remove(&key) {
                None => {
                    open.insert(key, (c as u32, l as u8));
                }
                Some((other, lo)) => {
                    let other_sub = mesh.cell_subdomain[other as usize];
                    if other_sub != mesh.cell_subdomain[c] {
                        let oriented = if mesh.cell_subdomain[c] == Subdomain::Particle {
                            face
                        } else {
                            let oc = mesh.cells[other as usize];
                            let of = TET_FACES[lo as usize];
                            [oc[of[0]], oc[of[1]], oc[of[2]]]
                        };
                        interface.insert(key, oriented);
                    }
                }
            }
        }
    }
    for (key, (c, _)) in &open {
        let pts = key.map(|v| mesh.vertices[v as usize]);
        if mesh.domain.classify_face(pts).is_none() {
            return Err(invalid(format!(
                "face {key:?} of cell {c} is on no other cell and off the box: the mesh has a hole"
            )));
        }
    }
    for (triangle, t) in particle.triangles.iter().enumerate() {
        let mut key = *t;
        key.sort_unstable();
        let Some(face) = interface.get(&key) else {
            return Err(MeshError::NotConforming {
                triangle,
                vertices: *t,
                reason: "not a face between a particle and a matrix cell",
            });
        };
        let same_orientation =
            (0..3).any(|r| [face[r], face[(r + 1) % 3], face[(r + 2) % 3]] == *t);
        if !same_orientation {
            return Err(MeshError::NotConforming {
                triangle,
                vertices: *t,
                reason: "the particle cell is on its outer side",
            });
        }
    }
    if interface.len() != particle.num_triangles() {
        let extra = interface.keys().find(|k| {
            !particle.triangles.iter().any(|t| {
                let mut s = *t;
                s.sort_unstable();
                s == **k
            })
        });
        return Err(MeshError::NotConforming {
            triangle: particle.num_triangles(),
            vertices: extra.copied().unwrap_or_default(),
            reason: "this face separates the subdomains but is not a particle triangle",
        });
    }
    Ok(PeriodicMap::new(mesh)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::structured::box_mesh;

    #[test]
    fn sizes_are_validated() {
        MeshSizes::default().validate().unwrap();
        let bad = MeshSizes {
            far: 0.1,
            ..MeshSizes::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(MeshError::InvalidParameter { name: "far", .. })
        ));
        let bad = MeshSizes {
            grading_distance: f64::NAN,
            ..MeshSizes::default()
        };
        assert!(bad.validate().is_err());
    }

    #[test]
    fn particle_placement_is_checked() {
        let domain = BoxDomain::new(8.0, 4.0, 8.0);
        let sizes = MeshSizes::default();
        let mut s = SurfaceMesh::sphere([0.0; 3], 1.0, 0.3).unwrap();
        check_particle_in_box(&domain, &s, &sizes).unwrap();
        s.translate([0.0, 0.99, 0.0]);
        match check_particle_in_box(&domain, &s, &sizes) {
            Err(MeshError::ParticleTooClose {
                face: FaceTag::UpperWall,
                gap,
                ..
            }) => {
                assert!((gap - 0.01).abs() < 1e-12)
            }
            other => panic!("{other:?}"),
        }
        s.translate([0.0, 0.2, 0.0]);
        assert!(matches!(
            check_particle_in_box(&domain, &s, &sizes),
            Err(MeshError::ParticleOutsideBox { .. })
        ));
        s.translate([-2.99, -1.19, 0.0]);
        assert!(matches!(
            check_particle_in_box(&domain, &s, &sizes),
            Err(MeshError::ParticleTooClose {
                face: FaceTag::XMin,
                ..
            })
        ));
    }

    /// A cube particle [-1, 1]³ in a structured mesh of [-2, 2]³, renumbered so the
    /// surface points come first, and its surface.
    fn cube_in_box() -> (TetMesh, SurfaceMesh) {
        let domain = BoxDomain::new(4.0, 4.0, 4.0);
        let m = box_mesh(domain, [4, 4, 4], |p| p.iter().all(|x| x.abs() < 1.0));
        let faces: Vec<[u32; 3]> = m
            .tagged_faces()
            .into_iter()
            .filter(|f| f.tag == FaceTag::Interface)
            .map(|f| f.vertices)
            .collect();
        let nv = m.num_vertices();
        let mut order = vec![u32::MAX; nv];
        let mut next = 0;
        for &v in faces.iter().flatten() {
            if order[v as usize] == u32::MAX {
                order[v as usize] = next;
                next += 1;
            }
        }
        let num_surface = next as usize;
        for o in order.iter_mut().filter(|o| **o == u32::MAX) {
            *o = next;
            next += 1;
        }
        let mut vertices = vec![[0.0; 3]; nv];
        for (v, &o) in order.iter().enumerate() {
            vertices[o as usize] = m.vertices[v];
        }
        let cells = m
            .cells
            .iter()
            .map(|c| c.map(|v| order[v as usize]))
            .collect();
        let mesh = TetMesh::new(domain, vertices.clone(), cells, m.cell_subdomain.clone());
        let triangles = faces.iter().map(|f| f.map(|v| order[v as usize])).collect();
        (
            mesh,
            SurfaceMesh {
                points: vertices[..num_surface].to_vec(),
                triangles,
            },
        )
    }

    #[test]
    fn verify_accepts_a_conforming_mesh_and_catches_wrong_tags() {
        let (mut mesh, surface) = cube_in_box();
        surface.check_closed_outward().unwrap();
        assert_eq!(surface.num_triangles(), 6 * 4 * 2);
        assert!((surface.volume() - 8.0).abs() < 1e-12);
        verify_mesh(&mesh, &surface).unwrap();
        let c = mesh
            .cell_subdomain
            .iter()
            .position(|s| *s == Subdomain::Particle)
            .unwrap();
        mesh.cell_subdomain[c] = Subdomain::Matrix;
        assert!(matches!(
            verify_mesh(&mesh, &surface),
            Err(MeshError::InvalidMesh { .. })
        ));
    }

    #[test]
    fn verify_rejects_a_mesh_that_ignores_the_surface() {
        let domain = BoxDomain::new(4.0, 4.0, 4.0);
        let m = box_mesh(domain, [4, 4, 4], |p| p.iter().all(|x| x.abs() < 1.0));
        let s = SurfaceMesh::sphere([0.0; 3], 1.0, 0.5).unwrap();
        assert!(matches!(
            verify_mesh(&m, &s),
            Err(MeshError::InvalidMesh { .. })
        ));
    }
}
