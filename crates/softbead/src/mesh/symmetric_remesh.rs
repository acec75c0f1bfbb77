//! A point-symmetric mesh of the box around a given point-symmetric particle
//! surface: the mesher of a remesh that keeps the symmetry of a mid-plane particle.
//!
//! The surface must be mapped onto itself by the inversion `P` about the box
//! centre `c` and be cut by the plane `x = c_x` along a closed loop of its edges
//! ([`crate::ale::symmetric_surface`] makes it so). As in [`super::symmetric`],
//! gmsh's built-in kernel meshes the half `x ≥ c_x` and the other half is its
//! image. The half surface is handed over triangle by triangle: a plane surface
//! each, its three lines and itself transfinite with one segment per line, so
//! gmsh keeps every triangle as it is. The cut `x = c_x` is split into halves that
//! the rotation by π about the x axis maps onto each other: the disc inside the
//! cut loop by the two lines from the centre to the loop's vertex `p` farthest
//! along +z and to its image `P p`, the rest of the plane by the lines from `p`
//! to `(c_x, 0, c_z + Lz/2)` and from `P p` to `(c_x, 0, c_z − Lz/2)`.
//!
//! The size field is that of [`super::symmetric`]: `at_particle` at the surface,
//! growing linearly to `far` over `grading_distance`, and from 0.6 `at_particle`
//! at the surface to `at_particle` one `at_particle` deep inside; on the plane
//! `x = c_x`, meshed in 2D, divided by the size factor. The distance to the
//! particle (and to its periodic images within the grading distance) is that to
//! its moment ellipsoid along the ray from the centre ([`moment_ellipsoid`]).

use super::gmsh::{periodic_images, Gmsh, WorkDir, SIZE_FACTOR};
use super::inversion::{match_points, Inversion};
use super::mesher::{check_particle_in_box, verify_mesh, MeshError, MeshSizes, Mesher};
use super::surface::SurfaceMesh;
use super::symmetric::{
    assemble_symmetric, closed_form_size_field, half_box_curves, half_box_points,
    half_box_surfaces, write_volumes, GeoScript,
};
use super::{BoxDomain, Point, TetMesh};
use std::collections::{HashMap, HashSet};
use std::fmt::Write as _;

/// [`Gmsh`] meshing point-symmetrically around a point-symmetric particle
/// surface (module docs); fails with [`MeshError::NotPointSymmetric`] on any
/// other surface. Always gmsh's classic Delaunay.
pub struct PointSymmetric<'a>(pub &'a Gmsh);

impl Mesher for PointSymmetric<'_> {
    fn mesh(
        &self,
        domain: &BoxDomain,
        particle: &SurfaceMesh,
        sizes: &MeshSizes,
    ) -> Result<TetMesh, MeshError> {
        self.mesh_with_points(domain, particle, sizes, &[])
    }

    fn mesh_with_points(
        &self,
        domain: &BoxDomain,
        particle: &SurfaceMesh,
        sizes: &MeshSizes,
        inside: &[Point],
    ) -> Result<TetMesh, MeshError> {
        check_particle_in_box(domain, particle, sizes)?;
        let inversion = Inversion::of_box(domain);
        let images = periodic_images(domain, particle, sizes);
        let script = half_script(domain, particle, sizes, inside, &inversion, &images)
            .map_err(MeshError::NotPointSymmetric)?;
        let script = format!("{script}Mesh.RandomSeed = {};\n", self.0.random_seed);
        let dir = WorkDir::new(self.0.keep_files.as_deref())?;
        let (msh, output_path) = self.0.run_script(dir.path(), &script)?;
        drop(dir);
        let unreadable = |reason: String| MeshError::OutputUnreadable {
            path: output_path.clone(),
            line: 0,
            reason,
        };
        let (whole, found) = assemble_symmetric(domain, &msh).map_err(unreadable)?;
        let mesh = surface_points_first(whole, &found, particle).map_err(unreadable)?;
        verify_mesh(&mesh, particle)?;
        Ok(mesh)
    }
}

