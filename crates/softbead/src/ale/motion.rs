//! Mesh motion of the arbitrary Lagrangian–Eulerian step.
//!
//! - The box translates with the particle centroid's velocity in x and z,
//!   `U = (1/V) ∫_particle u dV` restricted to those components (the walls are
//!   planes, so sliding along them is free), which keeps the particle in the middle
//!   of the periodic box while the flow carries it.
//! - Particle-surface nodes (vertices and curved edge nodes) move with
//!   `U + v_n n̂ + (I − n̂n̂ᵀ) v_A`. The normal part `v_n` is that of the solution of
//!   the surface transport problem `∂X/∂t + c·∇_s X = u − U` for the surface
//!   position `X` over one backward-Euler step, SUPG-stabilised, with `c` the
//!   material's tangential velocity relative to the box: on the exact surface this
//!   is the kinematic condition `v·n = (u − U)·n`; discretely, the implicit
//!   advection damps the node-to-node wrinkles that an explicit update of the
//!   surface amplifies (see `surface_velocity`). `u·n` uses the exact normal of the
//!   curved surface at the quadrature points: evaluating it at the nodes with an
//!   averaged normal would leak the large tangential velocity into the normal
//!   motion at first order in the normal's error.
//! - Tangentially the nodes follow the *shape*, not the material (so they do not
//!   wind round the tank-treading particle): `v_A = A (x − x̄) + b` is the affine
//!   velocity whose normal component best fits the nodes' `v_n` (least squares
//!   over the surface, `AffineFit`). An ellipsoid that turns or stretches moves as
//!   an affine map, so its nodes move with it: without this, a strongly deformed
//!   particle whose orientation still changes sweeps its sharp tips through nodes
//!   that may only move normally, and the tip's curvature passing across one
//!   element bends its curved edges by several per cent of their chord a step
//!   (measured at Ca 0.5, confinement 0.7, where it folded fresh cells within
//!   one step). A steady shape has `v_n ≈ 0`, so `v_A ≈ 0` and the nodes stay.
//! - Interior vertices follow the harmonic extension of the surface vertices'
//!   displacement relative to the box: `∇·(k ∇d) = 0` with `k = 1/|K|` (small cells
//!   are stiffer and deform less), `d` prescribed on the surface and zero on the box
//!   faces. The stiffness uses the geometry of the last remesh, so it is factorised
//!   once per mesh. Interior edge nodes stay at their edge midpoints (affine cells).

use crate::fem::assembly::{assemble, Colouring, ElementBlock, SharedTarget};
use crate::fem::element::{
    affine_jacobian, p2_triangle, p2_triangle_tangents, MapAtPoint, BARYCENTRIC_GRAD,
};
use crate::fem::quadrature::Quadrature;
use crate::la::direct::{DirectError, DirectWorkspace, SparseLu, SymmetricDirectSolver};
use crate::la::{CsrMatrix, SparsityPattern};
use crate::mesh::{cross, dot, norm, periodic::PeriodicMap, sub, FaceTag, Point, QuadraticMesh};
use crate::tensor::invert3;
use std::sync::Arc;

