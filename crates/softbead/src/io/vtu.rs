//! VTU (VTK XML unstructured grid) and PVD writers for quadratic tetrahedra.
//!
//! The volume is written as `VTK_QUADRATIC_TETRA` (type 24) cells, whose ten nodes
//! VTK orders as vertices 0–3, then the edges (0,1), (1,2), (2,0), (0,3), (1,3),
//! (2,3) — the internal P2 order drawn in [`crate::mesh`], so a cell's nodes are
//! written as stored. The particle surface is written as `VTK_QUADRATIC_TRIANGLE`
//! (type 22) cells, nodes in [`QuadraticMesh::face_nodes`] order (vertices, then the
//! edges (0,1), (1,2), (2,0)), normals (right-hand rule) out of the particle.
//!
//! Pressure and stresses jump across the particle surface, while being continuous
//! within each subdomain. So the output points are (node, subdomain) pairs: every
//! P2 node once, plus a particle-side copy of each node shared by both subdomains;
//! a cell references the copies of its own subdomain, and ParaView interpolates
//! each side's field without smearing the jump. The layout ([`VtuMesh`]) depends
//! on topology only and is built once per remesh; the coordinates are read from the
//! [`QuadraticMesh`] at every write.
//!
//! Format: `version="1.0"`, `header_type="UInt64"`, little endian, every array
//! inline as `format="binary"`: base64 of one stream made of the UInt64 byte count
//! and the values. Points are Float64, connectivity and offsets Int64.
//! ParaView reads multi-component point data as vectors (3 components),
//! symmetric tensors (6: xx, yy, zz, xy, yz, xz) or tensors (9, row major).

use super::base64::Base64Writer;
use super::push_shortest;
use crate::mesh::{Point, QuadraticMesh, Subdomain, TaggedFace};
use std::io::{self, Write};

/// VTK cell type of the ten-node tetrahedron.
pub const VTK_QUADRATIC_TETRA: u8 = 24;
/// VTK cell type of the six-node triangle.
pub const VTK_QUADRATIC_TRIANGLE: u8 = 22;

/// Name of the cell array that every volume file carries (0 matrix, 1 particle).
pub const SUBDOMAIN_FIELD: &str = "subdomain";

/// The output layout of a volume mesh: the output points as (node, subdomain)
/// pairs and each cell's ten output points. Depends on topology only.
///
/// Output point `p < num_nodes` is P2 node `p` (on the matrix side where the node
/// touches the matrix); the points after them are the particle-side copies of the
/// nodes shared by both subdomains, in increasing node order.
#[derive(Clone, Debug)]
pub struct VtuMesh {
    num_nodes: usize,
    points: Vec<(u32, Subdomain)>,
    connectivity: Vec<[u32; 10]>,
    cell_subdomain: Vec<u8>,
}

impl VtuMesh {
    /// The layout of `mesh`, duplicating the nodes shared by both subdomains.
    pub fn new(mesh: &QuadraticMesh) -> Self {
        let num_nodes = mesh.num_nodes();
        assert!(
            num_nodes <= u32::MAX as usize / 2,
            "mesh too large for u32 point ids"
        );
        // Bit s set: the node belongs to a cell of subdomain s.
        let mut used = vec![0u8; num_nodes];
        for (nodes, s) in mesh.cell_nodes.iter().zip(&mesh.linear.cell_subdomain) {
            for &n in nodes {
                used[n as usize] |= 1 << s.index();
            }
        }
        const MATRIX: u8 = 1 << Subdomain::Matrix as u8;
        const PARTICLE: u8 = 1 << Subdomain::Particle as u8;
        let mut points: Vec<(u32, Subdomain)> = used
            .iter()
            .enumerate()
            .map(|(n, &u)| {
                let side = if u == PARTICLE {
                    Subdomain::Particle
                } else {
                    Subdomain::Matrix
                };
                (n as u32, side)
            })
            .collect();
        let mut particle_copy = vec![u32::MAX; num_nodes];
        for (n, &u) in used.iter().enumerate() {
            if u == MATRIX | PARTICLE {
                particle_copy[n] = points.len() as u32;
                points.push((n as u32, Subdomain::Particle));
            }
        }
        let connectivity = mesh
            .cell_nodes
            .iter()
            .zip(&mesh.linear.cell_subdomain)
            .map(|(nodes, s)| match s {
                Subdomain::Matrix => *nodes,
                Subdomain::Particle => nodes.map(|n| {
                    let copy = particle_copy[n as usize];
                    if copy == u32::MAX {
                        n
                    } else {
                        copy
                    }
                }),
            })
            .collect();
        let cell_subdomain = mesh
            .linear
            .cell_subdomain
            .iter()
            .map(|s| *s as u8)
            .collect();
        VtuMesh {
            num_nodes,
            points,
            connectivity,
            cell_subdomain,
        }
    }

    /// Number of P2 nodes of the mesh this layout was built from.
    pub fn num_nodes(&self) -> usize {
        self.num_nodes
    }

    /// Number of output points (nodes plus particle-side copies).
    pub fn num_points(&self) -> usize {
        self.points.len()
    }

    /// Number of particle-side copies (nodes shared by both subdomains).
    pub fn num_copies(&self) -> usize {
        self.points.len() - self.num_nodes
    }

    /// Number of cells.
    pub fn num_cells(&self) -> usize {
        self.connectivity.len()
    }

