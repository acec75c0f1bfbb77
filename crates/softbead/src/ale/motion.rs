//! Mesh motion of the arbitrary Lagrangian–Eulerian step.
//!
//! - The box translates with the particle centroid's velocity in x and z,
//!   `U = (1/V) ∫_particle u dV` restricted to those components (the walls are
//!   planes, so sliding along them is free), which keeps the particle in the middle
//!   of the periodic box while the flow carries it.
//! - Particle-surface nodes (vertices and curved edge nodes) move with
//!   `U + v_n n̂`: the material's normal velocity (kinematic condition) and no
//!   tangential slip relative to the box, so they do not wind round the
//!   tank-treading particle. `v_n` is the L2 projection of `(u − U)·n` onto the P2
//!   functions of the surface, `∫_S v_n ψ = ∫_S (u − U)·n ψ`, with the exact normal
//!   `n` of the curved surface at the quadrature points, and `n̂` is the
//!   area-averaged nodal normal. The volume rate `∮ u_m·n` then equals
//!   `∮ u·n = ∫ ∇·u = 0` up to `1 − n̂·n = O(h⁴)`; evaluating `u·n` at the nodes
//!   with `n̂` instead would leak the large tangential (tank-treading) velocity
//!   into the normal motion at first order in the normal's error.
//! - Interior vertices follow the harmonic extension of the surface vertices'
//!   displacement relative to the box: `∇·(k ∇d) = 0` with `k = 1/|K|` (small cells
//!   are stiffer and deform less), `d` prescribed on the surface and zero on the box
//!   faces. The stiffness uses the geometry of the last remesh, so it is factorised
//!   once per mesh. Interior edge nodes stay at their edge midpoints (affine cells).

use crate::fem::assembly::{Colouring, SharedSink};
use crate::fem::element::{affine_jacobian, invert3, p2_triangle, MapAtPoint, BARYCENTRIC_GRAD};
use crate::fem::quadrature::Quadrature;
use crate::la::direct::{DirectError, SymmetricDirectSolver};
use crate::la::{CsrMatrix, SparsityPattern};
use crate::mesh::{cross, dot, norm, periodic::PeriodicMap, sub, FaceTag, Point, QuadraticMesh};
use std::sync::Arc;

/// Smoothing length of the normal velocity, as a fraction of the mean surface edge.
const SMOOTHING_FRACTION: f64 = 0.2;

/// Fixed data of the mesh motion on one mesh.
pub struct MeshMotion {
    /// For each vertex: index of its unknown in the extension system, or `u32::MAX`
    /// (surface and box-face vertices are prescribed).
    unknown_of_vertex: Vec<u32>,
    /// Surface geometry nodes (vertices and edge nodes) with their normals' data.
    surface_nodes: Vec<u32>,
    /// The six nodes of each surface triangle (outward from the particle).
    surface_faces: Vec<[u32; 6]>,
    /// P2 mass matrix of the surface (pattern fixed; values per geometry).
    surface_mass: CsrMatrix,
    surface_solver: SymmetricDirectSolver,
    /// Stiffness among the unknowns (reference geometry).
    stiffness: CsrMatrix,
    /// Stiffness coupling unknowns (rows) to surface vertices (columns: vertex index).
    coupling: CsrMatrix,
    solver: SymmetricDirectSolver,
}

/// The velocity of every geometry node and the box's translation velocity.
pub struct MeshVelocity {
    /// Velocity of each geometry node (vertices, then edges).
    pub nodes: Vec<Point>,
    /// The box's velocity `(U_x, 0, U_z)`.
    pub box_velocity: Point,
}

