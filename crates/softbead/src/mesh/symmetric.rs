//! A particle-conforming mesh that is point-symmetric about the centre of a
//! mid-plane particle.
//!
//! With the particle's centre `c` at the centre of the box, the problem is
//! invariant under the inversion `P: x ↦ 2c − x` (with the periodic
//! identifications): `P` maps the box, the sphere and the two walls onto
//! themselves, and the shear flow `u = (y, 0, 0)` onto itself (`−u(P x) = u(x)`).
//! On a mesh that `P` maps onto itself every assembled operator commutes with `P`
//! (the quadrature rules are symmetric under vertex permutations), so the discrete
//! solution keeps the symmetry to the solver's tolerance, and a particle that
//! starts on the mid-plane stays there: `y_c`, which `P` reverses, is zero by
//! construction, whatever the discretisation error. On an unsymmetric mesh the same
//! run drifts with that error (docs/VALIDATION.md, "Mid-plane drift").
//!
//! **Construction.** gmsh (built-in kernel, whose periodic copies are
//! deterministic) meshes the half `x ≥ c_x` of the box and of the ball. `P` maps two faces of that half into themselves: `x = c_x`
//! (`(y, z) ↦ (−y, −z)` about the centre) and `x = c_x + Lx/2`, which it maps onto
//! the periodic partner of `x = c_x − Lx/2` (again `(y, z) ↦ (−y, −z)`). Each is
//! split along `y = 0`, the dividing line cut at `z = c_z` so that no curve maps
//! onto itself, and the half `y < 0` is declared the image of the half `y > 0`
//! under the rotation by π about the x axis (`Periodic Surface … Affine`), so gmsh
//! copies its triangulation; `z = +Lz/2` is the translate of `z = −Lz/2`. The other
//! half of the box is the image `P` of the meshed one; the two share the nodes of
//! `x = c_x`, whose coordinates are made exactly symmetric. The particle surface is
//! the set of faces between particle and matrix cells; its points come first.
//!
//! The sizes follow [`super::gmsh`]'s formula, with the distance to the sphere in
//! closed form (`d = |x − c| − R`, and its periodic images'): `at_particle` at the
//! surface, growing linearly to `far` over `grading_distance` outside, and from
//! 0.6 `at_particle` at the surface to `at_particle` one `at_particle` deep inside.
//! gmsh's 2D meshes come out at about the size factor times the field while its
//! volume cells overshoot by about the inverse, so on the sphere and on the plane
//! `x = c_x` (surfaces inside the volume) the field is divided by the size factor:
//! their triangles then match the volume's cells and the geodesic sphere of the
//! unsymmetric mesher.

use super::gmsh::{
    periodic_images, read_cells, Gmsh, Msh, WorkDir, INNER_LAYER_SIZE, MATRIX_VOLUME,
    PARTICLE_VOLUME,
};
use super::mesher::{check_particle_in_box, verify_mesh, MeshError, MeshSizes};
use super::surface::SurfaceMesh;
use super::{BoxDomain, FaceTag, Point, TetMesh};
use std::collections::HashMap;
use std::fmt::Write as _;

impl Gmsh {
    /// A mesh of `domain` around the sphere of `radius` at the box's centre, mapped
    /// onto itself by the inversion about that centre (module docs); returns it
    /// with its particle surface, whose points are the mesh's first vertices. Uses
    /// gmsh's classic Delaunay whatever [`Gmsh::volume_algorithm`] says.
    pub fn point_symmetric_sphere(
        &self,
        domain: &BoxDomain,
        radius: f64,
        sizes: &MeshSizes,
    ) -> Result<(TetMesh, SurfaceMesh), MeshError> {
        let centre = [domain.centre_xz[0], 0.0, domain.centre_xz[1]];
        // The same checks as the other mesher's, on the sphere it would get.
        let probe = SurfaceMesh::sphere(centre, radius, sizes.at_particle)?;
        check_particle_in_box(domain, &probe, sizes)?;
        let dir = WorkDir::new(self.keep_files.as_deref())?;
        let images = periodic_images(domain, &probe, sizes);
        let script = symmetric_geo_script(domain, radius, sizes, &images);
        let script = format!("{script}Mesh.RandomSeed = {};\n", self.random_seed);
        let (msh, output_path) = self.run_script(dir.path(), &script)?;
        drop(dir);
        let (mesh, surface) =
            assemble_symmetric(domain, &msh).map_err(|reason| MeshError::OutputUnreadable {
                path: output_path,
                line: 0,
                reason,
            })?;
        verify_mesh(&mesh, &surface)?;
        Ok((mesh, surface))
    }
}