/// `mesh` (whose first vertices are the surface points `found`) renumbered so
/// that its first vertices are `particle`'s points, in their order and with their
/// coordinates bit for bit.
fn surface_points_first(
    mesh: TetMesh,
    found: &SurfaceMesh,
    particle: &SurfaceMesh,
) -> Result<TetMesh, String> {
    let n = particle.num_points();
    if found.num_points() != n {
        return Err(format!(
            "the mesh has {} surface points, the particle {n}",
            found.num_points()
        ));
    }
    let scale = mesh.domain.length_x.max(mesh.domain.length_z).max(1.0);
    let given = match_points(&found.points, &particle.points, 1e-9 * scale)
        .map_err(|p| format!("the mesh's surface point at {p:?} is no particle point"))?;
    let mut order = vec![u32::MAX; mesh.num_vertices()];
    for (j, &i) in given.iter().enumerate() {
        order[j] = i;
    }
    if given.iter().collect::<HashSet<_>>().len() != n {
        return Err("two surface points of the mesh match one particle point".into());
    }
    let mut vertices = vec![[0.0; 3]; mesh.num_vertices()];
    vertices[..n].copy_from_slice(&particle.points);
    for v in n..mesh.num_vertices() {
        order[v] = v as u32;
        vertices[v] = mesh.vertices[v];
    }
    let cells = mesh
        .cells
        .iter()
        .map(|c| c.map(|v| order[v as usize]))
        .collect();
    Ok(TetMesh::new(
        mesh.domain,
        vertices,
        cells,
        mesh.cell_subdomain,
    ))
}

/// The triangles of one half of a surface, and its cut loop (`next[a] = b` for
/// each cut edge `a → b`, in the triangles' orientation).
pub(crate) type HalfAndCut = (Vec<[u32; 3]>, HashMap<u32, u32>);

/// The half of `particle` on the side `x ≥ cx` and its cut loop, after checking
/// that no triangle crosses or lies in the plane `x = cx`, that the half's
/// boundary lies in it, and that the cut is one closed loop through every point of
/// the half on the plane.
pub(crate) fn half_and_cut(particle: &SurfaceMesh, cx: f64) -> Result<HalfAndCut, String> {
    let side = |v: u32| particle.points[v as usize][0] - cx;
    let mut half = Vec::new();
    for t in &particle.triangles {
        let (lo, hi) = t
            .iter()
            .map(|&v| side(v))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), d| {
                (lo.min(d), hi.max(d))
            });
        if lo < 0.0 && hi > 0.0 {
            return Err(format!("triangle {t:?} crosses the cut"));
        }
        if lo == 0.0 && hi == 0.0 {
            return Err(format!("triangle {t:?} lies in the cut plane"));
        }
        if hi > 0.0 {
            half.push(*t);
        }
    }
    let directed: HashSet<(u32, u32)> = half
        .iter()
        .flat_map(|t| (0..3).map(move |i| (t[i], t[(i + 1) % 3])))
        .collect();
    let mut next = HashMap::new();
    for &(a, b) in &directed {
        if directed.contains(&(b, a)) {
            continue;
        }
        if side(a) != 0.0 || side(b) != 0.0 {
            return Err(format!(
                "the half's boundary edge ({a}, {b}) is off the cut"
            ));
        }
        if next.insert(a, b).is_some() {
            return Err(format!("the cut passes twice through point {a}"));
        }
    }
    if let Some(v) = half
        .iter()
        .flatten()
        .find(|&&v| side(v) == 0.0 && !next.contains_key(&v))
    {
        return Err(format!("point {v} touches the cut plane off the cut"));
    }
    let Some(&start) = next.keys().min() else {
        return Err("the surface is not cut by the plane x = c_x along its edges".into());
    };
    if walk(&next, start, start)?.len() != next.len() + 1 {
        return Err("the cut is not one closed loop".into());
    }
    Ok((half, next))
}

/// The cut loop from `from` to `to` following `next`, both included (once round
/// the loop if `to` is `from`).
fn walk(next: &HashMap<u32, u32>, from: u32, to: u32) -> Result<Vec<u32>, String> {
    let mut path = vec![from];
    let mut v = from;
    while v != to || path.len() == 1 {
        v = *next
            .get(&v)
            .ok_or_else(|| format!("the cut is open at point {v}"))?;
        path.push(v);
        if path.len() > next.len() + 1 {
            return Err("the cut is not one closed loop".into());
        }
    }
    Ok(path)
}