impl MeshMotion {
    /// Sets up the motion on `mesh` (call after every remesh); the extension's
    /// stiffness uses the vertex positions `reference` (those of the last remesh,
    /// so a restarted run rebuilds the same operator).
    pub fn new(
        mesh: &QuadraticMesh,
        periodic: &PeriodicMap,
        reference: &[Point],
    ) -> Result<Self, DirectError> {
        let lin = &mesh.linear;
        let nv = lin.num_vertices();
        let mut prescribed = vec![false; nv];
        let mut on_surface = vec![false; nv];
        let faces = lin.tagged_faces();
        let mut surface_faces = Vec::new();
        for f in &faces {
            for &v in &f.vertices {
                prescribed[v as usize] = true;
            }
            if f.tag == FaceTag::Interface {
                for &v in &f.vertices {
                    on_surface[v as usize] = true;
                }
                surface_faces.push(mesh.face_nodes(f));
            }
        }
        let mut surface_nodes: Vec<u32> = surface_faces.iter().flatten().copied().collect();
        surface_nodes.sort_unstable();
        surface_nodes.dedup();
        let slot = |node: u32| surface_nodes.binary_search(&node).expect("surface node") as u32;
        let mut mass_rows = vec![Vec::new(); surface_nodes.len()];
        for f in &surface_faces {
            for &a in f {
                mass_rows[slot(a) as usize].extend(f.iter().map(|&b| slot(b)));
            }
        }
        let mass_pattern = Arc::new(SparsityPattern::from_rows(surface_nodes.len(), mass_rows));
        let surface_mass = CsrMatrix::zeros(mass_pattern.clone());
        let surface_solver =
            SymmetricDirectSolver::analyse(mass_pattern, vec![1; surface_nodes.len()])?;
        // Unknowns: free master vertices (box faces are prescribed, so periodic
        // images never carry unknowns).
        let mut unknown_of_vertex = vec![u32::MAX; nv];
        let mut n = 0u32;
        for v in 0..nv {
            if !prescribed[v] && periodic.master_vertex(v as u32) == v as u32 {
                unknown_of_vertex[v] = n;
                n += 1;
            }
        }
        let n = n as usize;
        let mut rows = vec![Vec::new(); n];
        let mut coupling_rows = vec![Vec::new(); n];
        for cell in &lin.cells {
            for &a in cell {
                let ia = unknown_of_vertex[a as usize];
                if ia == u32::MAX {
                    continue;
                }
                for &b in cell {
                    let ib = unknown_of_vertex[b as usize];
                    if ib != u32::MAX {
                        rows[ia as usize].push(ib);
                    } else if on_surface[b as usize] {
                        coupling_rows[ia as usize].push(b);
                    }
                }
            }
        }
        let pattern = Arc::new(SparsityPattern::from_rows(n, rows));
        let mut stiffness = CsrMatrix::zeros(pattern.clone());
        let mut coupling =
            CsrMatrix::zeros(Arc::new(SparsityPattern::from_rows(nv, coupling_rows)));
        let colouring = Colouring::new(
            &lin.cells.iter().flatten().copied().collect::<Vec<u32>>(),
            4,
            nv,
        );
        {
            let sink = SharedSink::new(Some(&mut stiffness), None);
            let coupling_sink = SharedSink::new(Some(&mut coupling), None);
            colouring.for_each(|c| {
                // Element stiffness k·|K|·∇φi·∇φj with k = 1/|K|: small cells are stiffer.
                let (_, grads) = p1_gradients(lin.cells[c].map(|v| reference[v as usize]));
                let cell = lin.cells[c];
                for i in 0..4 {
                    let ii = unknown_of_vertex[cell[i] as usize];
                    if ii == u32::MAX {
                        continue;
                    }
                    for j in 0..4 {
                        let g = grads[i][0] * grads[j][0]
                            + grads[i][1] * grads[j][1]
                            + grads[i][2] * grads[j][2];
                        let jj = unknown_of_vertex[cell[j] as usize];
                        if jj != u32::MAX {
                            sink.add_matrix(ii as usize, jj, g);
                        } else if on_surface[cell[j] as usize] {
                            coupling_sink.add_matrix(ii as usize, cell[j], g);
                        }
                    }
                }
            });
        }
        let mut solver = SymmetricDirectSolver::analyse(pattern, vec![1; n])?;
        solver.tolerance = 1e-12;
        solver.factorize(&stiffness)?;
        Ok(MeshMotion {
            unknown_of_vertex,
            surface_nodes,
            surface_faces,
            surface_mass,
            surface_solver,
            stiffness,
            coupling,
            solver,
        })
    }