/// A `.geo` script under construction in gmsh's built-in kernel: named points,
/// straight lines and arcs about the centre, surfaces from curve loops.
pub(super) struct GeoScript {
    pub(super) text: String,
    points: HashMap<String, usize>,
    curves: HashMap<(String, String), i64>,
    num_surfaces: usize,
}

impl GeoScript {
    pub(super) fn new() -> Self {
        GeoScript {
            text: String::new(),
            points: HashMap::new(),
            curves: HashMap::new(),
            num_surfaces: 0,
        }
    }

    pub(super) fn point(&mut self, name: &str, p: Point) -> usize {
        let n = self.points.len() + 1;
        self.points.insert(name.to_string(), n);
        let _ = writeln!(
            self.text,
            "Point({n}) = {{{:e}, {:e}, {:e}}};",
            p[0], p[1], p[2]
        );
        n
    }

    /// A straight line, or the arc about the centre point `O` with `arc`.
    pub(super) fn curve(&mut self, a: &str, b: &str, arc: bool) -> i64 {
        let n = self.curves.len() as i64 + 1;
        self.curves.insert((a.to_string(), b.to_string()), n);
        let (pa, pb) = (self.points[a], self.points[b]);
        if arc {
            let o = self.points["O"];
            let _ = writeln!(self.text, "Circle({n}) = {{{pa}, {o}, {pb}}};");
        } else {
            let _ = writeln!(self.text, "Line({n}) = {{{pa}, {pb}}};");
        }
        n
    }

    /// The curve from `a` to `b`, negative if it was defined from `b` to `a`.
    pub(super) fn edge(&self, a: &str, b: &str) -> i64 {
        let (a, b) = (a.to_string(), b.to_string());
        match self.curves.get(&(a.clone(), b.clone())) {
            Some(&n) => n,
            None => -self.curves[&(b, a)],
        }
    }

    /// Whether a curve joins `a` and `b` (either way).
    pub(super) fn has_curve(&self, a: &str, b: &str) -> bool {
        let (a, b) = (a.to_string(), b.to_string());
        self.curves.contains_key(&(a.clone(), b.clone())) || self.curves.contains_key(&(b, a))
    }

    /// The surface bounded by the closed path through `corners` (each step one
    /// curve); on the sphere about `O` if `spherical`, else plane.
    pub(super) fn surface(&mut self, corners: &[&str], spherical: bool) -> usize {
        self.num_surfaces += 1;
        let n = self.num_surfaces;
        let loop_: Vec<String> = (0..corners.len())
            .map(|i| {
                self.edge(corners[i], corners[(i + 1) % corners.len()])
                    .to_string()
            })
            .collect();
        let _ = writeln!(self.text, "Curve Loop({n}) = {{{}}};", loop_.join(", "));
        if spherical {
            let o = self.points["O"];
            let _ = writeln!(self.text, "Surface({n}) = {{{n}}} In Sphere {{{o}}};");
        } else {
            let _ = writeln!(self.text, "Plane Surface({n}) = {{{n}}};");
        }
        n
    }
}