    /// The (node, subdomain) pair of every output point.
    pub fn points(&self) -> &[(u32, Subdomain)] {
        &self.points
    }

    /// The ten output points of every cell, VTK order.
    pub fn connectivity(&self) -> &[[u32; 10]] {
        &self.connectivity
    }

    fn check(&self, mesh: &QuadraticMesh) {
        assert!(
            mesh.num_nodes() == self.num_nodes && mesh.num_cells() == self.num_cells(),
            "VtuMesh built for {} nodes / {} cells, mesh has {} / {}: rebuild it after a remesh",
            self.num_nodes,
            self.num_cells(),
            mesh.num_nodes(),
            mesh.num_cells()
        );
    }
}

/// One named array, `num_components` values per point or cell, interleaved.
#[derive(Clone, Debug)]
struct Field {
    name: String,
    num_components: usize,
    values: Vec<f64>,
}

/// Fields evaluated into output buffers, shared by both writers.
#[derive(Clone, Debug, Default)]
struct Fields {
    time: Option<f64>,
    point: Vec<Field>,
    cell: Vec<Field>,
}

impl Fields {
    fn add(list: &mut Vec<Field>, name: &str, num_components: usize, values: Vec<f64>) {
        assert!(num_components >= 1, "field {name:?} has no components");
        assert!(
            list.iter().all(|f| f.name != name) && name != SUBDOMAIN_FIELD,
            "field name {name:?} used twice"
        );
        list.push(Field {
            name: name.to_owned(),
            num_components,
            values,
        });
    }

    fn cell_field(&mut self, name: &str, num_components: usize, values: &[f64], n: usize) {
        assert_eq!(
            values.len(),
            n * num_components,
            "cell field {name:?}: {} values for {n} cells × {num_components} components",
            values.len()
        );
        Fields::add(&mut self.cell, name, num_components, values.to_vec());
    }
}

/// Writes one volume file: a [`VtuMesh`] layout, the current coordinates, and the
/// fields added by the builder methods (each evaluated at once into a buffer).
///
/// ```no_run
/// # use softbead::{io::vtu::{VtuMesh, VtuWriter}, mesh::{QuadraticMesh, Subdomain}};
/// # fn demo(mesh: &QuadraticMesh, u: &[[f64; 3]], p: &dyn Fn(u32, Subdomain) -> f64) {
/// let layout = VtuMesh::new(mesh); // once per remesh
/// let mut out = Vec::new();
/// VtuWriter::new(&layout, mesh)
///     .time(0.5)
///     .point_field("velocity", |n| u[n as usize])
///     .point_field_by_subdomain("pressure", |n, s| [p(n, s)])
///     .write(&mut out)
///     .unwrap();
/// # }
/// ```
pub struct VtuWriter<'a> {
    layout: &'a VtuMesh,
    mesh: &'a QuadraticMesh,
    fields: Fields,
}

impl<'a> VtuWriter<'a> {
    /// A writer for `mesh`, whose topology `layout` was built from.
    pub fn new(layout: &'a VtuMesh, mesh: &'a QuadraticMesh) -> Self {
        layout.check(mesh);
        VtuWriter {
            layout,
            mesh,
            fields: Fields::default(),
        }
    }

    /// Stores the simulation time as the `TimeValue` field data.
    pub fn time(&mut self, t: f64) -> &mut Self {
        self.fields.time = Some(t);
        self
    }

    /// A field continuous across the interface, given per P2 node: `value(node)` is
    /// called once per node; a particle-side copy gets its node's value.
    pub fn point_field<const N: usize>(
        &mut self,
        name: &str,
        mut value: impl FnMut(u32) -> [f64; N],
    ) -> &mut Self {
        let num_nodes = self.layout.num_nodes;
        let mut values = Vec::with_capacity(self.layout.num_points() * N);
        for n in 0..num_nodes {
            values.extend_from_slice(&value(n as u32));
        }
        for &(n, _) in &self.layout.points[num_nodes..] {
            let n = n as usize;
            values.extend_from_within(n * N..(n + 1) * N);
        }
        Fields::add(&mut self.fields.point, name, N, values);
        self
    }

    /// A field that may jump across the interface: `value(node, subdomain)` is called
    /// once per output point, i.e. twice (once per side) for a shared node.
    pub fn point_field_by_subdomain<const N: usize>(
        &mut self,
        name: &str,
        mut value: impl FnMut(u32, Subdomain) -> [f64; N],
    ) -> &mut Self {
        let mut values = Vec::with_capacity(self.layout.num_points() * N);
        for &(n, s) in &self.layout.points {
            values.extend_from_slice(&value(n, s));
        }
        Fields::add(&mut self.fields.point, name, N, values);
        self
    }

    /// A cell field: `num_components` interleaved values per cell.
    pub fn cell_field(&mut self, name: &str, num_components: usize, values: &[f64]) -> &mut Self {
        self.fields
            .cell_field(name, num_components, values, self.layout.num_cells());
        self
    }

    /// Writes the file (always with the `subdomain` cell field).
    pub fn write<W: Write + ?Sized>(&self, w: &mut W) -> io::Result<()> {
        let layout = self.layout;
        let grid = Grid {
            num_points: layout.num_points(),
            cell_type: VTK_QUADRATIC_TETRA,
            nodes_per_cell: 10,
            connectivity: layout.connectivity.as_flattened(),
            subdomain: Some(&layout.cell_subdomain),
        };
        grid.write(w, &self.fields, |p| self.mesh.node(layout.points[p].0))
    }
}

