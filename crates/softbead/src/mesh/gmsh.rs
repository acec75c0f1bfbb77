//! The unstructured, particle-conforming mesher: gmsh (≥ 4.8, Debian package `gmsh`)
//! run as a program.
//!
//! The particle surface is handed to gmsh as a *discrete surface*: its triangles are
//! written to `particle.msh` (MSH 2.2, elementary entity [`PARTICLE_SURFACE`]) and
//! merged into a `.geo` script (built-in kernel). A discrete surface without a
//! parametrisation is never remeshed, so its triangles reach the volume mesher
//! unchanged. The script builds the box from six plane surfaces, declares
//! `x = +Lx/2` a translated copy of `x = −Lx/2` and `z = +Lz/2` one of `z = −Lz/2`
//! (`Periodic Surface … Translate`, so gmsh copies the triangulations), and defines
//! two volumes: the matrix (box minus particle, physical tag 1) and the particle
//! (physical tag 2). The element size is
//!
//! ```text
//!   h(x) = at_particle                                         inside the particle,
//!   h(x) = at_particle + (far − at_particle)·min(d(x)/grading_distance, 1)  outside,
//! ```
//!
//! with `d` the distance from the particle surface and from those of its periodic
//! images that come within `grading_distance` of the box (gmsh `Distance` +
//! `Threshold` fields, the interior via a `Restrict`ed constant and a `Min`). The
//! images matter because a periodic face's triangulation is copied from its partner:
//! without them a particle near `x = +Lx/2` would face the coarse copy of
//! `x = −Lx/2`. The same field grades the wall and periodic-face triangulations.
//! gmsh's 3D refinement overshoots the size field by about 1.27, so the field is
//! scaled by [`SIZE_FACTOR`]. Sizes from points, curvature or boundary extension are
//! switched off. gmsh runs
//! `gmsh -3 -nt <threads> -format msh22 -o out.msh domain.geo` in a scratch
//! directory; the ASCII MSH 2.2 output is parsed, the particle points are
//! identified by their coordinates and put first (bit-identical, see
//! [`super::mesher`]), boundary vertices are snapped onto the box planes, unused
//! nodes are dropped, and the result is checked with [`verify_mesh`].

use super::mesher::{check_particle_in_box, verify_mesh, MeshError, MeshSizes, Mesher};
use super::surface::SurfaceMesh;
use super::{BoxDomain, Point, Subdomain, TetMesh};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Elementary (and physical) tag of the particle surface in the gmsh model.
pub const PARTICLE_SURFACE: u32 = 100;
/// Physical tag of the matrix volume.
pub const MATRIX_VOLUME: i64 = 1;
/// Physical tag of the particle volume.
pub const PARTICLE_VOLUME: i64 = 2;

/// Factor applied to the size field with the classic Delaunay. gmsh's 3D Delaunay
/// refinement leaves edges about 1.27× longer than the size field asks for
/// (measured with gmsh 4.8.4 on the default sizes); with this factor the volume
/// edges match [`MeshSizes`] to about 10 %, while the wall and periodic-face
/// triangles come out ≈ 0.75× the target.
pub const SIZE_FACTOR: f64 = 0.8;
/// The factor with HXT, whose edges come out about 5 % longer still: with it the
/// cell counts are those of the Delaunay meshes to 1–4 % (default case 23,280
/// against 22,318 Stokes dofs; Ca 0.5, confinement 0.7 at particle size 0.25:
/// 56,908 against 56,617).
pub const HXT_SIZE_FACTOR: f64 = 0.76;

/// The oldest gmsh this mesher works with (its `.geo` features and MSH 2.2
/// output; the Debian package of Debian 12 is 4.11, of Ubuntu 22.04 4.8).
pub const MIN_GMSH_VERSION: (u32, u32) = (4, 8);

const GEO_FILE: &str = "domain.geo";
/// Tag of the first point embedded in the particle (the box corners are 1–8).
const FIRST_INSIDE_POINT: usize = 1001;
/// Inside the particle the size grows from this fraction of `at_particle` at the
/// surface to `at_particle` one `at_particle` deep: a strongly deformed particle's
/// thin tips then have vertices inside, not only cells spanning four surface
/// vertices (which fold against the curved surface).
pub(super) const INNER_LAYER_SIZE: f64 = 0.6;
const SURFACE_FILE: &str = "particle.msh";
const OUTPUT_FILE: &str = "out.msh";

/// The gmsh mesher.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Gmsh {
    /// The gmsh executable (default `gmsh`, looked up on `PATH`).
    pub program: PathBuf,
    /// Number of threads gmsh may use (`-nt`; default 1, 0 lets gmsh decide).
    pub threads: usize,
    /// If set, the input and output files are written to (and left in) this
    /// directory; otherwise a scratch directory is used and removed afterwards.
    pub keep_files: Option<PathBuf>,
    /// gmsh's algorithm for the volume.
    pub volume_algorithm: VolumeAlgorithm,
    /// gmsh's `Mesh.RandomSeed` (default 1, gmsh's own): another seed gives
    /// another mesh of the same sizes, for measuring how much a result depends
    /// on the particular mesh.
    pub random_seed: u32,
}

/// gmsh's 3D algorithms we use (`Mesh.Algorithm3D`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VolumeAlgorithm {
    /// The classic Delaunay (1), the default: on the initial meshes it keeps the
    /// particle's symmetry so well that a mid-plane particle's `y_c` stays at
    /// round-off (4e-9 H after 1.5 strain units in `cases/roscoe-small-ca.toml`,
    /// against 3.8e-5 H, growing by 3e-4 R a strain unit, with HXT).
    #[default]
    Delaunay,
    /// HXT (10): in the thin rim of a strongly flattened particle it leaves far
    /// fewer cells of four surface vertices (none against 14 around the
    /// flattened ellipsoid of the edge-removal test; at Ca 0.5, confinement 0.7
    /// no fresh mesh refused by the quality check in 75 steps, against 22), so a
    /// remesh that the Delaunay mesh fails tries it next
    /// (`REMESH_ATTEMPTS` in `sim/remesh.rs`).
    Hxt,
}