/// The gmsh script of the half `x ≥ 0` (coordinates relative to the box centre),
/// in the built-in kernel: its periodic copies are deterministic, where the
/// OpenCASCADE kernel's depend on memory addresses. Point names: `O` the centre,
/// `Y`/`y` `(0, ±R, 0)`, `Z`/`z` `(0, 0, ±R)`, `X` `(R, 0, 0)`; box points
/// `[ab][lu0][mp]` (x = 0 or Lx/2; the lower wall, the upper wall or y = 0;
/// z = −Lz/2 or +Lz/2) and `b00` `(Lx/2, 0, 0)`.
/// `images` are the periodic shifts of the sphere that grade the mesh too
/// ([`periodic_images`]).
fn symmetric_geo_script(
    domain: &BoxDomain,
    radius: f64,
    sizes: &MeshSizes,
    images: &[Point],
) -> String {
    let r = radius;
    let mut g = GeoScript::new();
    let _ = writeln!(
        g.text,
        "// softbead: half of a point-symmetric particle mesh"
    );
    for (name, p) in [
        ("O", [0.0, 0.0, 0.0]),
        ("Y", [0.0, r, 0.0]),
        ("y", [0.0, -r, 0.0]),
        ("Z", [0.0, 0.0, r]),
        ("z", [0.0, 0.0, -r]),
        ("X", [r, 0.0, 0.0]),
    ] {
        g.point(name, p);
    }
    half_box_points(&mut g, domain);
    // The circle of the cut x = 0, the meridians, the diameter split at O.
    for (a, b) in [("Y", "Z"), ("Z", "y"), ("y", "z"), ("z", "Y")] {
        g.curve(a, b, true);
    }
    for b in ["Y", "Z", "y", "z"] {
        g.curve("X", b, true);
    }
    for (a, b) in [("Z", "O"), ("O", "z"), ("a0m", "z"), ("Z", "a0p")] {
        g.curve(a, b, false);
    }
    half_box_curves(&mut g);
    let mut hemisphere = Vec::new();
    for (a, b) in [("Y", "Z"), ("Z", "y"), ("y", "z"), ("z", "Y")] {
        hemisphere.push(g.surface(&["X", a, b], true));
    }
    let disc = [
        g.surface(&["z", "Y", "Z", "O"], false),
        g.surface(&["Z", "y", "z", "O"], false),
    ];
    let cut = [
        g.surface(&["a0m", "z", "Y", "Z", "a0p", "aup", "aum"], false),
        g.surface(&["a0p", "Z", "y", "z", "a0m", "alm", "alp"], false),
    ];
    let outer = half_box_surfaces(&mut g);
    write_volumes(&mut g.text, &hemisphere, disc, cut, &outer, domain);
    size_field(&mut g.text, radius, sizes, images);
    g.text
}

/// The faces of the half box `x ≥ 0` but the cut `x = 0`: `x = Lx/2` split at
/// `y = 0` (upper half, lower half), the lower and upper walls, `z = −Lz/2` and
/// `z = +Lz/2`.
pub(super) struct HalfBoxFaces([usize; 6]);

/// The points of the half box (names in [`symmetric_geo_script`]'s docs).
pub(super) fn half_box_points(g: &mut GeoScript, domain: &BoxDomain) {
    let (hx, hh, hz) = (
        0.5 * domain.length_x,
        0.5 * domain.height,
        0.5 * domain.length_z,
    );
    for (name, p) in [
        ("alm", [0.0, -hh, -hz]),
        ("alp", [0.0, -hh, hz]),
        ("aum", [0.0, hh, -hz]),
        ("aup", [0.0, hh, hz]),
        ("a0m", [0.0, 0.0, -hz]),
        ("a0p", [0.0, 0.0, hz]),
        ("blm", [hx, -hh, -hz]),
        ("blp", [hx, -hh, hz]),
        ("bum", [hx, hh, -hz]),
        ("bup", [hx, hh, hz]),
        ("b0m", [hx, 0.0, -hz]),
        ("b0p", [hx, 0.0, hz]),
        ("b00", [hx, 0.0, 0.0]),
    ] {
        g.point(name, p);
    }
}

/// The edges of the half box: `x = Lx/2` split at `y = 0` (and that line at
/// `z = 0`), the faces `x = 0` and `x = Lx/2` split at `y = 0` on `z = ±Lz/2`,
/// and the edges along x.
pub(super) fn half_box_curves(g: &mut GeoScript) {
    for (a, b) in [
        ("b0m", "b00"),
        ("b00", "b0p"),
        ("alm", "a0m"),
        ("a0m", "aum"),
        ("alp", "a0p"),
        ("a0p", "aup"),
        ("alm", "alp"),
        ("aum", "aup"),
        ("blm", "b0m"),
        ("b0m", "bum"),
        ("blp", "b0p"),
        ("b0p", "bup"),
        ("blm", "blp"),
        ("bum", "bup"),
        ("alm", "blm"),
        ("alp", "blp"),
        ("aum", "bum"),
        ("aup", "bup"),
        ("a0m", "b0m"),
        ("a0p", "b0p"),
    ] {
        g.curve(a, b, false);
    }
}