/// The gmsh script of the half box around the half of `particle` (module docs),
/// coordinates relative to the centre.
fn half_script(
    domain: &BoxDomain,
    particle: &SurfaceMesh,
    sizes: &MeshSizes,
    inside: &[Point],
    inversion: &Inversion,
    images: &[Point],
) -> Result<String, String> {
    let c = inversion.centre;
    let relative = |p: Point| -> Point { std::array::from_fn(|k| p[k] - c[k]) };
    let (half, next) = half_and_cut(particle, c[0])?;
    // The loop's vertex farthest along +z, and its image on the loop.
    let cut: Vec<u32> = next.keys().copied().collect();
    let p = *cut
        .iter()
        .max_by(|&&a, &&b| {
            let (za, zb) = (
                particle.points[a as usize][2],
                particle.points[b as usize][2],
            );
            za.total_cmp(&zb).then(b.cmp(&a))
        })
        .expect("a cut point");
    let cut_points: Vec<Point> = cut.iter().map(|&v| particle.points[v as usize]).collect();
    let tolerance = 1e-9 * domain.length_x.max(domain.length_z).max(1.0);
    let image_of_p = inversion.apply(particle.points[p as usize]);
    let q = cut[match_points(&[image_of_p], &cut_points, tolerance)
        .map_err(|_| "the cut loop is not symmetric".to_string())?[0] as usize];
    let (p_to_q, q_to_p) = (walk(&next, p, q)?, walk(&next, q, p)?);
    // `up` runs from P p to p through y > 0, `down` from p to P p through y < 0.
    let mean_y = |path: &[u32]| {
        let inner = &path[1..path.len() - 1];
        inner
            .iter()
            .map(|&v| particle.points[v as usize][1])
            .sum::<f64>()
            / inner.len().max(1) as f64
    };
    let (up, down): (Vec<u32>, Vec<u32>) = if mean_y(&q_to_p) > 0.0 {
        (q_to_p, p_to_q)
    } else {
        (
            p_to_q.iter().rev().copied().collect(),
            q_to_p.iter().rev().copied().collect(),
        )
    };
    let name = |v: u32| format!("s{v}");
    let mut g = GeoScript::new();
    let _ = writeln!(
        g.text,
        "// softbead: half of a point-symmetric mesh around a deformed particle"
    );
    g.point("O", [0.0; 3]);
    half_box_points(&mut g, domain);
    let used: Vec<u32> = {
        let mut u: Vec<u32> = half.iter().flatten().copied().collect();
        u.sort_unstable();
        u.dedup();
        u
    };
    for &v in &used {
        g.point(&name(v), relative(particle.points[v as usize]));
    }
    half_box_curves(&mut g);
    let mut lines = Vec::new();
    for t in &half {
        for i in 0..3 {
            let (a, b) = (name(t[i]), name(t[(i + 1) % 3]));
            if !g.has_curve(&a, &b) {
                lines.push(g.curve(&a, &b, false));
            }
        }
    }
    let (sp, sq) = (name(p), name(q));
    g.curve(&sp, "O", false);
    g.curve("O", &sq, false);
    g.curve("a0m", &sq, false);
    g.curve(&sp, "a0p", false);
    let triangles: Vec<usize> = half
        .iter()
        .map(|t| {
            let corners = t.map(name);
            g.surface(&[&corners[0], &corners[1], &corners[2]], false)
        })
        .collect();
    let path = |v: &[u32]| v.iter().map(|&w| name(w)).collect::<Vec<String>>();
    let with = |before: &[&str], middle: &[String], after: &[&str]| -> Vec<String> {
        before
            .iter()
            .map(|s| s.to_string())
            .chain(middle.iter().cloned())
            .chain(after.iter().map(|s| s.to_string()))
            .collect()
    };
    let (up, down) = (path(&up), path(&down));
    let loops = [
        with(&[], &up, &["O"]),
        with(&[], &down, &["O"]),
        with(&["a0m"], &up, &["a0p", "aup", "aum"]),
        with(&["a0p"], &down, &["a0m", "alm", "alp"]),
    ];
    let planar: Vec<usize> = loops
        .iter()
        .map(|l| {
            let corners: Vec<&str> = l.iter().map(String::as_str).collect();
            g.surface(&corners, false)
        })
        .collect();
    let outer = half_box_surfaces(&mut g);
    let list = |v: &[usize]| {
        v.iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let w = &mut g.text;
    let line_list: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    let _ = writeln!(w, "Transfinite Curve {{{}}} = 2;", line_list.join(", "));
    let _ = writeln!(w, "Transfinite Surface {{{}}};", list(&triangles));
    write_volumes(
        w,
        &triangles,
        [planar[0], planar[1]],
        [planar[2], planar[3]],
        &outer,
        domain,
    );
    let inner: Vec<Point> = inside
        .iter()
        .map(|&p| relative(p))
        .filter(|r| r[0] > 1e-6)
        .collect();
    for (k, r) in inner.iter().enumerate() {
        let tag = FIRST_INSIDE_POINT + k;
        let _ = writeln!(w, "Point({tag}) = {{{:e}, {:e}, {:e}}};", r[0], r[1], r[2]);
        let _ = writeln!(w, "Point{{{tag}}} In Volume{{2}};");
    }
    size_field(w, moment_ellipsoid(particle, c), sizes, images);
    Ok(g.text)
}

/// Tags of points embedded in the particle, far above the script's own.
const FIRST_INSIDE_POINT: usize = 1_000_000;

/// The quadratic form `Q` of the ellipsoid with the second moments of the volume
/// enclosed by `particle` about `centre` (`Q = (5 M)⁻¹`, `M = ∫ r rᵀ dV / V`:
/// a solid ellipsoid of semi-axes `a_i` has `M = diag(a_i²/5)`), from the
/// tetrahedra of its triangles with the centre.
fn moment_ellipsoid(particle: &SurfaceMesh, centre: Point) -> [[f64; 3]; 3] {
    let mut volume = 0.0;
    let mut m = [[0.0; 3]; 3];
    for t in &particle.triangles {
        let p = t.map(|v| {
            let x = particle.points[v as usize];
            [x[0] - centre[0], x[1] - centre[1], x[2] - centre[2]]
        });
        let v = super::dot(p[0], super::cross(p[1], p[2])) / 6.0;
        volume += v;
        // ∫ r rᵀ over the tetrahedron (0, p0, p1, p2): V/20 (Σ p pᵀ + s sᵀ).
        let s: Point = std::array::from_fn(|k| p[0][k] + p[1][k] + p[2][k]);
        for i in 0..3 {
            for j in 0..3 {
                let sum: f64 = p.iter().map(|q| q[i] * q[j]).sum();
                m[i][j] += v / 20.0 * (sum + s[i] * s[j]);
            }
        }
    }
    let a: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| 5.0 * m[i][j] / volume));
    let det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            // The cofactor of (j, i) over the determinant.
            let (r, c) = ([(j + 1) % 3, (j + 2) % 3], [(i + 1) % 3, (i + 2) % 3]);
            (a[r[0]][c[0]] * a[r[1]][c[1]] - a[r[0]][c[1]] * a[r[1]][c[0]]) / det
        })
    })
}