impl VolumeAlgorithm {
    fn gmsh_code(self) -> u32 {
        match self {
            VolumeAlgorithm::Hxt => 10,
            VolumeAlgorithm::Delaunay => 1,
        }
    }

    /// The factor on the size field that gives the asked edge lengths.
    pub fn size_factor(self) -> f64 {
        match self {
            VolumeAlgorithm::Hxt => HXT_SIZE_FACTOR,
            VolumeAlgorithm::Delaunay => SIZE_FACTOR,
        }
    }
}

impl Default for Gmsh {
    fn default() -> Self {
        Gmsh {
            program: PathBuf::from("gmsh"),
            threads: 1,
            keep_files: None,
            volume_algorithm: VolumeAlgorithm::default(),
            random_seed: 1,
        }
    }
}

impl Mesher for Gmsh {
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
        let dir = WorkDir::new(self.keep_files.as_deref())?;
        let result = self.mesh_in(dir.path(), domain, particle, sizes, inside);
        drop(dir);
        result
    }
}

impl Gmsh {
    /// The version string gmsh reports (`gmsh --version`).
    pub fn version(&self) -> Result<String, MeshError> {
        let out = Command::new(&self.program)
            .arg("--version")
            .output()
            .map_err(|e| self.spawn_error(e))?;
        // gmsh prints its version on stderr (older versions) or stdout.
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        Ok(text.trim().to_string())
    }

    /// Checks that the program runs and is at least [`MIN_GMSH_VERSION`];
    /// returns the version it reports. [`MeshError::ProgramNotFound`] if it
    /// cannot be run, [`MeshError::ProgramTooOld`] if it is older or reports
    /// no version.
    pub fn check_version(&self) -> Result<String, MeshError> {
        let found = self.version()?;
        match parse_version(&found) {
            Some(v) if v >= MIN_GMSH_VERSION => Ok(found),
            _ => Err(MeshError::ProgramTooOld {
                program: self.program.clone(),
                found,
                required: "4.8",
                package: "gmsh",
            }),
        }
    }

    fn mesh_in(
        &self,
        dir: &Path,
        domain: &BoxDomain,
        particle: &SurfaceMesh,
        sizes: &MeshSizes,
        inside: &[Point],
    ) -> Result<TetMesh, MeshError> {
        let images = periodic_images(domain, particle, sizes);
        write_file(&dir.join(SURFACE_FILE), &surface_msh(particle, &images))?;
        let script = geo_script(domain, sizes, images.len(), inside, self.volume_algorithm);
        let script = format!("{script}Mesh.RandomSeed = {};\n", self.random_seed);
        let (msh, output_path) = self.run_script(dir, &script)?;
        let mesh =
            assemble(domain, particle, &msh).map_err(|reason| MeshError::OutputUnreadable {
                path: output_path.clone(),
                line: 0,
                reason,
            })?;
        verify_mesh(&mesh, particle)?;
        Ok(mesh)
    }

    /// Writes `script` to `dir/domain.geo`, runs gmsh on it in `dir` and reads the
    /// MSH 2.2 output; returns it with the output's path (for error messages).
    pub(super) fn run_script(&self, dir: &Path, script: &str) -> Result<(Msh, PathBuf), MeshError> {
        write_file(&dir.join(GEO_FILE), script)?;
        let output_path = dir.join(OUTPUT_FILE);
        // A stale output from an earlier run in a kept directory must not be read.
        if output_path.exists() {
            std::fs::remove_file(&output_path).map_err(|source| MeshError::Io {
                path: output_path.clone(),
                source,
            })?;
        }
        // gmsh runs in `dir`: a relative path to it must not be resolved from there.
        let program = if self.program.is_relative() && self.program.components().count() > 1 {
            std::path::absolute(&self.program).unwrap_or_else(|_| self.program.clone())
        } else {
            self.program.clone()
        };
        let out = Command::new(program)
            .current_dir(dir)
            .args([
                "-3",
                "-nt",
                &self.threads.to_string(),
                "-format",
                "msh22",
                "-o",
                OUTPUT_FILE,
            ])
            .arg(GEO_FILE)
            .output()
            .map_err(|e| self.spawn_error(e))?;
        if !out.status.success() || !output_path.exists() {
            return Err(MeshError::MesherFailed {
                program: self.program.clone(),
                status: if out.status.success() {
                    "exit status 0 but no output file".to_string()
                } else {
                    out.status.to_string()
                },
                output_tail: output_tail(&out.stdout, &out.stderr),
            });
        }
        let text = std::fs::read_to_string(&output_path).map_err(|source| MeshError::Io {
            path: output_path.clone(),
            source,
        })?;
        let msh = parse_msh22(&text).map_err(|(line, reason)| MeshError::OutputUnreadable {
            path: output_path.clone(),
            line,
            reason,
        })?;
        Ok((msh, output_path))
    }

    fn spawn_error(&self, e: std::io::Error) -> MeshError {
        if e.kind() == std::io::ErrorKind::NotFound {
            MeshError::ProgramNotFound {
                program: self.program.clone(),
                package: "gmsh",
            }
        } else {
            MeshError::Io {
                path: self.program.clone(),
                source: e,
            }
        }
    }
}

/// `(major, minor)` of the first word of `text` that starts like a version
/// number (`4.8.4`, `4.11.1-git-…`).
fn parse_version(text: &str) -> Option<(u32, u32)> {
    text.split_whitespace().find_map(|word| {
        let mut parts = word.split(['.', '-']);
        let major = parts.next()?.parse().ok()?;
        let minor = parts.next()?.parse().ok()?;
        Some((major, minor))
    })
}