/// The faces of [`HalfBoxFaces`], in its order.
pub(super) fn half_box_surfaces(g: &mut GeoScript) -> HalfBoxFaces {
    HalfBoxFaces([
        g.surface(&["b0m", "b00", "b0p", "bup", "bum"], false),
        g.surface(&["b0p", "b00", "b0m", "blm", "blp"], false),
        g.surface(&["alm", "blm", "blp", "alp"], false),
        g.surface(&["aum", "bum", "bup", "aup"], false),
        g.surface(&["alm", "blm", "b0m", "bum", "aum", "a0m"], false),
        g.surface(&["alp", "blp", "b0p", "bup", "aup", "a0p"], false),
    ])
}

/// The two volumes (the liquid bounded by the particle's half surface `particle`,
/// the cut's two halves `cut` and the box faces `outer`; the half particle by
/// `particle` and the disc's two halves `disc`), their physical groups, and the
/// periodic copies: the lower halves of the disc, the cut and `x = Lx/2` are the
/// images of the upper under the rotation by π about the x axis, `z = +Lz/2` the
/// translate of `z = −Lz/2`.
pub(super) fn write_volumes(
    w: &mut String,
    particle: &[usize],
    disc: [usize; 2],
    cut: [usize; 2],
    outer: &HalfBoxFaces,
    domain: &BoxDomain,
) {
    let [far_up, far_down, _, _, z_lo, z_hi] = outer.0;
    let list = |v: &[usize]| {
        v.iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut liquid = particle.to_vec();
    liquid.extend(cut);
    liquid.extend(outer.0);
    let mut solid = particle.to_vec();
    solid.extend(disc);
    let _ = writeln!(w, "Surface Loop(1) = {{{}}};", list(&liquid));
    let _ = writeln!(w, "Volume(1) = {{1}}; // matrix");
    let _ = writeln!(w, "Surface Loop(2) = {{{}}};", list(&solid));
    let _ = writeln!(w, "Volume(2) = {{2}}; // particle");
    let _ = writeln!(w, "Physical Volume({MATRIX_VOLUME}) = {{1}};");
    let _ = writeln!(w, "Physical Volume({PARTICLE_VOLUME}) = {{2}};");
    // Rotation by π about the x axis: (x, y, z) ↦ (x, −y, −z).
    let rotation = "{1, 0, 0, 0, 0, -1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 1}";
    for (image, original) in [(disc[1], disc[0]), (cut[1], cut[0]), (far_down, far_up)] {
        let _ = writeln!(
            w,
            "Periodic Surface {{{image}}} = {{{original}}} Affine {rotation};"
        );
    }
    let _ = writeln!(
        w,
        "Periodic Surface {{{z_hi}}} = {{{z_lo}}} Translate {{0, 0, {:e}}};",
        domain.length_z
    );
}

/// The size field and meshing options (module docs), the distance to the sphere
/// in closed form.
fn size_field(w: &mut String, radius: f64, sizes: &MeshSizes, images: &[Point]) {
    let r = radius;
    let factor = super::gmsh::SIZE_FACTOR;
    let distance = |shift: Point| {
        format!(
            "(Sqrt((x-({:e}))^2+y^2+(z-({:e}))^2)-{r:e})",
            shift[0], shift[2]
        )
    };
    // On the sphere and the plane x = 0 the field is divided by the size factor.
    let eps = 1e-9 * r;
    let on_inner_surface = format!(
        "(1+{:e}*Max(Max(1-Fabs({})/{eps:e},0),Max(1-Fabs(x)/{eps:e},0)))",
        1.0 / factor - 1.0,
        distance([0.0; 3])
    );
    closed_form_size_field(w, sizes, images, &distance, &on_inner_surface, factor);
}

/// The size field of the symmetric meshes from a closed-form signed distance to
/// the particle, `distance(shift)` (a gmsh expression; `shift` a periodic image's,
/// zero for the particle itself): `at_particle` at the surface growing linearly
/// to `far` over `grading_distance` outside (the particle and each of `images`),
/// and from [`INNER_LAYER_SIZE`] `at_particle` at the surface to `at_particle` one
/// `at_particle` deep inside; all times `on_inner_surface` (the division by the
/// size factor on the surfaces meshed in 2D); then [`meshing_options`].
pub(super) fn closed_form_size_field(
    w: &mut String,
    sizes: &MeshSizes,
    images: &[Point],
    distance: &dyn Fn(Point) -> String,
    on_inner_surface: &str,
    factor: f64,
) {
    let (at, far, g) = (sizes.at_particle, sizes.far, sizes.grading_distance);
    let mut outside = Vec::new();
    for shift in std::iter::once([0.0; 3]).chain(images.iter().copied()) {
        let f = 10 + outside.len();
        let _ = writeln!(w, "Field[{f}] = MathEval;");
        let _ = writeln!(
            w,
            "Field[{f}].F = \"({at:e}+{:e}*Min(Max({},0)/{g:e},1))*{on_inner_surface}\";",
            far - at,
            distance(shift)
        );
        outside.push(f.to_string());
    }
    let _ = writeln!(w, "Field[1] = MathEval;");
    let _ = writeln!(
        w,
        "Field[1].F = \"{:e}*(1+{:e}*Min(Max(-{},0)/{at:e},1))*{on_inner_surface}\";",
        INNER_LAYER_SIZE * at,
        1.0 / INNER_LAYER_SIZE - 1.0,
        distance([0.0; 3])
    );
    let _ = writeln!(w, "Field[2] = Restrict;");
    let _ = writeln!(w, "Field[2].InField = 1;");
    let _ = writeln!(w, "Field[2].VolumesList = {{2}};");
    let _ = writeln!(w, "Field[3] = Min;");
    let _ = writeln!(w, "Field[3].FieldsList = {{2, {}}};", outside.join(", "));
    let _ = writeln!(w, "Background Field = 3;");
    meshing_options(w, far, factor);
}

/// gmsh's options of the symmetric meshes: sizes from the background field only,
/// Frontal-Delaunay in 2D, classic Delaunay in 3D, the size factor `factor`.
fn meshing_options(w: &mut String, far: f64, factor: f64) {
    let _ = writeln!(w, "Mesh.MeshSizeExtendFromBoundary = 0;");
    let _ = writeln!(w, "Mesh.MeshSizeFromPoints = 0;");
    let _ = writeln!(w, "Mesh.MeshSizeFromCurvature = 0;");
    let _ = writeln!(w, "Mesh.MeshSizeMax = {far:e};");
    let _ = writeln!(w, "Mesh.Algorithm = 6; // Frontal-Delaunay (2D)");
    let _ = writeln!(w, "Mesh.Algorithm3D = 1; // Delaunay");
    let _ = writeln!(w, "Mesh.Optimize = 1;");
    let _ = writeln!(w, "Mesh.MeshSizeFactor = {factor:e};");
}

/// Points on a plane, found again by their two in-plane coordinates.
struct PlaneIndex {
    quantum: f64,
    cells: HashMap<[i64; 2], Vec<usize>>,
}

impl PlaneIndex {
    fn new(quantum: f64) -> Self {
        PlaneIndex {
            quantum,
            cells: HashMap::new(),
        }
    }

    fn key(&self, p: [f64; 2]) -> [i64; 2] {
        p.map(|x| (x / self.quantum).round() as i64)
    }

    fn insert(&mut self, p: [f64; 2], index: usize) {
        let key = self.key(p);
        self.cells.entry(key).or_default().push(index);
    }

    /// The inserted point within `tol` of `p`, if any.
    fn find(&self, p: [f64; 2], tol: f64, points: &[Point], axes: [usize; 2]) -> Option<usize> {
        let k = self.key(p);
        for dy in -1..=1 {
            for dz in -1..=1 {
                for &i in self
                    .cells
                    .get(&[k[0] + dy, k[1] + dz])
                    .into_iter()
                    .flatten()
                {
                    let q = points[i];
                    if (q[axes[0]] - p[0]).abs() <= tol && (q[axes[1]] - p[1]).abs() <= tol {
                        return Some(i);
                    }
                }
            }
        }
        None
    }
}

/// The whole mesh from gmsh's half (module docs): coordinates snapped and made
/// exactly symmetric on the planes that `P` maps into themselves, the half's image
/// added, the particle surface extracted and its points put first.
pub(super) fn assemble_symmetric(
    domain: &BoxDomain,
    msh: &Msh,
) -> Result<(TetMesh, SurfaceMesh), String> {
    let tol = domain.tolerance();
    let half = [
        0.5 * domain.length_x,
        0.5 * domain.height,
        0.5 * domain.length_z,
    ];
    // The half's used nodes, relative to the centre, snapped onto the planes.
    let node_index: HashMap<u64, usize> = msh
        .nodes
        .iter()
        .enumerate()
        .map(|(i, (tag, _))| (*tag, i))
        .collect();
    let mut local = vec![u32::MAX; msh.nodes.len()];
    let mut points: Vec<Point> = Vec::new();
    let (mut cells, mut subdomains) = read_cells(msh, &node_index, &mut local, |i| {
        let mut p = msh.nodes[i].1;
        if p[0].abs() < tol {
            p[0] = 0.0;
        }
        for a in 0..3 {
            for side in [-half[a], half[a]] {
                if (p[a] - side).abs() < tol {
                    p[a] = side;
                }
            }
        }
        if p[0] < 0.0 {
            return Err(format!("a node at {p:?} lies outside the half x >= 0"));
        }
        points.push(p);
        Ok((points.len() - 1) as u32)
    })?;
    // On x = 0 and x = Lx/2: the node at (−y, −z) of each node at (y, z), y > 0
    // (or y = 0 < z), takes exactly those coordinates. On x = 0 that node is the
    // image `P` of the other (`mirror`).
    let mut mirror: HashMap<usize, usize> = HashMap::new();
    for x in [0.0, half[0]] {
        let mut index = PlaneIndex::new(1e3 * tol);
        let on_plane: Vec<usize> = (0..points.len()).filter(|&i| points[i][0] == x).collect();
        for &i in &on_plane {
            index.insert([points[i][1], points[i][2]], i);
        }
        for &i in &on_plane {
            let [_, y, z] = points[i];
            if y > tol || (y.abs() <= tol && z > tol) {
                let j = index
                    .find([-y, -z], tol, &points, [1, 2])
                    .ok_or_else(|| format!("the node at {:?} has no mirror image", points[i]))?;
                points[j] = [x, -y, -z];
                if x == 0.0 {
                    mirror.insert(i, j);
                    mirror.insert(j, i);
                }
            } else if y.abs() <= tol && z.abs() <= tol {
                points[i] = [x, 0.0, 0.0];
                if x == 0.0 {
                    mirror.insert(i, i);
                }
            }
        }
    }
    // The other half: P(p) = −p, sharing the nodes of x = 0.
    let n = points.len();
    let mut image = vec![0u32; n];
    for i in 0..n {
        image[i] = if points[i][0] == 0.0 {
            *mirror
                .get(&i)
                .ok_or_else(|| format!("the node at {:?} has no mirror image", points[i]))?
                as u32
        } else {
            points.push(points[i].map(|v| 0.0 - v));
            (points.len() - 1) as u32
        };
    }
    for k in 0..cells.len() {
        cells.push(cells[k].map(|v| image[v as usize]));
        subdomains.push(subdomains[k]);
    }
    let centre = [domain.centre_xz[0], 0.0, domain.centre_xz[1]];
    let points: Vec<Point> = points
        .into_iter()
        .map(|p| [p[0] + centre[0], p[1], p[2] + centre[2]])
        .collect();
    let whole = TetMesh::new(*domain, points, cells, subdomains);
    // Particle surface points first, in order of appearance on its faces.
    let surface_faces: Vec<[u32; 3]> = whole
        .tagged_faces()
        .into_iter()
        .filter(|f| f.tag == FaceTag::Interface)
        .map(|f| f.vertices)
        .collect();
    if surface_faces.is_empty() {
        return Err("no face separates the particle from the liquid".into());
    }
    let mut order = vec![u32::MAX; whole.num_vertices()];
    let mut vertices: Vec<Point> = Vec::with_capacity(whole.num_vertices());
    let mut renumber = |v: u32, vertices: &mut Vec<Point>| -> u32 {
        if order[v as usize] == u32::MAX {
            vertices.push(whole.vertices[v as usize]);
            order[v as usize] = (vertices.len() - 1) as u32;
        }
        order[v as usize]
    };
    let triangles: Vec<[u32; 3]> = surface_faces
        .iter()
        .map(|f| f.map(|v| renumber(v, &mut vertices)))
        .collect();
    let num_surface = vertices.len();
    for v in 0..whole.num_vertices() as u32 {
        renumber(v, &mut vertices);
    }
    let cells: Vec<[u32; 4]> = whole
        .cells
        .iter()
        .map(|c| c.map(|v| order[v as usize]))
        .collect();
    let surface = SurfaceMesh {
        points: vertices[..num_surface].to_vec(),
        triangles,
    };
    let mesh = TetMesh::new(*domain, vertices, cells, whole.cell_subdomain);
    Ok((mesh, surface))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::periodic::PeriodicMap;
    use crate::mesh::quality::quality_report;
    use crate::mesh::Subdomain;

    fn symmetric_mesh(domain: &BoxDomain, sizes: &MeshSizes) -> (TetMesh, SurfaceMesh) {
        Gmsh::default()
            .point_symmetric_sphere(domain, 1.0, sizes)
            .unwrap_or_else(|e| panic!("{e}"))
    }

    /// Every cell's image under the inversion about `centre` is a cell (vertices
    /// compared bit for bit about the origin, to 1e-12 about another centre).
    fn assert_point_symmetric(mesh: &TetMesh, centre: Point) {
        let exact = centre == [0.0; 3];
        let key = |p: Point| {
            p.map(|x| {
                if exact {
                    (x + 0.0).to_bits()
                } else {
                    (x * 1e12).round() as i64 as u64
                }
            })
        };
        let by_point: HashMap<[u64; 3], u32> = mesh
            .vertices
            .iter()
            .enumerate()
            .map(|(i, p)| (key(*p), i as u32))
            .collect();
        let mirror = |v: u32| -> u32 {
            let p = mesh.vertices[v as usize];
            let q = [2.0 * centre[0] - p[0], -p[1], 2.0 * centre[2] - p[2]];
            *by_point
                .get(&key(q))
                .unwrap_or_else(|| panic!("vertex {v} at {p:?} has no image at {q:?}"))
        };
        let mut cells: HashMap<[u32; 4], Subdomain> = HashMap::new();
        for (c, cell) in mesh.cells.iter().enumerate() {
            let mut k = *cell;
            k.sort_unstable();
            cells.insert(k, mesh.cell_subdomain[c]);
        }
        for (c, cell) in mesh.cells.iter().enumerate() {
            let mut k = cell.map(mirror);
            k.sort_unstable();
            assert_eq!(cells.get(&k), Some(&mesh.cell_subdomain[c]), "cell {c}");
        }
    }

    #[test]
    fn the_mesh_is_mapped_onto_itself_by_the_inversion_and_conforms() {
        let sizes = MeshSizes {
            at_particle: 0.35,
            far: 1.0,
            grading_distance: 2.0,
        };
        let domain = BoxDomain::new(8.0, 4.0, 8.0);
        let (mesh, surface) = symmetric_mesh(&domain, &sizes);
        assert_point_symmetric(&mesh, [0.0; 3]);
        surface.check_closed_outward().unwrap();
        PeriodicMap::new(&mesh).unwrap();
        // The sphere's triangles at about the asked size, the cells of usable quality.
        let edges = surface.edge_length_stats();
        assert!((0.8 * 0.35..1.1 * 0.35).contains(&edges.mean), "{edges:?}");
        let report = quality_report(&mesh);
        assert!(report.min_radius_ratio > 0.05, "{report:?}");
        // A shifted box (the ALE frame's) is symmetric about its own centre.
        let mut shifted = domain;
        shifted.centre_xz = [0.75, -1.5];
        let (mesh, _) = symmetric_mesh(&shifted, &sizes);
        assert_point_symmetric(&mesh, [0.75, 0.0, -1.5]);
    }

    #[test]
    fn a_short_box_grades_towards_the_periodic_images() {
        let sizes = MeshSizes {
            at_particle: 0.4,
            far: 1.0,
            grading_distance: 2.0,
        };
        let domain = BoxDomain::new(4.0, 4.0, 5.0);
        let sphere = SurfaceMesh::sphere([0.0; 3], 1.0, sizes.at_particle).unwrap();
        assert_eq!(periodic_images(&domain, &sphere, &sizes).len(), 8);
        let (mesh, _) = symmetric_mesh(&domain, &sizes);
        assert_point_symmetric(&mesh, [0.0; 3]);
        PeriodicMap::new(&mesh).unwrap();
    }
}