/// The output layout of a surface made of mesh faces (by default the particle
/// surface): its distinct P2 nodes and six output points per face.
#[derive(Clone, Debug)]
pub struct VtuSurface {
    num_nodes: usize,
    nodes: Vec<u32>,
    connectivity: Vec<[u32; 6]>,
    face_cells: Vec<u32>,
}

impl VtuSurface {
    /// The particle surface of `mesh` (faces oriented out of the particle).
    pub fn interface(mesh: &QuadraticMesh) -> Self {
        VtuSurface::from_faces(mesh, &mesh.interface_faces())
    }

    /// Any set of faces of `mesh`, in the given order and orientation.
    pub fn from_faces(mesh: &QuadraticMesh, faces: &[TaggedFace]) -> Self {
        let num_nodes = mesh.num_nodes();
        let face_nodes: Vec<[u32; 6]> = faces.iter().map(|f| mesh.face_nodes(f)).collect();
        let mut local = vec![u32::MAX; num_nodes];
        for f in &face_nodes {
            for &n in f {
                local[n as usize] = 0;
            }
        }
        let mut nodes = Vec::new();
        for (n, slot) in local.iter_mut().enumerate() {
            if *slot == 0 {
                *slot = nodes.len() as u32;
                nodes.push(n as u32);
            }
        }
        let connectivity = face_nodes
            .iter()
            .map(|f| f.map(|n| local[n as usize]))
            .collect();
        let face_cells = faces.iter().map(|f| f.cell).collect();
        VtuSurface {
            num_nodes,
            nodes,
            connectivity,
            face_cells,
        }
    }

    /// Number of output points (distinct nodes of the faces).
    pub fn num_points(&self) -> usize {
        self.nodes.len()
    }

    /// Number of faces.
    pub fn num_faces(&self) -> usize {
        self.connectivity.len()
    }

    /// The P2 node of every output point, increasing.
    pub fn nodes(&self) -> &[u32] {
        &self.nodes
    }

    /// The six output points of every face, VTK quadratic-triangle order.
    pub fn connectivity(&self) -> &[[u32; 6]] {
        &self.connectivity
    }

    /// The cell owning each face (for the interface: the particle cell), e.g. to
    /// evaluate one-sided surface quantities.
    pub fn face_cells(&self) -> &[u32] {
        &self.face_cells
    }
}

/// Writes one surface file from a [`VtuSurface`] layout and the current coordinates.
pub struct SurfaceWriter<'a> {
    layout: &'a VtuSurface,
    mesh: &'a QuadraticMesh,
    fields: Fields,
}

impl<'a> SurfaceWriter<'a> {
    /// A writer for `mesh`, whose topology `layout` was built from.
    pub fn new(layout: &'a VtuSurface, mesh: &'a QuadraticMesh) -> Self {
        assert_eq!(
            layout.num_nodes,
            mesh.num_nodes(),
            "VtuSurface built for another mesh: rebuild it after a remesh"
        );
        SurfaceWriter {
            layout,
            mesh,
            fields: Fields::default(),
        }
    }

    /// Stores the simulation time as the `TimeValue` field data.
    pub fn time(&mut self, t: f64) -> &mut Self {
        self.fields.time = Some(t);
        self
    }

    /// A point field: `value(node)` is called once per surface node. For a field that
    /// jumps across the surface, the caller picks the side.
    pub fn point_field<const N: usize>(
        &mut self,
        name: &str,
        mut value: impl FnMut(u32) -> [f64; N],
    ) -> &mut Self {
        let mut values = Vec::with_capacity(self.layout.num_points() * N);
        for &n in &self.layout.nodes {
            values.extend_from_slice(&value(n));
        }
        Fields::add(&mut self.fields.point, name, N, values);
        self
    }

    /// A face field: `num_components` interleaved values per face.
    pub fn cell_field(&mut self, name: &str, num_components: usize, values: &[f64]) -> &mut Self {
        self.fields
            .cell_field(name, num_components, values, self.layout.num_faces());
        self
    }

    /// Writes the file.
    pub fn write<W: Write + ?Sized>(&self, w: &mut W) -> io::Result<()> {
        let layout = self.layout;
        let grid = Grid {
            num_points: layout.num_points(),
            cell_type: VTK_QUADRATIC_TRIANGLE,
            nodes_per_cell: 6,
            connectivity: layout.connectivity.as_flattened(),
            subdomain: None,
        };
        grid.write(w, &self.fields, |p| self.mesh.node(layout.nodes[p]))
    }
}

/// What both writers hand to the XML writer.
struct Grid<'g> {
    num_points: usize,
    cell_type: u8,
    nodes_per_cell: usize,
    connectivity: &'g [u32],
    subdomain: Option<&'g [u8]>,
}