/// The particle surface as an MSH 2.2 ASCII file: nodes `1..=n` in point order,
/// triangles on elementary and physical entity [`PARTICLE_SURFACE`]; then one copy
/// per `images` shift on elementary entity `PARTICLE_SURFACE + k + 1` with no
/// physical group (they only feed the distance field and are not saved).
fn surface_msh(particle: &SurfaceMesh, images: &[Point]) -> String {
    let (np, nt) = (particle.num_points(), particle.num_triangles());
    let copies = 1 + images.len();
    let mut s = String::with_capacity(64 * copies * (np + nt));
    s.push_str("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n");
    let _ = writeln!(s, "$Nodes\n{}", copies * np);
    for (k, shift) in std::iter::once([0.0; 3])
        .chain(images.iter().copied())
        .enumerate()
    {
        for (i, p) in particle.points.iter().enumerate() {
            // `{:e}` prints the shortest representation that reads back bit-identically.
            let q = [p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]];
            let _ = writeln!(s, "{} {:e} {:e} {:e}", k * np + i + 1, q[0], q[1], q[2]);
        }
    }
    let _ = writeln!(s, "$EndNodes\n$Elements\n{}", copies * nt);
    for k in 0..copies {
        let (physical, elementary) = if k == 0 {
            (PARTICLE_SURFACE, PARTICLE_SURFACE)
        } else {
            (0, PARTICLE_SURFACE + k as u32)
        };
        let offset = (k * np + 1) as u64;
        for (i, t) in particle.triangles.iter().enumerate() {
            let [a, b, c] = t.map(|v| v as u64 + offset);
            let id = k * nt + i + 1;
            let _ = writeln!(s, "{id} 2 2 {physical} {elementary} {a} {b} {c}");
        }
    }
    s.push_str("$EndElements\n");
    s
}

/// The periodic shifts `(i·Lx, 0, k·Lz)`, `(i, k) ≠ (0, 0)`, that bring a copy of the
/// particle within `grading_distance` of the box: those copies must refine the
/// periodic faces too, or a face's triangulation, copied from its partner, would
/// ignore a particle close to it.
pub(super) fn periodic_images(
    domain: &BoxDomain,
    particle: &SurfaceMesh,
    sizes: &MeshSizes,
) -> Vec<Point> {
    let (lo, hi) = (domain.min(), domain.max());
    let mut pmin = [f64::INFINITY; 3];
    let mut pmax = [f64::NEG_INFINITY; 3];
    for p in &particle.points {
        for a in 0..3 {
            pmin[a] = pmin[a].min(p[a]);
            pmax[a] = pmax[a].max(p[a]);
        }
    }
    let mut images = Vec::new();
    for i in -1..=1 {
        for k in -1..=1 {
            if i == 0 && k == 0 {
                continue;
            }
            let shift = [i as f64 * domain.length_x, 0.0, k as f64 * domain.length_z];
            let gap = (0..3)
                .map(|a| (lo[a] - (pmax[a] + shift[a])).max((pmin[a] + shift[a]) - hi[a]))
                .fold(0.0_f64, f64::max);
            if gap < sizes.grading_distance {
                images.push(shift);
            }
        }
    }
    images
}

/// The gmsh script: box, periodicity, volumes, physical groups, size field.
/// The gmsh script (module docs); `inside` are points embedded in the particle
/// volume (`Point{…} In Volume{2}`), tagged from [`FIRST_INSIDE_POINT`].
fn geo_script(
    domain: &BoxDomain,
    sizes: &MeshSizes,
    num_images: usize,
    inside: &[Point],
    algorithm: VolumeAlgorithm,
) -> String {
    let (lo, hi) = (domain.min(), domain.max());
    let mut s = String::new();
    let _ = writeln!(
        s,
        "// softbead: particle-conforming mesh of the sheared periodic box"
    );
    let _ = writeln!(
        s,
        "Merge \"{SURFACE_FILE}\"; // particle = discrete surface {PARTICLE_SURFACE}, then its periodic images"
    );
    // Corner k has coordinates (bit 0: x, bit 1: y, bit 2: z) ∈ {lo, hi}.
    let corner = |k: usize| [0, 1, 2].map(|a| if (k >> a) & 1 == 1 { hi[a] } else { lo[a] });
    for k in 0..8 {
        let p = corner(k);
        let _ = writeln!(
            s,
            "Point({}) = {{{:e}, {:e}, {:e}}};",
            k + 1,
            p[0],
            p[1],
            p[2]
        );
    }
    // Lines 1-4 along x, 5-8 along y, 9-12 along z.
    let mut line = 1;
    let mut line_tag: HashMap<(usize, usize), i64> = HashMap::new();
    for axis in 0..3 {
        for k in (0..8).filter(|k| (k >> axis) & 1 == 0) {
            let _ = writeln!(
                s,
                "Line({line}) = {{{}, {}}};",
                k + 1,
                (k | (1 << axis)) + 1
            );
            line_tag.insert((k, k | (1 << axis)), line);
            line += 1;
        }
    }
    let edge = |a: usize, b: usize| -> i64 {
        line_tag
            .get(&(a, b))
            .copied()
            .unwrap_or_else(|| -line_tag[&(b, a)])
    };
    // Face of the plane normal to `axis` at side `side` (0 lo, 1 hi): its four
    // corners in cyclic order.
    let face_surface = |s: &mut String, tag: usize, axis: usize, side: usize| {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let base = side << axis;
        let ring = [
            base,
            base | (1 << u),
            base | (1 << u) | (1 << v),
            base | (1 << v),
        ];
        let loop_: Vec<String> = (0..4)
            .map(|i| edge(ring[i], ring[(i + 1) % 4]).to_string())
            .collect();
        let _ = writeln!(s, "Curve Loop({tag}) = {{{}}};", loop_.join(", "));
        let _ = writeln!(s, "Plane Surface({tag}) = {{{tag}}};");
    };
    // Surfaces: 1 x=lo, 2 x=hi, 3 y=lo (lower wall), 4 y=hi, 5 z=lo, 6 z=hi.
    for axis in 0..3 {
        for side in 0..2 {
            face_surface(&mut s, 1 + 2 * axis + side, axis, side);
        }
    }
    let _ = writeln!(
        s,
        "Periodic Surface {{2}} = {{1}} Translate {{{:e}, 0, 0}};",
        hi[0] - lo[0]
    );
    let _ = writeln!(
        s,
        "Periodic Surface {{6}} = {{5}} Translate {{0, 0, {:e}}};",
        hi[2] - lo[2]
    );
    let _ = writeln!(s, "Surface Loop(1) = {{1, 2, 3, 4, 5, 6}};");
    let _ = writeln!(s, "Surface Loop(2) = {{{PARTICLE_SURFACE}}};");
    let _ = writeln!(s, "Volume(1) = {{1, 2}}; // matrix");
    let _ = writeln!(s, "Volume(2) = {{2}}; // particle");
    for (k, p) in inside.iter().enumerate() {
        let tag = FIRST_INSIDE_POINT + k;
        let _ = writeln!(s, "Point({tag}) = {{{:e}, {:e}, {:e}}};", p[0], p[1], p[2]);
    }
    if !inside.is_empty() {
        let _ = writeln!(
            s,
            "Point{{{FIRST_INSIDE_POINT}:{}}} In Volume{{2}};",
            FIRST_INSIDE_POINT + inside.len() - 1
        );
    }
    let _ = writeln!(s, "Physical Volume({MATRIX_VOLUME}) = {{1}};");
    let _ = writeln!(s, "Physical Volume({PARTICLE_VOLUME}) = {{2}};");
    let (at, far, grading) = (sizes.at_particle, sizes.far, sizes.grading_distance);
    let _ = writeln!(s, "Field[1] = Distance;");
    let distance_to: Vec<String> = (0..=num_images as u32)
        .map(|k| (PARTICLE_SURFACE + k).to_string())
        .collect();
    let _ = writeln!(s, "Field[1].SurfacesList = {{{}}};", distance_to.join(", "));
    let _ = writeln!(s, "Field[2] = Threshold;");
    let _ = writeln!(s, "Field[2].InField = 1;");
    let _ = writeln!(s, "Field[2].SizeMin = {at:e};");
    let _ = writeln!(s, "Field[2].SizeMax = {far:e};");
    let _ = writeln!(s, "Field[2].DistMin = 0;");
    let _ = writeln!(s, "Field[2].DistMax = {grading:e};");
    let _ = writeln!(s, "Field[3] = Threshold;");
    let _ = writeln!(s, "Field[3].InField = 1;");
    let _ = writeln!(s, "Field[3].SizeMin = {:e};", INNER_LAYER_SIZE * at);
    let _ = writeln!(s, "Field[3].SizeMax = {at:e};");
    let _ = writeln!(s, "Field[3].DistMin = 0;");
    let _ = writeln!(s, "Field[3].DistMax = {at:e};");
    let _ = writeln!(s, "Field[4] = Restrict;");
    let _ = writeln!(s, "Field[4].InField = 3;");
    let _ = writeln!(s, "Field[4].VolumesList = {{2}};");
    let _ = writeln!(s, "Field[5] = Min;");
    let _ = writeln!(s, "Field[5].FieldsList = {{2, 4}};");
    let _ = writeln!(s, "Background Field = 5;");
    let _ = writeln!(s, "Mesh.MeshSizeExtendFromBoundary = 0;");
    let _ = writeln!(s, "Mesh.MeshSizeFromPoints = 0;");
    let _ = writeln!(s, "Mesh.MeshSizeFromCurvature = 0;");
    let _ = writeln!(s, "Mesh.MeshSizeMax = {far:e};");
    let _ = writeln!(s, "Mesh.Algorithm = 6; // Frontal-Delaunay (2D)");
    let _ = writeln!(s, "Mesh.Algorithm3D = {};", algorithm.gmsh_code());
    let _ = writeln!(s, "Mesh.Optimize = 1;");
    let _ = writeln!(s, "Mesh.MeshSizeFactor = {:e};", algorithm.size_factor());
    s
}