/// The size field and meshing options (module docs), with the distance to the
/// particle taken along the ray from the centre to its moment ellipsoid `q`
/// ([`moment_ellipsoid`]): `d = |r| (1 − 1/√(rᵀ Q r))`. (gmsh's Distance field to
/// geometric surfaces needs a library Debian's gmsh is built without.)
fn size_field(w: &mut String, q: [[f64; 3]; 3], sizes: &MeshSizes, images: &[Point]) {
    let factor = SIZE_FACTOR;
    let distance = |shift: Point| {
        let (x, y, z) = (
            format!("(x-({:e}))", shift[0]),
            "y".to_string(),
            format!("(z-({:e}))", shift[2]),
        );
        let form = format!(
            "(({:e})*{x}^2+({:e})*{y}^2+({:e})*{z}^2+({:e})*{x}*{y}+({:e})*{x}*{z}+({:e})*{y}*{z})",
            q[0][0],
            q[1][1],
            q[2][2],
            2.0 * q[0][1],
            2.0 * q[0][2],
            2.0 * q[1][2]
        );
        format!("(Sqrt({x}^2+{y}^2+{z}^2)*(1-1/Sqrt({form}+1e-12)))")
    };
    // On the plane x = 0 (meshed in 2D) the field is divided by the size factor.
    let eps = 1e-9;
    let on_plane = format!("(1+{:e}*Max(1-Fabs(x)/{eps:e},0))", 1.0 / factor - 1.0);
    closed_form_size_field(w, sizes, images, &distance, &on_plane, factor);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_moment_ellipsoid_of_a_stretched_sphere_is_its_ellipsoid() {
        let centre = [0.5, 0.0, -1.0];
        let mut s = SurfaceMesh::sphere([0.0; 3], 1.0, 0.1).expect("sphere");
        for p in &mut s.points {
            *p = [centre[0] + 1.5 * p[0], p[1] / 1.5, centre[2] + p[2]];
        }
        let q = moment_ellipsoid(&s, centre);
        // Q = diag(1/a²) for semi-axes (1.5, 1/1.5, 1), to the polyhedron's error.
        let expected = [1.0 / 2.25, 2.25, 1.0];
        for i in 0..3 {
            assert!((q[i][i] / expected[i] - 1.0).abs() < 0.02, "{q:?}");
            for j in (0..3).filter(|&j| j != i) {
                assert!(q[i][j].abs() < 1e-3, "{q:?}");
            }
        }
    }
}