/// Fixed data of the mesh motion on one mesh.
pub struct MeshMotion {
    /// For each vertex: index of its unknown in the extension system, or `u32::MAX`
    /// (surface and box-face vertices are prescribed).
    unknown_of_vertex: Vec<u32>,
    /// Surface geometry nodes (vertices and edge nodes) with their normals' data.
    surface_nodes: Vec<u32>,
    /// The six nodes of each surface triangle (outward from the particle).
    surface_faces: Vec<[u32; 6]>,
    /// Matrix of the surface transport problem (pattern fixed; values per step).
    surface_matrix: CsrMatrix,
    surface_solver: SparseLu,
    /// Stiffness among the unknowns (reference geometry).
    stiffness: CsrMatrix,
    /// Stiffness coupling unknowns (rows) to surface vertices (columns: vertex index).
    coupling: CsrMatrix,
    solver: SymmetricDirectSolver,
    /// The extension solves' scratch.
    workspace: DirectWorkspace,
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
        let surface_matrix = CsrMatrix::zeros(mass_pattern.clone());
        let surface_solver = SparseLu::analyse(mass_pattern)?;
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
            let target = SharedTarget::new(Some(&mut stiffness), None);
            let coupling_target = SharedTarget::new(Some(&mut coupling), None);
            // Element stiffness k·|K|·∇φi·∇φj with k = 1/|K|: small cells are stiffer.
            let kernel = |c: usize, local: &mut ElementBlock<4, 0>| {
                local.dofs = lin.cells[c];
                let (_, grads) = p1_gradients(local.dofs.map(|v| reference[v as usize]));
                for i in 0..4 {
                    for j in 0..4 {
                        local.matrix[i][j] = grads[i][0] * grads[j][0]
                            + grads[i][1] * grads[j][1]
                            + grads[i][2] * grads[j][2];
                    }
                }
            };
            // Rows of the unknowns only; the columns of prescribed surface vertices
            // go to the coupling, which lifts their displacement to the right-hand side.
            let sink = |_c: usize, local: &ElementBlock<4, 0>| {
                let cell = local.dofs;
                for i in 0..4 {
                    let ii = unknown_of_vertex[cell[i] as usize];
                    if ii == u32::MAX {
                        continue;
                    }
                    for j in 0..4 {
                        let g = local.matrix[i][j];
                        let jj = unknown_of_vertex[cell[j] as usize];
                        if jj != u32::MAX {
                            target.add_matrix(ii as usize, jj, g);
                        } else if on_surface[cell[j] as usize] {
                            coupling_target.add_matrix(ii as usize, cell[j], g);
                        }
                    }
                }
            };
            assemble(&colouring, Default::default, kernel, sink);
        }
        let mut solver = SymmetricDirectSolver::analyse(pattern, vec![1; n])?;
        solver.tolerance = 1e-12;
        solver.factorize(&stiffness)?;
        Ok(MeshMotion {
            unknown_of_vertex,
            surface_nodes,
            surface_faces,
            surface_matrix,
            surface_solver,
            stiffness,
            coupling,
            solver,
            workspace: DirectWorkspace::new(),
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

    /// The mean position of the particle-surface nodes.
    fn surface_centre(&self, mesh: &QuadraticMesh) -> Point {
        let mut c = [0.0; 3];
        for &node in &self.surface_nodes {
            let x = mesh.node(node);
            for a in 0..3 {
                c[a] += x[a];
            }
        }
        c.map(|v| v / self.surface_nodes.len().max(1) as f64)
    }

    /// The particle-surface geometry nodes, sorted.
    pub fn surface_nodes(&self) -> &[u32] {
        &self.surface_nodes
    }

    /// Mesh velocity over a step of length `dt` from the fluid velocity at the
    /// geometry nodes (`fluid(node)`) and the particle's mean velocity
    /// `mean_velocity`.
    pub fn velocity(
        &mut self,
        mesh: &QuadraticMesh,
        fluid: impl Fn(u32) -> Point,
        mean_velocity: Point,
        dt: f64,
    ) -> Result<MeshVelocity, DirectError> {
        let box_velocity = [mean_velocity[0], 0.0, mean_velocity[2]];
        let nv = mesh.num_vertices();
        let mut nodes = vec![box_velocity; mesh.num_nodes()];
        // Surface nodes: U + v from the surface transport problem.
        let surface = self.surface_velocity(mesh, &fluid, box_velocity, dt)?;
        for (&node, v) in self.surface_nodes.iter().zip(&surface) {
            nodes[node as usize] = std::array::from_fn(|a| box_velocity[a] + v[a]);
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
            self.solver
                .solve_into(&self.stiffness, &rhs[a], &mut ext, &mut self.workspace)?;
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

    /// Displacement rate `v` of the surface nodes relative to the box, from the
    /// surface transport problem (backward Euler, SUPG) over the P2 surface functions
    /// `ψ`, with `c = w − (w·n)n` the tangential part of `w = u − U`:
    ///
    /// `∫_S (v + Δt c·∇_s v − (w·n) n)(ψ + δ c·∇_s ψ) dS = 0`,
    /// `δ = ((2/Δt)² + (2|c|/h)²)^(−1/2)`.
    ///
    /// It is the ALE form `∂X/∂t + c·∇_s X = w` of the surface position `X` (nodes
    /// move with the material's normal velocity, not with its tangential
    /// tank-treading), written for the step's displacement `Δt v`: on the exact
    /// surface `c·∇_s X = c`, which leaves `(w·n) n` on the right. Treating the
    /// advection `c·∇_s` implicitly is what keeps the surface smooth: a wrinkle of
    /// wavenumber `k` on the surface changes the normal, and so `w·n`, by
    /// `−i k |c| ĥ`; explicitly that amplifies it by `|1 − i k|c|Δt| > 1` each step,
    /// implicitly it is damped by `1/|1 + i k|c|Δt|`. A steady shape (`w·n = 0`)
    /// gives `v = 0` exactly.
    fn surface_velocity(
        &mut self,
        mesh: &QuadraticMesh,
        fluid: &impl Fn(u32) -> Point,
        box_velocity: Point,
        dt: f64,
    ) -> Result<Vec<Point>, DirectError> {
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
        let n = self.surface_nodes.len();
        self.surface_matrix.fill_zero();
        let mut rhs = vec![0.0; 3 * n];
        // ∮ w·n dS, the particle's volume rate.
        let mut volume_rate = 0.0;
        let mut node_area = vec![0.0; n];
        for face in &self.surface_faces {
            let x = face.map(|n| mesh.node(n));
            let w = face.map(|n| sub(fluid(n), box_velocity));
            let slots = face.map(slot);
            // Size of the triangle: the edge of an equilateral one of its area.
            let area: f64 = rule
                .weights
                .iter()
                .zip(&tab)
                .map(|(q, (_, ds, dt))| {
                    let (xs, xt) = p2_triangle_tangents(&x, ds, dt);
                    q * norm(cross(xs, xt))
                })
                .sum();
            let h = (4.0 * area / 3f64.sqrt()).sqrt();
            for &k in &slots {
                node_area[k] += area / 6.0;
            }
            for (q, (psi, ds, dtt)) in rule.weights.iter().zip(&tab) {
                let (xs, xt) = p2_triangle_tangents(&x, ds, dtt);
                let mut wq = [0.0; 3];
                for k in 0..6 {
                    for a in 0..3 {
                        wq[a] += psi[k] * w[k][a];
                    }
                }
                let nda = cross(xs, xt);
                let jac = norm(nda);
                let normal = nda.map(|v| v / jac);
                let wn = dot(wq, normal);
                let c = std::array::from_fn::<f64, 3, _>(|a| wq[a] - wn * normal[a]);
                // Contravariant components of c: c·∇_s ψ = c¹ ψ_s + c² ψ_t.
                let (g11, g12, g22) = (dot(xs, xs), dot(xs, xt), dot(xt, xt));
                let det = g11 * g22 - g12 * g12;
                let (c1, c2) = (dot(c, xs), dot(c, xt));
                let (k1, k2) = ((g22 * c1 - g12 * c2) / det, (g11 * c2 - g12 * c1) / det);
                let c_grad: [f64; 6] = std::array::from_fn(|k| k1 * ds[k] + k2 * dtt[k]);
                let speed = norm(c);
                let delta = 1.0 / ((2.0 / dt).powi(2) + (2.0 * speed / h).powi(2)).sqrt();
                let weight = q * jac;
                volume_rate += weight * wn;
                for i in 0..6 {
                    let test = weight * (psi[i] + delta * c_grad[i]);
                    for a in 0..3 {
                        rhs[a * n + slots[i]] += test * wn * normal[a];
                    }
                    for j in 0..6 {
                        let entry = test * (psi[j] + dt * c_grad[j]);
                        self.surface_matrix.add(slots[i], slots[j] as u32, entry);
                    }
                }
            }
        }
        self.surface_solver.factorize(&self.surface_matrix)?;
        self.surface_solver.solve_in_place(&mut rhs, 3)?;
        let mut v: Vec<Point> = (0..n)
            .map(|i| [rhs[i], rhs[n + i], rhs[2 * n + i]])
            .collect();
        // Keep only the normal part at each node: the tangential part of the
        // transport solution is O(Δt) and would, step after step, slide edge
        // nodes along the surface away from their chords' middles (folding the
        // curved faces in their own plane).
        let normals = self.surface_normals(mesh);
        for (vk, nk) in v.iter_mut().zip(&normals) {
            let vn = dot(*vk, *nk);
            *vk = nk.map(|c| vn * c);
        }
        // Tangentially, the nodes follow the shape's affine motion (module docs),
        // fitted to the nodes' normal motion.
        let mut fit = AffineFit::new(self.surface_centre(mesh));
        for (k, &node) in self.surface_nodes.iter().enumerate() {
            fit.add(
                node_area[k],
                mesh.node(node),
                normals[k],
                dot(v[k], normals[k]),
            );
        }
        if let Some(affine) = fit.solve() {
            for ((vk, nk), &node) in v.iter_mut().zip(&normals).zip(&self.surface_nodes) {
                let va = affine.velocity(mesh.node(node));
                let vn = dot(va, *nk);
                for a in 0..3 {
                    vk[a] += va[a] - vn * nk[a];
                }
            }
        }
        self.conserve_volume(mesh, &normals, &mut v, volume_rate, dt);
        Ok(v)
    }

    /// Makes the step conservative: adds `λ n̂` to the surface velocities `v`
    /// (`n̂` the averaged nodal normals) so that the enclosed volume after the step
    /// is `V + Δt ∮ w·n` (one Newton step on `λ`). The implicit advection changes the
    /// volume rate by `O(Δt)` while the surface moves (and the straight-line step
    /// by `O(Δt²)` on a curved surface); the discrete flow itself conserves the
    /// particle's volume (`∫_particle ∇·u = 0` is one of the pressure equations),
    /// so this removes time-discretisation error only.
    fn conserve_volume(
        &self,
        mesh: &QuadraticMesh,
        normals: &[Point],
        v: &mut [Point],
        volume_rate: f64,
        dt: f64,
    ) {
        let slot = |node: u32| {
            self.surface_nodes
                .binary_search(&node)
                .expect("surface node")
        };
        let moved = |extra: f64| -> Vec<[Point; 6]> {
            self.surface_faces
                .iter()
                .map(|f| {
                    f.map(|node| {
                        let (x, k) = (mesh.node(node), slot(node));
                        std::array::from_fn(|a| x[a] + dt * (v[k][a] + extra * normals[k][a]))
                    })
                })
                .collect()
        };
        let volume = |tris: &[[Point; 6]]| crate::analysis::shape::enclosed_volume(tris);
        let now: Vec<[Point; 6]> = self
            .surface_faces
            .iter()
            .map(|f| f.map(|node| mesh.node(node)))
            .collect();
        let target = volume(&now) + dt * volume_rate;
        // dV/dλ by a difference over the (linear-in-λ to leading order) volume.
        let base = volume(&moved(0.0));
        let probe = 1e-3;
        let slope = (volume(&moved(probe)) - base) / probe;
        if slope.abs() > 0.0 {
            let lambda = (target - base) / slope;
            for (vk, nk) in v.iter_mut().zip(normals) {
                for a in 0..3 {
                    vk[a] += lambda * nk[a];
                }
            }
        }
    }
}

/// Relative weight of the regularisation `ε tr(N)/12 |p|²` of the affine fit: modes
/// of the normal velocity that the surface determines more weakly than this (the
/// rotations of a nearly spherical particle) are left out of the fit.
const AFFINE_FIT_REGULARISATION: f64 = 1e-2;

/// Least-squares fit of an affine velocity `A (x − x̄) + b` to the normal velocity
/// on the surface: minimises `∮ (w·n − (A(x − x̄) + b)·n)² dS` over the twelve
/// entries `p = (A, b)` (normal equations `N p = r` with features
/// `φ = (n_i (x − x̄)_j, n_i)`), Tikhonov-regularised by
/// [`AFFINE_FIT_REGULARISATION`].
struct AffineFit {
    centre: Point,
    normal_matrix: [[f64; 12]; 12],
    rhs: [f64; 12],
}

/// The fitted affine velocity field.
struct AffineVelocity {
    centre: Point,
    gradient: [[f64; 3]; 3],
    translation: Point,
}

impl AffineVelocity {
    fn velocity(&self, x: Point) -> Point {
        let y = sub(x, self.centre);
        std::array::from_fn(|i| self.translation[i] + dot(self.gradient[i], y))
    }
}

impl AffineFit {
    fn new(centre: Point) -> Self {
        AffineFit {
            centre,
            normal_matrix: [[0.0; 12]; 12],
            rhs: [0.0; 12],
        }
    }

    /// Adds a quadrature point at `x` with unit normal `n`, weight `weight` and
    /// normal velocity `wn`.
    fn add(&mut self, weight: f64, x: Point, n: Point, wn: f64) {
        let y = sub(x, self.centre);
        let phi: [f64; 12] =
            std::array::from_fn(|k| if k < 9 { n[k / 3] * y[k % 3] } else { n[k - 9] });
        for i in 0..12 {
            self.rhs[i] += weight * wn * phi[i];
            for j in 0..12 {
                self.normal_matrix[i][j] += weight * phi[i] * phi[j];
            }
        }
    }

    /// The regularised least-squares solution, if the system is positive definite.
    fn solve(&self) -> Option<AffineVelocity> {
        let trace: f64 = (0..12).map(|i| self.normal_matrix[i][i]).sum();
        if trace.is_nan() || trace <= 0.0 {
            return None;
        }
        let shift = AFFINE_FIT_REGULARISATION * trace / 12.0;
        let m = faer::Mat::<f64>::from_fn(12, 12, |i, j| {
            self.normal_matrix[i][j] + if i == j { shift } else { 0.0 }
        });
        use faer::linalg::solvers::Solve;
        let llt = m.llt(faer::Side::Lower).ok()?;
        let rhs = faer::Mat::<f64>::from_fn(12, 1, |i, _| self.rhs[i]);
        let p = llt.solve(&rhs);
        Some(AffineVelocity {
            centre: self.centre,
            gradient: std::array::from_fn(|i| std::array::from_fn(|j| p[(3 * i + j, 0)])),
            translation: std::array::from_fn(|i| p[(9 + i, 0)]),
        })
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
    p2_triangle_tangents(x, &ds, &dt)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ale::remesh::fixtures::{base, CENTRE};
    use crate::analysis::shape::particle_surface;

    /// Largest distance of a surface edge node from its chord's midpoint,
    /// relative to the chord, over the band `|z| < 0.5` about the centre (where a
    /// rotation about z moves the surface fastest).
    fn bulge(mesh: &QuadraticMesh) -> f64 {
        let mut worst: f64 = 0.0;
        for t in particle_surface(mesh) {
            for (a, b, e) in [(0, 1, 3), (1, 2, 4), (2, 0, 5)] {
                let mid: Point = std::array::from_fn(|k| 0.5 * (t[a][k] + t[b][k]));
                if (mid[2] - CENTRE[2]).abs() > 0.5 {
                    continue;
                }
                worst = worst.max(norm(sub(t[e], mid)) / norm(sub(t[a], t[b])));
            }
        }
        worst
    }

    fn motion(mesh: &QuadraticMesh) -> MeshMotion {
        let periodic = PeriodicMap::new(&mesh.linear).expect("periodic");
        MeshMotion::new(mesh, &periodic, &mesh.linear.vertices).expect("motion")
    }

    fn enclosed(mesh: &QuadraticMesh) -> f64 {
        crate::analysis::shape::enclosed_volume(&particle_surface(mesh))
    }

    /// RMS over the surface nodes of the distance from the unit sphere.
    fn roughness(mesh: &QuadraticMesh, nodes: &[u32]) -> f64 {
        let sum: f64 = nodes
            .iter()
            .map(|&n| (norm(sub(mesh.node(n), CENTRE)) - 1.0).powi(2))
            .sum();
        (sum / nodes.len() as f64).sqrt()
    }

    #[test]
    fn a_rigid_rotation_does_not_roughen_a_perturbed_sphere_and_keeps_its_volume() {
        // A node-to-node perturbation of the radius, ±1 % (deterministic).
        let mut mesh = base().clone();
        let mut m = motion(&mesh);
        let nodes = m.surface_nodes().to_vec();
        for &node in &nodes {
            let r = 1.0 + 0.01 * ((node as f64 * 12.9898).sin() * 43758.5453).fract();
            let p = mesh.node_mut(node);
            for a in 0..3 {
                p[a] = CENTRE[a] + r * (p[a] - CENTRE[a]);
            }
        }
        let (rough0, bulge0, volume0) = (roughness(&mesh, &nodes), bulge(&mesh), enclosed(&mesh));
        // Rotation about z (|u| = 0.5 on the equator): the exact motion rotates
        // the perturbed shape rigidly; the nodes must not drift with it, and an
        // explicit surface update would amplify it (Fourier argument of `surface_velocity`).
        let rotation = |x: Point| [-0.5 * (x[1] - CENTRE[1]), 0.5 * (x[0] - CENTRE[0]), 0.0];
        let dt = 0.05;
        for _ in 0..60 {
            let fluid = |n: u32| rotation(mesh.node(n));
            let v = m.velocity(&mesh, fluid, [0.0; 3], dt).expect("velocity");
            advance_mesh(&mut mesh, &v, dt);
        }
        let (rough1, bulge1, volume1) = (roughness(&mesh, &nodes), bulge(&mesh), enclosed(&mesh));
        assert!(rough1 < rough0, "roughness {rough0:.3e} -> {rough1:.3e}");
        assert!(bulge1 < bulge0 * 1.01, "bulge {bulge0:.4} -> {bulge1:.4}");
        assert!(
            ((volume1 - volume0) / volume0).abs() < 1e-6,
            "volume {volume0} -> {volume1}"
        );
    }

    #[test]
    fn an_affine_flow_moves_the_surface_nodes_with_the_flow() {
        let mesh = base().clone();
        let mut m = motion(&mesh);
        let strain = |x: Point| {
            let d = sub(x, CENTRE);
            [0.1 * d[1], 0.1 * d[0], 0.0]
        };
        let dt = 1e-4;
        let v = m
            .velocity(&mesh, |n| strain(mesh.node(n)), [0.0; 3], dt)
            .expect("velocity");
        let normals = m.surface_normals(&mesh);
        let (mut worst_normal, mut worst): (f64, f64) = (0.0, 0.0);
        for (&node, n) in m.surface_nodes().iter().zip(&normals) {
            let x = mesh.node(node);
            let got = v.nodes[node as usize];
            // Normal part: the kinematic condition; tangential part: the shape's
            // affine motion, here the flow itself.
            worst_normal = worst_normal.max((dot(got, *n) - dot(strain(x), *n)).abs());
            worst = worst.max(norm(sub(got, strain(x))));
        }
        // P2 surface of edge 0.3: the averaged nodal normal is accurate to O(h²);
        // the fit's regularisation takes about 1 % off the tangential part (|u| ≤ 0.1).
        assert!(
            worst_normal < 5e-3,
            "largest normal deviation {worst_normal:.2e}"
        );
        assert!(worst < 5e-3, "largest deviation {worst:.2e}");
    }
}