/// gmsh's error lines, then the last lines of its output.
fn output_tail(stdout: &[u8], stderr: &[u8]) -> String {
    const NUM_LAST: usize = 6;
    const NUM_ERRORS: usize = 15;
    let text = format!(
        "{}\n{}",
        String::from_utf8_lossy(stdout),
        String::from_utf8_lossy(stderr)
    );
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let first_last = lines.len().saturating_sub(NUM_LAST);
    let mut tail: Vec<&str> = lines[..first_last]
        .iter()
        .filter(|l| l.starts_with("Error"))
        .take(NUM_ERRORS)
        .copied()
        .collect();
    if first_last > 0 {
        tail.push("...");
    }
    tail.extend_from_slice(&lines[first_last..]);
    tail.join("\n")
}

/// What we read from an MSH 2.2 file: nodes and the elements we use.
#[derive(Debug, Default)]
pub(super) struct Msh {
    /// Node tags and coordinates, in file order.
    pub(super) nodes: Vec<(u64, Point)>,
    /// Tetrahedra: node tags and physical tag.
    pub(super) tets: Vec<([u64; 4], i64)>,
    /// Triangles: node tags and physical tag.
    triangles: Vec<([u64; 3], i64)>,
}

/// Parses an ASCII MSH 2.2 file; unknown sections are skipped. Errors carry the
/// 1-based line number and the reason.
pub(super) fn parse_msh22(text: &str) -> Result<Msh, (usize, String)> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
    let mut msh = Msh::default();
    let mut seen_format = false;
    let mut seen_nodes = false;
    let mut seen_elements = false;
    let mut last_line = 0;
    while let Some((ln, line)) = lines.next() {
        last_line = ln;
        match line {
            "" => {}
            "$MeshFormat" => {
                let (ln, header) = next(&mut lines, "$MeshFormat")?;
                let fields: Vec<&str> = header.split_whitespace().collect();
                if fields.len() < 2 || !fields[0].starts_with("2.2") {
                    return Err((ln, format!("expected MSH version 2.2, found `{header}`")));
                }
                if fields[1] != "0" {
                    return Err((ln, "binary MSH files are not supported".into()));
                }
                expect_end(&mut lines, "$EndMeshFormat")?;
                seen_format = true;
            }
            "$Nodes" => {
                let count = read_count(&mut lines, "$Nodes")?;
                // The count comes from the file: don't trust it for allocation.
                msh.nodes.reserve(count.min(text.len() / 8));
                for _ in 0..count {
                    let (ln, l) = next(&mut lines, "$Nodes")?;
                    let f: Vec<&str> = l.split_whitespace().collect();
                    if f.len() != 4 {
                        return Err((ln, format!("expected `tag x y z`, found `{l}`")));
                    }
                    let tag = parse_int(f[0], ln)? as u64;
                    let mut p = [0.0; 3];
                    for (a, x) in p.iter_mut().enumerate() {
                        *x = f[1 + a]
                            .parse()
                            .map_err(|_| (ln, format!("bad coordinate `{}`", f[1 + a])))?;
                    }
                    msh.nodes.push((tag, p));
                }
                expect_end(&mut lines, "$EndNodes")?;
                seen_nodes = true;
            }
            "$Elements" => {
                let count = read_count(&mut lines, "$Elements")?;
                for _ in 0..count {
                    let (ln, l) = next(&mut lines, "$Elements")?;
                    let f: Vec<i64> = l
                        .split_whitespace()
                        .map(|x| parse_int(x, ln))
                        .collect::<Result<_, _>>()?;
                    if f.len() < 3 {
                        return Err((ln, format!("truncated element `{l}`")));
                    }
                    let (kind, num_tags) = (f[1], f[2]);
                    if num_tags < 0 || f.len() < 3 + num_tags as usize {
                        return Err((ln, format!("bad tag count in `{l}`")));
                    }
                    let physical = if num_tags > 0 { f[3] } else { 0 };
                    let nodes = &f[3 + num_tags as usize..];
                    let expected = match kind {
                        1 => 2,
                        2 => 3,
                        4 => 4,
                        15 => 1,
                        _ => return Err((ln, format!("unexpected element type {kind}"))),
                    };
                    if nodes.len() != expected || nodes.iter().any(|&n| n <= 0) {
                        return Err((
                            ln,
                            format!("element of type {kind} needs {expected} node tags: `{l}`"),
                        ));
                    }
                    match kind {
                        2 => msh
                            .triangles
                            .push(([0, 1, 2].map(|k| nodes[k] as u64), physical)),
                        4 => msh
                            .tets
                            .push(([0, 1, 2, 3].map(|k| nodes[k] as u64), physical)),
                        _ => {}
                    }
                }
                expect_end(&mut lines, "$EndElements")?;
                seen_elements = true;
            }
            section if section.starts_with('$') && !section.starts_with("$End") => {
                // Skip an unknown section ($PhysicalNames, $Periodic, ...).
                let end = format!("$End{}", &section[1..]);
                loop {
                    match lines.next() {
                        Some((_, l)) if l == end => break,
                        Some(_) => {}
                        None => return Err((ln, format!("section {section} is not closed"))),
                    }
                }
            }
            other => return Err((ln, format!("unexpected line `{other}`"))),
        }
    }
    if !(seen_format && seen_nodes && seen_elements) {
        return Err((
            last_line,
            "missing $MeshFormat, $Nodes or $Elements section".into(),
        ));
    }
    Ok(msh)
}

