//! The errors of mesh generation ([`MeshError`]) and of a particle surface
//! that is not closed ([`SurfaceError`]), apart from the mesher and the
//! surface so that neither needs the other's file for them (re-exported as
//! `mesher::MeshError` and `surface::SurfaceError`).

use super::periodic::PeriodicError;
use super::{FaceTag, Point};
use std::path::PathBuf;

/// Everything that can go wrong while generating a mesh.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// A parameter is out of range.
    #[error("parameter `{name}` = {value} is out of range: expected {expected}")]
    InvalidParameter {
        /// Which parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        expected: &'static str,
    },
    /// The external mesher program is not installed.
    #[error("mesher program `{}` not found; install it with `apt-get install {package}`", program.display())]
    ProgramNotFound {
        /// The program that was run.
        program: PathBuf,
        /// The Debian package providing it.
        package: &'static str,
    },
    /// The external mesher is older than the oldest version this code works
    /// with (or does not report a version).
    #[error(
        "mesher program `{}` reports version {found:?}, but softbead needs {package} {required} \
         or newer; install it (`apt-get install {package}` on Debian 12, Ubuntu 22.04 or later, \
         or a release from https://gmsh.info) and put it first on PATH",
        program.display()
    )]
    ProgramTooOld {
        /// The program that was run.
        program: PathBuf,
        /// What it reported as its version.
        found: String,
        /// The oldest version that works.
        required: &'static str,
        /// The Debian package providing it.
        package: &'static str,
    },
    /// The external mesher ran but failed.
    #[error("`{}` failed ({status}); last lines of its output:\n{output_tail}", program.display())]
    MesherFailed {
        /// The program that was run.
        program: PathBuf,
        /// Its exit status.
        status: String,
        /// The error lines and the last lines of its standard output and error.
        output_tail: String,
    },
    /// Reading or writing a mesher file failed.
    #[error("I/O error on {}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The mesher's output could not be parsed.
    #[error("cannot read mesher output {}, line {line}: {reason}", path.display())]
    OutputUnreadable {
        /// The output file.
        path: PathBuf,
        /// 1-based line number (0 if not line-specific).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// The particle surface is not a closed, outward-oriented surface.
    #[error("particle surface is not closed: {0}")]
    SurfaceNotClosed(#[from] SurfaceError),
    /// A particle surface point lies outside the box.
    #[error("particle surface point {vertex} at {point:?} lies outside the box {min:?}..{max:?}")]
    ParticleOutsideBox {
        /// The surface point.
        vertex: usize,
        /// Its coordinates.
        point: Point,
        /// Lower box corner.
        min: Point,
        /// Upper box corner.
        max: Point,
    },
    /// The particle comes too close to a wall or periodic face.
    #[error("particle surface point {vertex} is {gap:.3e} from the {face:?} face; at least {required:.3e} is needed (MIN_GAP_FRACTION · at_particle)")]
    ParticleTooClose {
        /// The face.
        face: FaceTag,
        /// The closest surface point.
        vertex: usize,
        /// Its distance from the face.
        gap: f64,
        /// The smallest allowed distance.
        required: f64,
    },
    /// Opposite periodic faces are not triangulated identically.
    #[error("periodic faces do not match: {0}")]
    PeriodicUnmatched(#[from] PeriodicError),
    /// The volume mesh does not honour the particle surface.
    #[error(
        "mesh does not conform to the particle surface: triangle {triangle} {vertices:?}: {reason}"
    )]
    NotConforming {
        /// Index of the particle triangle (or of the offending face's first match).
        triangle: usize,
        /// Its vertices (mesh numbering).
        vertices: [u32; 3],
        /// What is wrong.
        reason: &'static str,
    },
    /// The surface given to the point-symmetric mesher is not point-symmetric about
    /// the box centre, or not cut by the plane `x = c_x` along its edges.
    #[error("the particle surface cannot be meshed point-symmetrically: {0}")]
    NotPointSymmetric(String),
    /// The mesh is inconsistent: inverted cells, holes, faces off the box, volume defects.
    #[error("invalid mesh: {reason}")]
    InvalidMesh {
        /// What is wrong, and where.
        reason: String,
    },
    /// Some cell's quality is below the threshold.
    #[error("mesh quality too low: cell {cell} at {centroid:?} has radius ratio {radius_ratio:.4} < {threshold}")]
    LowQuality {
        /// The worst radius ratio.
        radius_ratio: f64,
        /// The required minimum.
        threshold: f64,
        /// The worst cell.
        cell: usize,
        /// Its centroid.
        centroid: Point,
    },
}

/// Why a triangulation is not a closed, consistently oriented surface.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SurfaceError {
    /// The surface has no triangles.
    #[error("the surface has no triangles")]
    Empty,
    /// A triangle refers to a point that does not exist.
    #[error(
        "triangle {triangle} refers to point {vertex}, but there are only {num_points} points"
    )]
    IndexOutOfRange {
        /// The offending triangle.
        triangle: usize,
        /// The index it holds.
        vertex: u32,
        /// Number of points.
        num_points: usize,
    },
    /// A triangle uses the same point twice.
    #[error("triangle {triangle} {vertices:?} repeats a vertex")]
    DegenerateTriangle {
        /// The offending triangle.
        triangle: usize,
        /// Its vertices.
        vertices: [u32; 3],
    },
    /// An edge belongs to one triangle only: the surface has a hole.
    #[error("edge {edge:?} belongs to only one triangle: the surface has a hole")]
    OpenEdge {
        /// The edge's end points.
        edge: [u32; 2],
    },
    /// An edge belongs to more than two triangles.
    #[error("edge {edge:?} belongs to {count} triangles: the surface is not a manifold")]
    NonManifoldEdge {
        /// The edge's end points.
        edge: [u32; 2],
        /// How many triangles use it.
        count: usize,
    },
    /// Two triangles traverse a shared edge in the same direction.
    #[error("the two triangles at edge {edge:?} are oriented inconsistently")]
    InconsistentOrientation {
        /// The edge's end points.
        edge: [u32; 2],
    },
    /// The surface is closed but encloses a negative volume: normals point inwards.
    #[error("the surface encloses a non-positive volume {volume}: its normals point inwards")]
    InwardNormals {
        /// The signed enclosed volume.
        volume: f64,
    },
}