impl Grid<'_> {
    fn write<W: Write + ?Sized>(
        &self,
        w: &mut W,
        fields: &Fields,
        point: impl Fn(usize) -> Point,
    ) -> io::Result<()> {
        let num_cells = self.connectivity.len() / self.nodes_per_cell;
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" \
             header_type=\"UInt64\">"
        )?;
        writeln!(w, "  <UnstructuredGrid>")?;
        if let Some(t) = fields.time {
            writeln!(w, "    <FieldData>")?;
            let open = "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\"";
            data_array(w, open, 8, |b| b.write_bytes(&t.to_le_bytes()))?;
            writeln!(w, "    </FieldData>")?;
        }
        writeln!(
            w,
            "    <Piece NumberOfPoints=\"{}\" NumberOfCells=\"{num_cells}\">",
            self.num_points
        )?;

        writeln!(w, "      <PointData>")?;
        for f in &fields.point {
            f64_field(w, f)?;
        }
        writeln!(w, "      </PointData>")?;

        writeln!(w, "      <CellData>")?;
        if let Some(subdomain) = self.subdomain {
            let open = format!(
                "        <DataArray type=\"UInt8\" Name=\"{SUBDOMAIN_FIELD}\" NumberOfComponents=\"1\""
            );
            data_array(w, &open, subdomain.len(), |b| b.write_bytes(subdomain))?;
        }
        for f in &fields.cell {
            f64_field(w, f)?;
        }
        writeln!(w, "      </CellData>")?;

        writeln!(w, "      <Points>")?;
        let open = "        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\"";
        data_array(w, open, 24 * self.num_points, |b| {
            for p in 0..self.num_points {
                for x in point(p) {
                    b.write_bytes(&x.to_le_bytes())?;
                }
            }
            Ok(())
        })?;
        writeln!(w, "      </Points>")?;

        writeln!(w, "      <Cells>")?;
        let open = "        <DataArray type=\"Int64\" Name=\"connectivity\"";
        data_array(w, open, 8 * self.connectivity.len(), |b| {
            for &v in self.connectivity {
                b.write_bytes(&i64::from(v).to_le_bytes())?;
            }
            Ok(())
        })?;
        let open = "        <DataArray type=\"Int64\" Name=\"offsets\"";
        data_array(w, open, 8 * num_cells, |b| {
            for c in 1..=num_cells {
                b.write_bytes(&((c * self.nodes_per_cell) as i64).to_le_bytes())?;
            }
            Ok(())
        })?;
        let open = "        <DataArray type=\"UInt8\" Name=\"types\"";
        data_array(w, open, num_cells, |b| {
            for _ in 0..num_cells {
                b.write_bytes(&[self.cell_type])?;
            }
            Ok(())
        })?;
        writeln!(w, "      </Cells>")?;
        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </UnstructuredGrid>")?;
        writeln!(w, "</VTKFile>")
    }
}

fn f64_field<W: Write + ?Sized>(w: &mut W, f: &Field) -> io::Result<()> {
    let open = format!(
        "        <DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"{}\"",
        xml_escape(&f.name),
        f.num_components
    );
    data_array(w, &open, 8 * f.values.len(), |b| {
        for v in &f.values {
            b.write_bytes(&v.to_le_bytes())?;
        }
        Ok(())
    })
}

/// Writes `open` (a `<DataArray` tag without its end), the format attribute and
/// the base64 of the UInt64 byte count followed by the `num_bytes` that `fill` writes.
fn data_array<W: Write + ?Sized>(
    w: &mut W,
    open: &str,
    num_bytes: usize,
    fill: impl FnOnce(&mut Base64Writer<'_, W>) -> io::Result<()>,
) -> io::Result<()> {
    write!(w, "{open} format=\"binary\">")?;
    let mut b = Base64Writer::new(w);
    b.write_bytes(&(num_bytes as u64).to_le_bytes())?;
    fill(&mut b)?;
    debug_assert_eq!(
        b.num_bytes(),
        8 + num_bytes as u64,
        "array {open} wrote a wrong byte count"
    );
    b.finish()?;
    writeln!(w, "</DataArray>")
}

/// Escapes the five XML special characters for use in an attribute value.
fn xml_escape(s: &str) -> std::borrow::Cow<'_, str> {
    if !s.contains(['&', '<', '>', '"', '\'']) {
        return s.into();
    }
    let mut out = String::with_capacity(s.len() + 8);
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            _ => out.push(ch),
        }
    }
    out.into()
}

/// One entry of a [`PvdIndex`].
#[derive(Clone, Debug, PartialEq)]
pub struct PvdEntry {
    /// Simulation time of the file.
    pub time: f64,
    /// The file, relative to the `.pvd` (as ParaView resolves it).
    pub file: String,
}

/// A ParaView collection (`.pvd`): the time series of one kind of file. Append an
/// entry after each file is written and rewrite the whole index (atomically, with
/// [`super::write_atomic`]), so the index on disk only ever names complete files.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PvdIndex {
    entries: Vec<PvdEntry>,
}

/// Why a `.pvd` text could not be read back.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PvdError {
    /// A `DataSet` element lacks an attribute or has one that does not parse.
    #[error("pvd DataSet element {index}: missing or invalid `{attribute}`")]
    BadDataSet {
        /// Zero-based position of the element.
        index: usize,
        /// The attribute at fault.
        attribute: &'static str,
    },
    /// The text is not a VTK collection.
    #[error("not a VTK Collection file")]
    NotACollection,
}

impl PvdIndex {
    /// An empty index.
    pub fn new() -> Self {
        PvdIndex::default()
    }

    /// Appends a file written at `time`.
    pub fn push(&mut self, time: f64, file: impl Into<String>) {
        assert!(time.is_finite(), "pvd time must be finite, got {time}");
        self.entries.push(PvdEntry {
            time,
            file: file.into(),
        });
    }