fn next<'a>(
    lines: &mut dyn Iterator<Item = (usize, &'a str)>,
    what: &str,
) -> Result<(usize, &'a str), (usize, String)> {
    lines
        .next()
        .ok_or_else(|| (0, format!("file ends inside {what}")))
}

fn parse_int(s: &str, ln: usize) -> Result<i64, (usize, String)> {
    s.parse()
        .map_err(|_| (ln, format!("expected an integer, found `{s}`")))
}

fn read_count(
    lines: &mut dyn Iterator<Item = (usize, &str)>,
    what: &str,
) -> Result<usize, (usize, String)> {
    let (ln, l) = lines
        .next()
        .ok_or_else(|| (0, format!("file ends inside {what}")))?;
    l.parse().map_err(|_| {
        (
            ln,
            format!("expected the number of entries in {what}, found `{l}`"),
        )
    })
}

fn expect_end(
    lines: &mut dyn Iterator<Item = (usize, &str)>,
    end: &str,
) -> Result<(), (usize, String)> {
    match lines.next() {
        Some((_, l)) if l == end => Ok(()),
        Some((ln, l)) => Err((ln, format!("expected {end}, found `{l}`"))),
        None => Err((0, format!("file ends before {end}"))),
    }
}

/// Builds the [`TetMesh`] from gmsh's output: particle points first (identified by
/// coordinates, given their exact input values), then the other used nodes in file
/// order, snapped onto the box planes within tolerance.
fn assemble(domain: &BoxDomain, particle: &SurfaceMesh, msh: &Msh) -> Result<TetMesh, String> {
    let tol = domain.tolerance();
    let quantum = 1e3 * tol;
    let key = |p: &Point| p.map(|x| (x / quantum).round() as i64);
    let mut by_cell: HashMap<[i64; 3], Vec<u32>> = HashMap::with_capacity(particle.num_points());
    for (i, p) in particle.points.iter().enumerate() {
        by_cell.entry(key(p)).or_default().push(i as u32);
    }
    let num_particle = particle.num_points();
    // Node tag → position in `msh.nodes`.
    let mut node_index: HashMap<u64, usize> = HashMap::with_capacity(msh.nodes.len());
    for (i, (tag, _)) in msh.nodes.iter().enumerate() {
        if node_index.insert(*tag, i).is_some() {
            return Err(format!("node tag {tag} appears twice"));
        }
    }
    // For each node: the particle point it is, if any.
    let mut particle_of = vec![u32::MAX; msh.nodes.len()];
    let mut found = vec![false; num_particle];
    for (i, (tag, p)) in msh.nodes.iter().enumerate() {
        let k = key(p);
        let mut hit = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(list) = by_cell.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) else {
                        continue;
                    };
                    for &j in list {
                        let q = particle.points[j as usize];
                        if (0..3).all(|a| (p[a] - q[a]).abs() <= tol) {
                            hit = Some(j);
                            break 'search;
                        }
                    }
                }
            }
        }
        if let Some(j) = hit {
            if found[j as usize] {
                return Err(format!(
                    "nodes {tag} and another both sit on particle point {j}"
                ));
            }
            found[j as usize] = true;
            particle_of[i] = j;
        }
    }
    if let Some(j) = found.iter().position(|f| !f) {
        return Err(format!(
            "particle point {j} at {:?} is not a mesh node",
            particle.points[j]
        ));
    }
    let mut vertices: Vec<Point> = particle.points.clone();
    let mut new_index = vec![u32::MAX; msh.nodes.len()];
    for (i, &j) in particle_of.iter().enumerate() {
        if j != u32::MAX {
            new_index[i] = j;
        }
    }
    let (lo, hi) = (domain.min(), domain.max());
    let (cells, subdomains) = read_cells(msh, &node_index, &mut new_index, |i| {
        let mut p = msh.nodes[i].1;
        for a in 0..3 {
            if (p[a] - lo[a]).abs() < tol {
                p[a] = lo[a];
            } else if (p[a] - hi[a]).abs() < tol {
                p[a] = hi[a];
            }
        }
        vertices.push(p);
        Ok((vertices.len() - 1) as u32)
    })?;
    Ok(TetMesh::new(*domain, vertices, cells, subdomains))
}