    /// Outward unit normals at the surface nodes (same order as `surface_nodes()`),
    /// averaged over the quadratic surface triangles sharing each node.
    pub fn surface_normals(&self, mesh: &QuadraticMesh) -> Vec<Point> {
        // Reference coordinates of the six nodes of a triangle.
        const REF: [[f64; 2]; 6] = [
            [0.0, 0.0],
            [1.0, 0.0],
            [0.0, 1.0],
            [0.5, 0.0],
            [0.5, 0.5],
            [0.0, 0.5],
        ];
        let mut acc = vec![[0.0; 3]; self.surface_nodes.len()];
        for face in &self.surface_faces {
            let x = face.map(|n| mesh.node(n));
            for (k, &node) in face.iter().enumerate() {
                let (ts, tt) = triangle_tangents(&x, REF[k][0], REF[k][1]);
                let nrm = cross(ts, tt);
                let slot = self
                    .surface_nodes
                    .binary_search(&node)
                    .expect("surface node");
                for a in 0..3 {
                    acc[slot][a] += nrm[a];
                }
            }
        }
        acc.into_iter()
            .map(|n| {
                let l = norm(n);
                [n[0] / l, n[1] / l, n[2] / l]
            })
            .collect()
    }

    /// The particle-surface geometry nodes, sorted.
    pub fn surface_nodes(&self) -> &[u32] {
        &self.surface_nodes
    }

    /// Mesh velocity from the fluid velocity at the geometry nodes
    /// (`fluid(node)`) and the particle's mean velocity `mean_velocity`.
    pub fn velocity(
        &mut self,
        mesh: &QuadraticMesh,
        fluid: impl Fn(u32) -> Point,
        mean_velocity: Point,
    ) -> Result<MeshVelocity, DirectError> {
        let box_velocity = [mean_velocity[0], 0.0, mean_velocity[2]];
        let nv = mesh.num_vertices();
        let normals = self.surface_normals(mesh);
        let mut nodes = vec![box_velocity; mesh.num_nodes()];
        // Surface nodes: U + v_n n̂ with v_n the L2 projection of (u − U)·n.
        let normal_speed = self.projected_normal_speed(mesh, &fluid, box_velocity)?;
        for ((&node, n), vn) in self.surface_nodes.iter().zip(&normals).zip(&normal_speed) {
            nodes[node as usize] = [
                box_velocity[0] + vn * n[0],
                box_velocity[1] + vn * n[1],
                box_velocity[2] + vn * n[2],
            ];
        }
        // Harmonic extension of the surface vertices' relative velocity.
        let n = self.stiffness.nrows();
        let mut rhs = vec![vec![0.0; n]; 3];
        for (i, r) in (0..n).map(|i| (i, self.coupling.row(i))) {
            let (cols, vals) = r;
            for (&v, &k) in cols.iter().zip(vals) {
                for a in 0..3 {
                    rhs[a][i] -= k * (nodes[v as usize][a] - box_velocity[a]);
                }
            }
        }
        let mut ext = vec![0.0; n];
        for a in 0..3 {
            self.solver.solve_into(&self.stiffness, &rhs[a], &mut ext)?;
            for v in 0..nv {
                let i = self.unknown_of_vertex[v];
                if i != u32::MAX {
                    nodes[v][a] = box_velocity[a] + ext[i as usize];
                }
            }
        }
        // Interior edge nodes at their edge midpoints.
        let is_surface_node = |node: u32| self.surface_nodes.binary_search(&node).is_ok();
        for (e, &[a, b]) in mesh.edges.iter().enumerate() {
            let node = (nv + e) as u32;
            if !is_surface_node(node) {
                for k in 0..3 {
                    nodes[nv + e][k] = 0.5 * (nodes[a as usize][k] + nodes[b as usize][k]);
                }
            }
        }
        Ok(MeshVelocity {
            nodes,
            box_velocity,
        })
    }