    /// The entries, in the order they were pushed.
    pub fn entries(&self) -> &[PvdEntry] {
        &self.entries
    }

    /// Drops the entries later than `time` (a resumed run rewrites those steps).
    pub fn truncate_after(&mut self, time: f64) {
        self.entries.retain(|e| e.time <= time);
    }

    /// Writes the collection.
    pub fn write<W: Write + ?Sized>(&self, w: &mut W) -> io::Result<()> {
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
        )?;
        writeln!(w, "  <Collection>")?;
        let mut time = String::new();
        for e in &self.entries {
            time.clear();
            push_shortest(&mut time, e.time);
            writeln!(
                w,
                "    <DataSet timestep=\"{time}\" group=\"\" part=\"0\" file=\"{}\"/>",
                xml_escape(&e.file)
            )?;
        }
        writeln!(w, "  </Collection>")?;
        writeln!(w, "</VTKFile>")
    }

    /// Reads a collection written by [`PvdIndex::write`] (to resume a run).
    pub fn parse(text: &str) -> Result<Self, PvdError> {
        if !text.contains("type=\"Collection\"") {
            return Err(PvdError::NotACollection);
        }
        let mut index = PvdIndex::new();
        for (i, element) in text.split("<DataSet").skip(1).enumerate() {
            let element = element.split('>').next().unwrap_or("");
            let bad = |attribute| PvdError::BadDataSet {
                index: i,
                attribute,
            };
            let time = super::vtu_read::attribute(element, "timestep")
                .and_then(|t| t.parse::<f64>().ok())
                .ok_or(bad("timestep"))?;
            let file = super::vtu_read::attribute(element, "file").ok_or(bad("file"))?;
            index.entries.push(PvdEntry {
                time,
                file: super::vtu_read::xml_unescape(file),
            });
        }
        Ok(index)
    }
}

#[cfg(test)]
mod tests {
    //! The node-order proof: files are parsed back and measured *assuming VTK's
    //! conventions*, written out here from VTK's cell documentation rather than
    //! taken from [`crate::mesh`], so a mismatch between the internal order and
    //! VTK's would show up as a wrong volume.
    use super::*;
    use crate::io::vtu_read::VtuFile;
    use crate::mesh::{structured::box_mesh, BoxDomain, Subdomain};

    /// VTK_QUADRATIC_TETRA edge nodes 4..9 as vertex pairs, in VTK's documented order.
    const VTK_TETRA_EDGES: [[usize; 2]; 6] = [[0, 1], [1, 2], [2, 0], [0, 3], [1, 3], [2, 3]];
    /// VTK_QUADRATIC_TRIANGLE edge nodes 3..5.
    const VTK_TRIANGLE_EDGES: [[usize; 2]; 3] = [[0, 1], [1, 2], [2, 0]];