/// The tetrahedra of `msh` as cells and subdomains. `index[i]` is the vertex of
/// node `i` of `msh.nodes` (`node_index` maps tags to `i`), or `u32::MAX` until
/// `new_vertex(i)` makes one at its first use.
pub(super) fn read_cells(
    msh: &Msh,
    node_index: &HashMap<u64, usize>,
    index: &mut [u32],
    mut new_vertex: impl FnMut(usize) -> Result<u32, String>,
) -> Result<(Vec<[u32; 4]>, Vec<Subdomain>), String> {
    let mut cells = Vec::with_capacity(msh.tets.len());
    let mut subdomains = Vec::with_capacity(msh.tets.len());
    for (tags, physical) in &msh.tets {
        let subdomain = match *physical {
            MATRIX_VOLUME => Subdomain::Matrix,
            PARTICLE_VOLUME => Subdomain::Particle,
            other => return Err(format!("tetrahedron {tags:?} has physical tag {other}")),
        };
        let mut cell = [0u32; 4];
        for (c, tag) in cell.iter_mut().zip(tags) {
            let &i = node_index
                .get(tag)
                .ok_or_else(|| format!("tetrahedron refers to missing node {tag}"))?;
            if index[i] == u32::MAX {
                index[i] = new_vertex(i)?;
            }
            *c = index[i];
        }
        cells.push(cell);
        subdomains.push(subdomain);
    }
    if cells.is_empty() {
        return Err("no tetrahedra".into());
    }
    Ok((cells, subdomains))
}