    /// `v_n` at the surface nodes: `∫_S (v_n ψ + δ² ∇_s v_n·∇_s ψ) = ∫_S (u − U)·n ψ`
    /// over the P2 surface functions, with the exact normal of the curved surface.
    /// The small surface-Helmholtz term (`δ` a fraction of the surface edge length)
    /// damps node-to-node wrinkles of the free surface mesh; it leaves the volume
    /// rate (test with `ψ = 1`) and any steady state (`u·n = 0`) unchanged.
    fn projected_normal_speed(
        &mut self,
        mesh: &QuadraticMesh,
        fluid: &impl Fn(u32) -> Point,
        box_velocity: Point,
    ) -> Result<Vec<f64>, DirectError> {
        let rule = Quadrature::triangle(6);
        let tab: Vec<_> = rule
            .points
            .iter()
            .map(|p| p2_triangle(p[0], p[1]))
            .collect();
        let slot = |node: u32| {
            self.surface_nodes
                .binary_search(&node)
                .expect("surface node")
        };
        // Smoothing length: a fraction of the mean surface edge length.
        let mut edge_sum = 0.0;
        for f in &self.surface_faces {
            for (a, b) in [(0, 1), (1, 2), (2, 0)] {
                edge_sum += norm(sub(mesh.node(f[a]), mesh.node(f[b])));
            }
        }
        let h = edge_sum / (3 * self.surface_faces.len()).max(1) as f64;
        let smoothing = (SMOOTHING_FRACTION * h).powi(2);
        self.surface_mass.fill_zero();
        let mut rhs = vec![0.0; self.surface_nodes.len()];
        for face in &self.surface_faces {
            let x = face.map(|n| mesh.node(n));
            let u = face.map(|n| {
                let v = fluid(n);
                [
                    v[0] - box_velocity[0],
                    v[1] - box_velocity[1],
                    v[2] - box_velocity[2],
                ]
            });
            let slots = face.map(slot);
            for (w, (psi, ds, dt)) in rule.weights.iter().zip(&tab) {
                let mut xs = [0.0; 3];
                let mut xt = [0.0; 3];
                let mut uq = [0.0; 3];
                for k in 0..6 {
                    for a in 0..3 {
                        xs[a] += ds[k] * x[k][a];
                        xt[a] += dt[k] * x[k][a];
                        uq[a] += psi[k] * u[k][a];
                    }
                }
                let nda = cross(xs, xt);
                let area = norm(nda);
                let un = (uq[0] * nda[0] + uq[1] * nda[1] + uq[2] * nda[2]) / area;
                // Surface gradients: ∇_s ψ·∇_s φ = (ψ_s, ψ_t) g⁻¹ (φ_s, φ_t)ᵀ.
                let (g11, g12, g22) = (dot(xs, xs), dot(xs, xt), dot(xt, xt));
                let det = g11 * g22 - g12 * g12;
                let (i11, i12, i22) = (g22 / det, -g12 / det, g11 / det);
                for i in 0..6 {
                    rhs[slots[i]] += w * area * psi[i] * un;
                    for j in 0..6 {
                        let grad = ds[i] * (i11 * ds[j] + i12 * dt[j])
                            + dt[i] * (i12 * ds[j] + i22 * dt[j]);
                        let entry = w * area * (psi[i] * psi[j] + smoothing * grad);
                        self.surface_mass.add(slots[i], slots[j] as u32, entry);
                    }
                }
            }
        }
        self.surface_solver.tolerance = 1e-13;
        self.surface_solver.factorize(&self.surface_mass)?;
        let mut vn = vec![0.0; rhs.len()];
        self.surface_solver
            .solve_into(&self.surface_mass, &rhs, &mut vn)?;
        Ok(vn)
    }
}

/// Moves every geometry node by `dt · velocity` and the box by `dt · box_velocity`.
pub fn advance_mesh(mesh: &mut QuadraticMesh, velocity: &MeshVelocity, dt: f64) {
    for (n, v) in velocity.nodes.iter().enumerate() {
        let p = mesh.node_mut(n as u32);
        for a in 0..3 {
            p[a] += dt * v[a];
        }
    }
    mesh.linear.domain.centre_xz[0] += dt * velocity.box_velocity[0];
    mesh.linear.domain.centre_xz[1] += dt * velocity.box_velocity[2];
}

/// Volume and P1 basis gradients of a straight tetrahedron.
fn p1_gradients(p: [Point; 4]) -> (f64, [[f64; 3]; 4]) {
    let (det, inv_j) = invert3(affine_jacobian(p));
    let map = MapAtPoint { det_j: det, inv_j };
    let grads = std::array::from_fn(|i| map.gradient(BARYCENTRIC_GRAD[i]));
    (det / 6.0, grads)
}

/// Tangent vectors `∂x/∂s`, `∂x/∂t` of a six-node triangle at `(s, t)`.
fn triangle_tangents(x: &[Point; 6], s: f64, t: f64) -> (Point, Point) {
    let (_, ds, dt) = p2_triangle(s, t);
    let mut ts = [0.0; 3];
    let mut tt = [0.0; 3];
    for k in 0..6 {
        for a in 0..3 {
            ts[a] += ds[k] * x[k][a];
            tt[a] += dt[k] * x[k][a];
        }
    }
    (ts, tt)
}