    /// Gauss–Legendre nodes and weights on [0, 1].
    fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
        let (x, w) = crate::fem::quadrature::gauss_legendre_01(n);
        x.into_iter().zip(w).collect()
    }

    /// Collapsed-product rule on the reference tetrahedron: `n` Gauss points per
    /// direction integrate polynomials of degree `2n − 3` exactly.
    fn tet_rule(n: usize) -> Vec<([f64; 3], f64)> {
        let g = gauss_legendre(n);
        let mut rule = Vec::new();
        for &(u, wu) in &g {
            for &(v, wv) in &g {
                for &(w, ww) in &g {
                    let p = [u, v * (1.0 - u), w * (1.0 - u) * (1.0 - v)];
                    rule.push((p, wu * wv * ww * (1.0 - u) * (1.0 - u) * (1.0 - v)));
                }
            }
        }
        rule
    }

    /// Collapsed-product rule on the reference triangle (degree `2n − 2`).
    fn triangle_rule(n: usize) -> Vec<([f64; 2], f64)> {
        let g = gauss_legendre(n);
        let mut rule = Vec::new();
        for &(u, wu) in &g {
            for &(v, wv) in &g {
                rule.push(([u, v * (1.0 - u)], wu * wv * (1.0 - u)));
            }
        }
        rule
    }

    /// Volume of a ten-node tetrahedron whose points are listed in VTK order.
    fn vtk_tetra_volume(x: &[Point; 10], rule: &[([f64; 3], f64)]) -> f64 {
        let grad_l = [
            [-1.0, -1.0, -1.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        let mut volume = 0.0;
        for &([r, s, t], weight) in rule {
            let l = [1.0 - r - s - t, r, s, t];
            let mut jac = [[0.0; 3]; 3];
            let mut add = |node: usize, g: [f64; 3]| {
                for i in 0..3 {
                    for j in 0..3 {
                        jac[i][j] += x[node][i] * g[j];
                    }
                }
            };
            for v in 0..4 {
                add(v, grad_l[v].map(|d| (4.0 * l[v] - 1.0) * d));
            }
            for (k, [a, b]) in VTK_TETRA_EDGES.iter().enumerate() {
                let g = [0, 1, 2].map(|j| 4.0 * (l[*a] * grad_l[*b][j] + l[*b] * grad_l[*a][j]));
                add(4 + k, g);
            }
            let det = jac[0][0] * (jac[1][1] * jac[2][2] - jac[1][2] * jac[2][1])
                - jac[0][1] * (jac[1][0] * jac[2][2] - jac[1][2] * jac[2][0])
                + jac[0][2] * (jac[1][0] * jac[2][1] - jac[1][1] * jac[2][0]);
            volume += weight * det;
        }
        volume
    }

    /// `∫ x · n dA / 3` over a six-node triangle in VTK order: summed over a closed
    /// surface, the volume it encloses (divergence theorem).
    fn vtk_triangle_flux(x: &[Point; 6], rule: &[([f64; 2], f64)]) -> f64 {
        let grad_l = [[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]];
        let mut flux = 0.0;
        for &([r, s], weight) in rule {
            let l = [1.0 - r - s, r, s];
            let mut pos = [0.0; 3];
            let mut tangent = [[0.0; 3]; 2];
            let mut add = |node: usize, n: f64, g: [f64; 2]| {
                for i in 0..3 {
                    pos[i] += n * x[node][i];
                    tangent[0][i] += g[0] * x[node][i];
                    tangent[1][i] += g[1] * x[node][i];
                }
            };
            for v in 0..3 {
                add(
                    v,
                    l[v] * (2.0 * l[v] - 1.0),
                    grad_l[v].map(|d| (4.0 * l[v] - 1.0) * d),
                );
            }
            for (k, [a, b]) in VTK_TRIANGLE_EDGES.iter().enumerate() {
                let g = [0, 1].map(|j| 4.0 * (l[*a] * grad_l[*b][j] + l[*b] * grad_l[*a][j]));
                add(3 + k, 4.0 * l[*a] * l[*b], g);
            }
            flux += weight * crate::mesh::dot(pos, crate::mesh::cross(tangent[0], tangent[1]));
        }
        flux / 3.0
    }

    fn cell_points<const N: usize>(file: &VtuFile, c: usize, order: [usize; N]) -> [Point; N] {
        let ids = file.cell(c);
        assert_eq!(ids.len(), N);
        order.map(|k| file.points[ids[k] as usize])
    }

    const IDENTITY10: [usize; 10] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9];

    fn to_string(write: impl FnOnce(&mut Vec<u8>) -> io::Result<()>) -> String {
        let mut out = Vec::new();
        write(&mut out).unwrap();
        String::from_utf8(out).unwrap()
    }

    /// A box mesh with a curved particle surface (interface edge nodes pushed out
    /// radially by 10%) and every other interior edge node displaced: no cell is affine
    /// unless all its edges lie on the box boundary, and the box stays the box.
    fn curved_mesh() -> QuadraticMesh {
        let domain = BoxDomain::new(2.0, 2.0, 2.0);
        let linear = box_mesh(domain, [6, 6, 6], |p| crate::mesh::dot(p, p) < 0.55 * 0.55);
        let mut mesh = QuadraticMesh::straight(linear);
        // Pushed here once per node (`QuadraticMesh::curved` is meant for
        // projections, which may be applied more than once).
        let on_surface: std::collections::BTreeSet<u32> = mesh
            .interface_faces()
            .iter()
            .flat_map(|f| {
                let n = mesh.face_nodes(f);
                [n[3], n[4], n[5]]
            })
            .collect();
        for &node in &on_surface {
            let p = mesh.node(node);
            *mesh.node_mut(node) = p.map(|x| 1.1 * x);
        }
        let h = 2.0 / 6.0;
        let nv = mesh.num_vertices();
        for e in 0..mesh.edges.len() {
            let node = (nv + e) as u32;
            let p = mesh.node(node);
            let interior = p.iter().all(|x| x.abs() < 1.0 - 1e-9);
            if interior && !on_surface.contains(&node) {
                let d = [
                    (2.0 * p[0] + 3.0 * p[1]).sin(),
                    (p[0] - 2.0 * p[2]).cos(),
                    (3.0 * p[2] + p[1]).sin(),
                ];
                *mesh.node_mut(node) = [0, 1, 2].map(|i| p[i] + 0.08 * h * d[i]);
            }
        }
        mesh
    }

    #[test]
    fn curved_volume_cells_follow_vtk_node_order() {
        let mesh = curved_mesh();
        let affine = (0..mesh.num_cells()).filter(|&c| mesh.is_affine(c)).count();
        assert!(affine < mesh.num_cells() / 2, "test mesh is hardly curved");
        let layout = VtuMesh::new(&mesh);
        let text = to_string(|w| VtuWriter::new(&layout, &mesh).write(w));
        let file = VtuFile::parse(&text).unwrap();
        assert_eq!(file.num_cells(), mesh.num_cells());
        assert!(file.types.iter().all(|&t| t == VTK_QUADRATIC_TETRA));

        let rule = tet_rule(5);
        let box_volume = mesh.linear.domain.volume();
        let subdomain = file.cell_array(SUBDOMAIN_FIELD).unwrap();
        let volume_with = |order: [usize; 10]| -> (Vec<f64>, f64, f64) {
            let cells: Vec<f64> = (0..file.num_cells())
                .map(|c| vtk_tetra_volume(&cell_points(&file, c, order), &rule))
                .collect();
            let particle: f64 = cells
                .iter()
                .zip(&subdomain.values)
                .filter(|(_, &s)| s == 1.0)
                .map(|(v, _)| v)
                .sum();
            let total = cells.iter().sum();
            (cells, total, particle)
        };

        let (cells, total, particle) = volume_with(IDENTITY10);
        assert!(
            cells.iter().all(|&v| v > 0.0),
            "an inverted cell in the test mesh"
        );
        assert!(
            ((total - box_volume) / box_volume).abs() < 1e-12,
            "sum of VTK cell volumes {total} != box volume {box_volume}"
        );
        // The curved particle is noticeably larger than its straight-sided version.
        let straight_particle: f64 = (0..mesh.num_cells())
            .filter(|&c| mesh.linear.cell_subdomain[c] == Subdomain::Particle)
            .map(|c| {
                let p = mesh.linear.cell_points(c);
                crate::mesh::signed_volume(p[0], p[1], p[2], p[3])
            })
            .sum();
        assert!(
            particle > 1.05 * straight_particle,
            "{particle} vs {straight_particle}"
        );

        // A plausible wrong order (edges (1,2) and (2,0) exchanged; or gmsh's order
        // of the last two edges) gives wrong cells and a wrong total.
        for (a, b) in [(5, 6), (8, 9)] {
            let mut order = IDENTITY10;
            order.swap(a, b);
            let (wrong, wrong_total, _) = volume_with(order);
            let worst = cells
                .iter()
                .zip(&wrong)
                .map(|(v, w)| ((v - w) / v).abs())
                .fold(0.0, f64::max);
            assert!(
                worst > 1e-2,
                "swapping nodes {a},{b} changes cell volumes by only {worst}"
            );
            assert!(
                ((wrong_total - box_volume) / box_volume).abs() > 1e-6,
                "swapping nodes {a},{b} still gives the box volume"
            );
        }
    }

    #[test]
    fn curved_surface_encloses_the_particle_cells() {
        let mesh = curved_mesh();
        let layout = VtuMesh::new(&mesh);
        let volume_file =
            VtuFile::parse(&to_string(|w| VtuWriter::new(&layout, &mesh).write(w))).unwrap();
        let rule = tet_rule(5);
        let subdomain = volume_file.cell_array(SUBDOMAIN_FIELD).unwrap();
        let particle: f64 = (0..volume_file.num_cells())
            .filter(|&c| subdomain.values[c] == 1.0)
            .map(|c| vtk_tetra_volume(&cell_points(&volume_file, c, IDENTITY10), &rule))
            .sum();

        let surface = VtuSurface::interface(&mesh);
        let text = to_string(|w| SurfaceWriter::new(&surface, &mesh).write(w));
        let file = VtuFile::parse(&text).unwrap();
        assert!(file.types.iter().all(|&t| t == VTK_QUADRATIC_TRIANGLE));
        assert_eq!(file.num_cells(), mesh.interface_faces().len());
        let rule = triangle_rule(5);
        let enclosed = |order: [usize; 6]| -> f64 {
            (0..file.num_cells())
                .map(|f| vtk_triangle_flux(&cell_points(&file, f, order), &rule))
                .sum()
        };
        let v = enclosed([0, 1, 2, 3, 4, 5]);
        assert!(
            ((v - particle) / particle).abs() < 1e-12,
            "surface encloses {v}, particle cells add up to {particle}"
        );
        let wrong = enclosed([0, 1, 2, 4, 3, 5]);
        assert!(
            ((wrong - particle) / particle).abs() > 1e-4,
            "edge swap not detected: {wrong}"
        );
    }

    /// A cube-shaped particle aligned with the grid: the shared nodes are exactly
    /// the nodes of the cube's surface, 26 vertices and 72 edges.
    fn cube_particle_mesh() -> QuadraticMesh {
        let linear = box_mesh(BoxDomain::new(2.0, 2.0, 2.0), [4, 4, 4], |p| {
            p.iter().all(|x| x.abs() < 0.5)
        });
        QuadraticMesh::straight(linear)
    }

    #[test]
    fn interface_nodes_are_duplicated_once_for_the_particle() {
        let mesh = cube_particle_mesh();
        let layout = VtuMesh::new(&mesh);
        let faces = mesh.interface_faces();
        assert_eq!(faces.len(), 48);
        let surface_nodes: std::collections::BTreeSet<u32> =
            faces.iter().flat_map(|f| mesh.face_nodes(f)).collect();
        assert_eq!(surface_nodes.len(), 26 + 72);
        assert_eq!(layout.num_copies(), surface_nodes.len());
        assert_eq!(layout.num_points(), mesh.num_nodes() + surface_nodes.len());
        let copies: Vec<u32> = layout.points()[mesh.num_nodes()..]
            .iter()
            .map(|p| p.0)
            .collect();
        assert!(copies.iter().copied().eq(surface_nodes.iter().copied()));
        let surface = VtuSurface::interface(&mesh);
        assert_eq!(surface.num_points(), 98);
        assert_eq!(surface.num_faces(), 48);
        assert!(surface
            .nodes()
            .iter()
            .copied()
            .eq(surface_nodes.iter().copied()));
    }

    #[test]
    fn each_cell_sees_its_own_side_of_a_jump() {
        let mesh = cube_particle_mesh();
        let layout = VtuMesh::new(&mesh);
        let velocity = |n: u32| {
            let x = mesh.node(n);
            [x[1], -x[0], 0.5 * x[2]]
        };
        // A pressure that jumps by 1 across the surface (Laplace pressure, say).
        let pressure = |n: u32, s: Subdomain| {
            [mesh.node(n)[0] + if s == Subdomain::Particle { 1.0 } else { 0.0 }]
        };
        let cell_values: Vec<f64> = (0..mesh.num_cells())
            .flat_map(|c| [c as f64, -(c as f64)])
            .collect();
        let text = to_string(|w| {
            VtuWriter::new(&layout, &mesh)
                .time(2.5)
                .point_field("node", |n| [n as f64])
                .point_field("velocity", velocity)
                .point_field_by_subdomain("pressure", pressure)
                .cell_field("cell id & sign", 2, &cell_values)
                .write(w)
        });
        let file = VtuFile::parse(&text).unwrap();
        assert_eq!(file.time(), Some(2.5));
        assert_eq!(file.points.len(), layout.num_points());
        let node = file.point_array("node").unwrap();
        let u = file.point_array("velocity").unwrap();
        let p = file.point_array("pressure").unwrap();
        let sub = file.cell_array(SUBDOMAIN_FIELD).unwrap();
        assert_eq!(u.num_components, 3);
        assert_eq!(
            file.cell_array("cell id & sign").unwrap().values,
            cell_values
        );
        for c in 0..mesh.num_cells() {
            let s = mesh.linear.cell_subdomain[c];
            assert_eq!(sub.values[c], s as u8 as f64);
            for (k, &id) in file.cell(c).iter().enumerate() {
                let id = id as usize;
                let n = mesh.cell_nodes[c][k];
                // The k-th point of the cell is the cell's k-th P2 node, as stored.
                assert_eq!(node.values[id], n as f64);
                assert_eq!(file.points[id], mesh.node(n));
                assert_eq!(u.tuple(id), velocity(n));
                assert_eq!(p.values[id], pressure(n, s)[0]);
            }
        }
    }

    #[test]
    fn surface_point_fields_follow_the_surface_nodes() {
        let mesh = cube_particle_mesh();
        let surface = VtuSurface::interface(&mesh);
        let text = to_string(|w| {
            SurfaceWriter::new(&surface, &mesh)
                .time(1.0)
                .point_field("x", |n| mesh.node(n))
                .cell_field(
                    "cell",
                    1,
                    &surface
                        .face_cells()
                        .iter()
                        .map(|&c| c as f64)
                        .collect::<Vec<_>>(),
                )
                .write(w)
        });
        let file = VtuFile::parse(&text).unwrap();
        let x = file.point_array("x").unwrap();
        for (i, p) in file.points.iter().enumerate() {
            assert_eq!(x.tuple(i), p);
        }
        for (f, face) in mesh.interface_faces().iter().enumerate() {
            let nodes = mesh.face_nodes(face);
            for (k, &id) in file.cell(f).iter().enumerate() {
                assert_eq!(file.points[id as usize], mesh.node(nodes[k]));
            }
            assert_eq!(file.cell_array("cell").unwrap().values[f], face.cell as f64);
        }
    }

    #[test]
    fn arrays_are_single_base64_streams_with_a_uint64_byte_count() {
        let mesh = cube_particle_mesh();
        let layout = VtuMesh::new(&mesh);
        let text = to_string(|w| VtuWriter::new(&layout, &mesh).write(w));
        assert!(text.contains("header_type=\"UInt64\""));
        let open = "Name=\"types\" format=\"binary\">";
        let start = text.find(open).unwrap() + open.len();
        let coded = &text[start..start + text[start..].find('<').unwrap()];
        // No padding before the end: header and values are one stream.
        assert!(!coded.trim_end_matches('=').contains('='));
        let bytes = crate::io::base64::decode(coded).unwrap();
        assert_eq!(
            u64::from_le_bytes(bytes[..8].try_into().unwrap()),
            mesh.num_cells() as u64
        );
        assert!(bytes[8..].iter().all(|&t| t == VTK_QUADRATIC_TETRA));
    }

    #[test]
    #[should_panic(expected = "used twice")]
    fn a_field_may_not_shadow_subdomain() {
        let mesh = cube_particle_mesh();
        let layout = VtuMesh::new(&mesh);
        let values = vec![0.0; mesh.num_cells()];
        VtuWriter::new(&layout, &mesh).cell_field(SUBDOMAIN_FIELD, 1, &values);
    }

    #[test]
    fn pvd_index_round_trip_and_truncation() {
        let mut index = PvdIndex::new();
        index.push(0.0, "fields_000000.vtu");
        index.push(0.1 + 0.2, "fields_000001.vtu");
        index.push(2e-7, "odd \"name\" & <more>.vtu");
        let text = to_string(|w| index.write(w));
        assert!(text.contains("<DataSet timestep=\"0.30000000000000004\" group=\"\" part=\"0\" file=\"fields_000001.vtu\"/>"));
        let back = PvdIndex::parse(&text).unwrap();
        assert_eq!(back, index);
        let mut resumed = back.clone();
        resumed.truncate_after(1e-7);
        assert_eq!(resumed.entries().len(), 1);
        assert_eq!(
            PvdIndex::parse("<VTKFile type=\"Collection\"><DataSet file=\"a\"/>"),
            Err(PvdError::BadDataSet {
                index: 0,
                attribute: "timestep"
            })
        );
        assert_eq!(
            PvdIndex::parse("<VTKFile type=\"UnstructuredGrid\">"),
            Err(PvdError::NotACollection)
        );
    }
}