fn write_file(path: &Path, text: &str) -> Result<(), MeshError> {
    std::fs::write(path, text).map_err(|source| MeshError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// The directory gmsh works in: the caller's (kept) or a fresh scratch directory
/// (removed on drop).
pub(super) struct WorkDir {
    path: PathBuf,
    remove: bool,
}

impl WorkDir {
    pub(super) fn new(keep: Option<&Path>) -> Result<Self, MeshError> {
        if let Some(dir) = keep {
            std::fs::create_dir_all(dir).map_err(|source| MeshError::Io {
                path: dir.to_path_buf(),
                source,
            })?;
            return Ok(WorkDir {
                path: dir.to_path_buf(),
                remove: false,
            });
        }
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        loop {
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            let path =
                std::env::temp_dir().join(format!("softbead-gmsh-{}-{n}", std::process::id()));
            match std::fs::create_dir(&path) {
                Ok(()) => return Ok(WorkDir { path, remove: true }),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(source) => return Err(MeshError::Io { path, source }),
            }
        }
    }

    pub(super) fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for WorkDir {
    fn drop(&mut self) {
        if self.remove {
            // Best effort: a leftover scratch directory is harmless.
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::periodic::PeriodicMap;
    use crate::mesh::quality::quality_report;
    use crate::mesh::{norm, signed_volume, sub, FaceTag};
    use std::f64::consts::PI;

    /// Meshes or fails with gmsh's own message (e.g. "install it with apt-get install gmsh").
    fn mesh_or_explain(domain: &BoxDomain, particle: &SurfaceMesh, sizes: &MeshSizes) -> TetMesh {
        let start = std::time::Instant::now();
        let mesh = Gmsh::default()
            .mesh(domain, particle, sizes)
            .unwrap_or_else(|e| panic!("{e}"));
        println!(
            "{} vertices, {} cells ({} matrix, {} particle), meshed in {:.2?}",
            mesh.num_vertices(),
            mesh.num_cells(),
            mesh.num_cells_per_subdomain()[0],
            mesh.num_cells_per_subdomain()[1],
            start.elapsed()
        );
        mesh
    }

    fn centroid(p: [Point; 4]) -> Point {
        [0, 1, 2].map(|a| 0.25 * (p[0][a] + p[1][a] + p[2][a] + p[3][a]))
    }

    /// The checks shared by all gmsh tests; `inside` tells whether a point is in the
    /// exact (smooth) particle, `depth` is the polyhedron's largest sagitta.
    fn check_mesh(mesh: &TetMesh, particle: &SurfaceMesh, inside: impl Fn(Point) -> f64) {
        // verify_mesh already ran inside `mesh`; run it again to exercise it on success.
        let periodic = verify_mesh(mesh, particle).unwrap();
        assert!(periodic.num_slaves() > 0);
        let report = quality_report(mesh);
        println!("{report}");
        assert!(report.min_radius_ratio > 0.1, "{report}");
        assert!(report.min_dihedral_deg > 5.0, "{report}");
        // Particle cells lie inside, matrix cells outside (`inside` < 0 means inside).
        for c in 0..mesh.num_cells() {
            let x = centroid(mesh.cell_points(c));
            match mesh.cell_subdomain[c] {
                Subdomain::Particle => assert!(inside(x) < 0.0, "particle cell {c} at {x:?}"),
                Subdomain::Matrix => assert!(inside(x) > -0.02, "matrix cell {c} at {x:?}"),
            }
        }
        // Boundary faces are tagged and opposite faces have equal counts.
        let faces = mesh.tagged_faces();
        let count = |t| faces.iter().filter(|f| f.tag == t).count();
        assert_eq!(count(FaceTag::Interface), particle.num_triangles());
        assert_eq!(count(FaceTag::XMin), count(FaceTag::XMax));
        assert_eq!(count(FaceTag::ZMin), count(FaceTag::ZMax));
        assert!(count(FaceTag::LowerWall) > 0 && count(FaceTag::UpperWall) > 0);
    }

    fn sphere_test(domain: BoxDomain, centre: Point) -> TetMesh {
        let sizes = MeshSizes::default();
        let particle = SurfaceMesh::sphere(centre, 1.0, sizes.at_particle).unwrap();
        let mesh = mesh_or_explain(&domain, &particle, &sizes);
        check_mesh(&mesh, &particle, |x| norm(sub(x, centre)) - 1.0);
        let volume: f64 = (0..mesh.num_cells())
            .filter(|&c| mesh.cell_subdomain[c] == Subdomain::Particle)
            .map(|c| {
                let p = mesh.cell_points(c);
                signed_volume(p[0], p[1], p[2], p[3])
            })
            .sum();
        assert!((volume / (4.0 * PI / 3.0) - 1.0).abs() < 0.01, "{volume}");
        mesh
    }

    #[test]
    fn centred_sphere_confinement_half() {
        let domain = BoxDomain::new(8.0, 4.0, 8.0);
        let mesh = sphere_test(domain, [0.0; 3]);
        // Sizes follow the field: edges near the particle ≈ at_particle, far ≈ far.
        let sizes = MeshSizes::default();
        let mut near = (0.0, 0usize);
        let mut far = (0.0, 0usize);
        for c in 0..mesh.num_cells() {
            let p = mesh.cell_points(c);
            let d = norm(centroid(p)) - 1.0;
            let mean_edge = crate::mesh::TET_EDGES
                .iter()
                .map(|[a, b]| norm(sub(p[*a], p[*b])))
                .sum::<f64>()
                / 6.0;
            if d.abs() < 0.1 {
                near = (near.0 + mean_edge, near.1 + 1);
            } else if d > sizes.grading_distance + 0.3 {
                far = (far.0 + mean_edge, far.1 + 1);
            }
        }
        let (near, far) = (near.0 / near.1 as f64, far.0 / far.1 as f64);
        println!("mean edge near the particle {near:.3}, far from it {far:.3}");
        assert!((near / sizes.at_particle - 1.0).abs() < 0.2, "{near}");
        assert!((far / sizes.far - 1.0).abs() < 0.2, "{far}");
    }

    #[test]
    fn off_centre_sphere_near_wall_confinement_0_7() {
        // H = 2/0.7 ≈ 2.857: the sphere at y = 0.3 leaves a gap of ≈ 0.129 < at_particle.
        let domain = BoxDomain::new(8.0, 2.0 / 0.7, 8.0);
        sphere_test(domain, [0.0, 0.3, 0.0]);
    }

    #[test]
    fn shifted_box_and_particle() {
        let mut domain = BoxDomain::new(6.0, 4.0, 5.0);
        domain.centre_xz = [10.25, -3.5];
        let mesh = sphere_test(domain, [10.5, -0.4, -3.75]);
        PeriodicMap::new(&mesh).unwrap();
    }

    #[test]
    fn sphere_near_periodic_corner() {
        // Close to x = +Lx/2 and z = −Lz/2: the partner faces x = −Lx/2 and z = +Lz/2
        // must be refined by the particle's periodic images.
        let domain = BoxDomain::new(8.0, 4.0, 8.0);
        sphere_test(domain, [4.0 - 1.05, 0.0, -4.0 + 1.05]);
    }

    #[test]
    fn stretched_particle_needs_delaunay_surface() {
        // Semi-axes 2.5, 0.5, 0.8: the stretched icosphere is no longer Delaunay on
        // the surface, and the volume mesh gets slivers with four surface vertices;
        // flipping the surface edges first removes them.
        let sizes = MeshSizes::default();
        let mut particle = SurfaceMesh::sphere([0.0; 3], 1.0, sizes.at_particle).unwrap();
        let (c, s) = (0.6_f64.cos(), 0.6_f64.sin());
        particle.map_points(|p| {
            let q = [2.5 * p[0], 0.5 * p[1], 0.8 * p[2]];
            [c * q[0] - s * q[1], s * q[0] + c * q[1], q[2]]
        });
        let domain = BoxDomain::new(8.0, 4.0, 8.0);
        let before = quality_report(&mesh_or_explain(&domain, &particle, &sizes));
        let flips = particle.flip_to_delaunay(10.0);
        let after = mesh_or_explain(&domain, &particle, &sizes);
        let report = quality_report(&after);
        println!("before {flips} flips:\n{before}\nafter:\n{report}");
        assert!(before.min_radius_ratio < 0.01);
        assert!(report.min_radius_ratio > 0.1, "{report}");
    }

    #[test]
    fn deformed_particle_meshes() {
        // An ellipsoid-like shape (semi-axes 1.4, 0.75, 0.95 turned by 30° in the
        // shear plane) with the sphere's connectivity, as after ALE motion.
        let sizes = MeshSizes::default();
        let mut particle = SurfaceMesh::sphere([0.0; 3], 1.0, sizes.at_particle).unwrap();
        let (axes, angle) = ([1.4, 0.75, 0.95], 30.0_f64.to_radians());
        let (c, s) = (angle.cos(), angle.sin());
        particle.map_points(|p| {
            let q = [axes[0] * p[0], axes[1] * p[1], axes[2] * p[2]];
            [c * q[0] - s * q[1] + 0.2, s * q[0] + c * q[1] - 0.1, q[2]]
        });
        let domain = BoxDomain::new(8.0, 4.0, 8.0);
        let mesh = mesh_or_explain(&domain, &particle, &sizes);
        check_mesh(&mesh, &particle, |x| {
            let (x0, y0) = (x[0] - 0.2, x[1] + 0.1);
            let q = [c * x0 + s * y0, -s * x0 + c * y0, x[2]];
            let r2: f64 = (0..3).map(|a| (q[a] / axes[a]).powi(2)).sum();
            r2.sqrt() - 1.0
        });
    }

    #[test]
    fn bad_input_is_refused_before_running_gmsh() {
        let sizes = MeshSizes::default();
        // Confinement 0.7 leaves no room for the sphere at y = 0.6.
        let domain = BoxDomain::new(8.0, 2.0 / 0.7, 8.0);
        let particle = SurfaceMesh::sphere([0.0, 0.6, 0.0], 1.0, 0.3).unwrap();
        let nowhere = Gmsh {
            program: "/nonexistent/gmsh".into(),
            ..Gmsh::default()
        };
        assert!(matches!(
            nowhere.mesh(&domain, &particle, &sizes),
            Err(MeshError::ParticleOutsideBox { .. })
        ));
        let mut open = SurfaceMesh::sphere([0.0; 3], 1.0, 0.3).unwrap();
        open.triangles.pop();
        assert!(matches!(
            nowhere.mesh(&domain, &open, &sizes),
            Err(MeshError::SurfaceNotClosed(_))
        ));
        let good = SurfaceMesh::sphere([0.0; 3], 1.0, 0.3).unwrap();
        let err = nowhere.mesh(&domain, &good, &sizes).unwrap_err();
        assert!(matches!(err, MeshError::ProgramNotFound { .. }), "{err}");
        assert!(err.to_string().contains("apt-get install gmsh"), "{err}");
    }

    #[test]
    fn versions_are_read_and_old_ones_refused() {
        assert_eq!(parse_version("4.8.4"), Some((4, 8)));
        assert_eq!(parse_version("4.11.1-git-1a2b\n"), Some((4, 11)));
        assert_eq!(parse_version("gmsh 3.0.6"), Some((3, 0)));
        assert_eq!(parse_version("not a version"), None);
        assert!((4, 11) >= MIN_GMSH_VERSION && (4, 7) < MIN_GMSH_VERSION);
        let version = Gmsh::default().check_version().expect("gmsh is installed");
        assert!(parse_version(&version).is_some(), "{version}");
        let missing = Gmsh {
            program: PathBuf::from("/nonexistent/gmsh"),
            ..Gmsh::default()
        };
        assert!(matches!(
            missing.check_version(),
            Err(MeshError::ProgramNotFound { .. })
        ));
    }

    #[test]
    fn output_tail_keeps_errors_and_last_lines() {
        let out: String = (0..30).map(|i| format!("Info    : line {i}\n")).collect();
        let err = "Error   : PLC Error: A segment and a facet intersect\n";
        let tail = output_tail(format!("{err}{out}").as_bytes(), b"");
        assert!(tail.starts_with("Error   : PLC"), "{tail}");
        assert!(
            tail.ends_with("line 29") && !tail.contains("line 3\n"),
            "{tail}"
        );
    }

    #[test]
    fn gmsh_failure_reports_its_output() {
        // `false` is a "mesher" that fails silently; `true` one that writes nothing.
        let domain = BoxDomain::new(8.0, 4.0, 8.0);
        let particle = SurfaceMesh::sphere([0.0; 3], 1.0, 0.3).unwrap();
        let sizes = MeshSizes::default();
        for program in ["false", "true"] {
            let m = Gmsh {
                program: program.into(),
                ..Gmsh::default()
            };
            let err = m.mesh(&domain, &particle, &sizes).unwrap_err();
            assert!(matches!(err, MeshError::MesherFailed { .. }), "{err}");
        }
    }

    #[test]
    fn kept_files_are_left_in_place() {
        let dir = std::env::temp_dir().join(format!("softbead-gmsh-keep-{}", std::process::id()));
        let sizes = MeshSizes {
            at_particle: 0.3,
            far: 1.0,
            grading_distance: 1.0,
        };
        let domain = BoxDomain::new(4.0, 3.0, 4.0);
        let particle = SurfaceMesh::sphere([0.0; 3], 1.0, 0.3).unwrap();
        let m = Gmsh {
            keep_files: Some(dir.clone()),
            ..Gmsh::default()
        };
        let mesh = m
            .mesh(&domain, &particle, &sizes)
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(mesh.num_cells() > 0);
        for f in [GEO_FILE, SURFACE_FILE, OUTPUT_FILE] {
            assert!(dir.join(f).exists(), "{f}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn surface_file_round_trips_exactly() {
        let mut particle = SurfaceMesh::sphere([0.1, 0.2, 0.3], 1.0, 0.4).unwrap();
        particle.points[0][0] += 1e-13;
        let msh = parse_msh22(&surface_msh(&particle, &[])).unwrap();
        assert_eq!(msh.nodes.len(), particle.num_points());
        for ((tag, p), (i, q)) in msh.nodes.iter().zip(particle.points.iter().enumerate()) {
            assert_eq!(*tag as usize, i + 1);
            assert_eq!(p, q);
        }
        assert_eq!(msh.triangles.len(), particle.num_triangles());
        assert_eq!(msh.triangles[0].1, PARTICLE_SURFACE as i64);
    }

    #[test]
    fn malformed_msh_is_refused() {
        let ok = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$PhysicalNames\n1\n3 1 \"m\"\n$EndPhysicalNames\n\
                  $Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n$EndNodes\n\
                  $Elements\n2\n1 15 2 0 1 1\n2 4 2 1 1 1 2 3 4\n$EndElements\n";
        let msh = parse_msh22(ok).unwrap();
        assert_eq!((msh.nodes.len(), msh.tets.len()), (4, 1));
        assert_eq!(msh.tets[0], ([1, 2, 3, 4], 1));
        let cases = [
            (ok.replace("2.2 0 8", "4.1 0 8"), 2),
            (ok.replace("2.2 0 8", "2.2 1 8"), 2),
            (ok.replace("2 1 0 0", "2 1 zero 0"), 11),
            (ok.replace("2 4 2 1 1 1 2 3 4", "2 4 2 1 1 1 2 3"), 18),
            (ok.replace("2 4 2 1 1 1 2 3 4", "2 5 2 1 1 1 2 3 4"), 18),
            (ok.replace("$EndNodes", ""), 0),
            (ok.replace("$EndPhysicalNames\n", ""), 4),
        ];
        for (text, line) in cases {
            let (l, reason) = parse_msh22(&text).unwrap_err();
            println!("line {l}: {reason}");
            if line > 0 {
                assert_eq!(l, line, "{reason}");
            }
        }
        assert!(parse_msh22("").is_err());
    }
}
