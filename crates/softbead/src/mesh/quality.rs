//! Tetrahedron quality: dihedral angles and the normalised radius ratio.
//!
//! For a cell with vertices `p0..p3`, edge vectors `a = p1−p0`, `b = p2−p0`,
//! `c = p3−p0`, signed volume `V = a·(b×c)/6` and face areas `A_i`:
//!
//! - the inradius is `r_in = 3V / Σ A_i`;
//! - the circumradius is `r_circ = |a|²(b×c) + |b|²(c×a) + |c|²(a×b)| / (12 V)`;
//! - the normalised radius ratio is `ρ = 3 r_in / r_circ = 108 V² / (Σ A_i · |…|)`,
//!   1 for the regular tetrahedron and → 0 for every degenerate shape (needles, caps,
//!   slivers). An inverted cell (`V < 0`) gets `−ρ`, so a positive threshold rejects it;
//! - the dihedral angle at the edge shared by faces `k` and `l` (with outward unit
//!   normals `n_k`, `n_l`) is `π − ∠(n_k, n_l)`, i.e. `cos θ = −n_k·n_l`; the regular
//!   tetrahedron has all six equal to `arccos(1/3) ≈ 70.53°`. Small and large
//!   dihedral angles spoil the conditioning of stiffness matrices (Shewchuk, "What is
//!   a good linear finite element?", 2002).

use super::mesher::MeshError;
use super::{cross, dot, norm, signed_volume, sub, Point, TetMesh, TET_FACES};
use std::fmt;

/// Quality measures of one cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellQuality {
    /// Smallest of the six dihedral angles, degrees.
    pub min_dihedral_deg: f64,
    /// Largest of the six dihedral angles, degrees.
    pub max_dihedral_deg: f64,
    /// Normalised radius ratio `3 r_in / r_circ` (1 regular, 0 degenerate, < 0 inverted).
    pub radius_ratio: f64,
}

/// The quality measures of a tetrahedron with vertices `p` (see the module docs).
/// A cell with coincident vertices gets ratio 0 and dihedral angles 0° and 180°.
pub fn cell_quality(p: [Point; 4]) -> CellQuality {
    let volume = signed_volume(p[0], p[1], p[2], p[3]);
    // Outward (for V > 0) area vectors of the faces, face i opposite vertex i.
    let area_vectors = TET_FACES.map(|[i, j, k]| {
        let n = cross(sub(p[j], p[i]), sub(p[k], p[i]));
        [0.5 * n[0], 0.5 * n[1], 0.5 * n[2]]
    });
    let areas = area_vectors.map(norm);
    let total_area: f64 = areas.iter().sum();
    let (a, b, c) = (sub(p[1], p[0]), sub(p[2], p[0]), sub(p[3], p[0]));
    let (bc, ca, ab) = (cross(b, c), cross(c, a), cross(a, b));
    let (la, lb, lc) = (dot(a, a), dot(b, b), dot(c, c));
    let circ = norm([
        la * bc[0] + lb * ca[0] + lc * ab[0],
        la * bc[1] + lb * ca[1] + lc * ab[1],
        la * bc[2] + lb * ca[2] + lc * ab[2],
    ]);
    let denominator = total_area * circ;
    let radius_ratio = if denominator > 0.0 && volume != 0.0 {
        (108.0 * volume * volume.abs() / denominator).clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let mut min_dihedral = f64::INFINITY;
    let mut max_dihedral = f64::NEG_INFINITY;
    for k in 0..4 {
        for l in k + 1..4 {
            let angle = if areas[k] > 0.0 && areas[l] > 0.0 {
                let cos = -dot(area_vectors[k], area_vectors[l]) / (areas[k] * areas[l]);
                cos.clamp(-1.0, 1.0).acos().to_degrees()
            } else {
                // A collapsed face: report the worst of both extremes.
                min_dihedral = 0.0;
                180.0
            };
            min_dihedral = min_dihedral.min(angle);
            max_dihedral = max_dihedral.max(angle);
        }
    }
    CellQuality {
        min_dihedral_deg: min_dihedral,
        max_dihedral_deg: max_dihedral,
        radius_ratio,
    }
}

/// Number of bins of [`QualityReport::radius_ratio_histogram`].
pub const NUM_HISTOGRAM_BINS: usize = 10;

/// Quality statistics of a mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct QualityReport {
    /// Number of cells.
    pub num_cells: usize,
    /// Smallest dihedral angle over all cells, degrees (+∞ for an empty mesh).
    pub min_dihedral_deg: f64,
    /// Largest dihedral angle over all cells, degrees (−∞ for an empty mesh).
    pub max_dihedral_deg: f64,
    /// Smallest radius ratio (+∞ for an empty mesh).
    pub min_radius_ratio: f64,
    /// Mean radius ratio (0 for an empty mesh).
    pub mean_radius_ratio: f64,
    /// The cell with the smallest radius ratio (`None` for an empty mesh).
    pub worst_cell: Option<usize>,
    /// Centroid of the worst cell.
    pub worst_centroid: Point,
    /// Cells per radius-ratio bin `[k/10, (k+1)/10)` (inverted cells in bin 0, ratio
    /// 1 in the last).
    pub radius_ratio_histogram: [usize; NUM_HISTOGRAM_BINS],
    /// Radius ratio below which 1 % of the cells lie.
    pub radius_ratio_p01: f64,
    /// Median radius ratio.
    pub radius_ratio_median: f64,
}

/// Quality statistics of every cell of `mesh`.
pub fn quality_report(mesh: &TetMesh) -> QualityReport {
    let mut report = QualityReport {
        num_cells: mesh.num_cells(),
        min_dihedral_deg: f64::INFINITY,
        max_dihedral_deg: f64::NEG_INFINITY,
        min_radius_ratio: f64::INFINITY,
        mean_radius_ratio: 0.0,
        worst_cell: None,
        worst_centroid: [0.0; 3],
        radius_ratio_histogram: [0; NUM_HISTOGRAM_BINS],
        radius_ratio_p01: f64::INFINITY,
        radius_ratio_median: f64::INFINITY,
    };
    let mut ratios = Vec::with_capacity(mesh.num_cells());
    for c in 0..mesh.num_cells() {
        let q = cell_quality(mesh.cell_points(c));
        report.min_dihedral_deg = report.min_dihedral_deg.min(q.min_dihedral_deg);
        report.max_dihedral_deg = report.max_dihedral_deg.max(q.max_dihedral_deg);
        if q.radius_ratio < report.min_radius_ratio {
            report.min_radius_ratio = q.radius_ratio;
            report.worst_cell = Some(c);
        }
        let bin = (q.radius_ratio * NUM_HISTOGRAM_BINS as f64).floor();
        report.radius_ratio_histogram[(bin.max(0.0) as usize).min(NUM_HISTOGRAM_BINS - 1)] += 1;
        ratios.push(q.radius_ratio);
    }
    if let Some(c) = report.worst_cell {
        let p = mesh.cell_points(c);
        report.worst_centroid = [0, 1, 2].map(|a| 0.25 * (p[0][a] + p[1][a] + p[2][a] + p[3][a]));
    }
    if !ratios.is_empty() {
        report.mean_radius_ratio = ratios.iter().sum::<f64>() / ratios.len() as f64;
        ratios.sort_unstable_by(f64::total_cmp);
        let quantile = |q: f64| ratios[(q * (ratios.len() - 1) as f64).round() as usize];
        report.radius_ratio_p01 = quantile(0.01);
        report.radius_ratio_median = quantile(0.5);
    }
    report
}

/// The quality report of `mesh`, or [`MeshError::LowQuality`] if some cell's radius
/// ratio is below `min_radius_ratio` (inverted cells always fail a positive threshold).
pub fn check_quality(mesh: &TetMesh, min_radius_ratio: f64) -> Result<QualityReport, MeshError> {
    let report = quality_report(mesh);
    match report.worst_cell {
        Some(cell) if report.min_radius_ratio < min_radius_ratio => Err(MeshError::LowQuality {
            radius_ratio: report.min_radius_ratio,
            threshold: min_radius_ratio,
            cell,
            centroid: report.worst_centroid,
        }),
        _ => Ok(report),
    }
}

impl fmt::Display for QualityReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{} cells", self.num_cells)?;
        writeln!(
            f,
            "dihedral angles: min {:.2}°, max {:.2}°",
            self.min_dihedral_deg, self.max_dihedral_deg
        )?;
        write!(
            f,
            "radius ratio: min {:.4}, 1% {:.4}, median {:.4}, mean {:.4}",
            self.min_radius_ratio,
            self.radius_ratio_p01,
            self.radius_ratio_median,
            self.mean_radius_ratio
        )?;
        if let Some(c) = self.worst_cell {
            let p = self.worst_centroid;
            write!(
                f,
                " (worst: cell {c} at ({:.4}, {:.4}, {:.4}))",
                p[0], p[1], p[2]
            )?;
        }
        writeln!(f)?;
        write!(f, "radius ratio histogram:")?;
        let width = 1.0 / NUM_HISTOGRAM_BINS as f64;
        for (k, n) in self.radius_ratio_histogram.iter().enumerate() {
            write!(
                f,
                "\n  [{:.1}, {:.1}) {n:>9}",
                k as f64 * width,
                (k + 1) as f64 * width
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{structured::box_mesh, BoxDomain, Subdomain};

    fn regular() -> [Point; 4] {
        let s = 1.0 / 2.0_f64.sqrt();
        [
            [1.0, 0.0, -s],
            [-1.0, 0.0, -s],
            [0.0, 1.0, s],
            [0.0, -1.0, s],
        ]
    }

    #[test]
    fn regular_tetrahedron_is_perfect() {
        let mut p = regular();
        if signed_volume(p[0], p[1], p[2], p[3]) < 0.0 {
            p.swap(2, 3);
        }
        let q = cell_quality(p);
        let expected = (1.0_f64 / 3.0).acos().to_degrees();
        assert!((expected - 70.528_779_365_509_3).abs() < 1e-10);
        assert!((q.radius_ratio - 1.0).abs() < 1e-14, "{q:?}");
        assert!((q.min_dihedral_deg - expected).abs() < 1e-10, "{q:?}");
        assert!((q.max_dihedral_deg - expected).abs() < 1e-10, "{q:?}");
        // Scale and translation invariance; inversion flips the sign of the ratio.
        let moved = p.map(|x| [3.0 * x[0] + 7.0, 3.0 * x[1] - 1.0, 3.0 * x[2]]);
        assert!((cell_quality(moved).radius_ratio - 1.0).abs() < 1e-13);
        p.swap(2, 3);
        assert!((cell_quality(p).radius_ratio + 1.0).abs() < 1e-14);
    }

    #[test]
    fn sliver_is_detected() {
        // Four points near a square's corners, alternately lifted by ±h: all edges
        // have decent length, but the volume vanishes with h.
        let h = 0.02;
        let mut p = [
            [1.0, 0.0, h],
            [0.0, 1.0, -h],
            [-1.0, 0.0, h],
            [0.0, -1.0, -h],
        ];
        if signed_volume(p[0], p[1], p[2], p[3]) < 0.0 {
            p.swap(2, 3);
        }
        let q = cell_quality(p);
        assert!(q.radius_ratio > 0.0 && q.radius_ratio < 0.1, "{q:?}");
        assert!(q.min_dihedral_deg < 5.0, "{q:?}");
        assert!(q.max_dihedral_deg > 175.0, "{q:?}");
        let flat = [[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
        assert_eq!(cell_quality(flat).radius_ratio, 0.0);
        let collapsed = [[0.0; 3]; 4];
        let q = cell_quality(collapsed);
        assert_eq!(q.radius_ratio, 0.0);
        assert_eq!((q.min_dihedral_deg, q.max_dihedral_deg), (0.0, 180.0));
    }

    #[test]
    fn report_and_threshold_on_kuhn_mesh() {
        let m = box_mesh(BoxDomain::new(2.0, 2.0, 2.0), [2, 2, 2], |_| false);
        let r = quality_report(&m);
        // Every Kuhn tetrahedron of a cube is congruent: dihedral angles 45°, 60°, 90°.
        assert_eq!(r.num_cells, 48);
        assert!((r.min_dihedral_deg - 45.0).abs() < 1e-10, "{r}");
        assert!((r.max_dihedral_deg - 90.0).abs() < 1e-10, "{r}");
        assert!((r.min_radius_ratio - r.mean_radius_ratio).abs() < 1e-12);
        assert_eq!(r.radius_ratio_histogram.iter().sum::<usize>(), 48);
        println!("{r}");
        check_quality(&m, 0.5).unwrap();
        match check_quality(&m, 0.9) {
            Err(MeshError::LowQuality {
                radius_ratio, cell, ..
            }) => {
                assert!(radius_ratio < 0.9 && cell < 48);
            }
            other => panic!("expected LowQuality, got {other:?}"),
        }
        let empty = TetMesh::new(m.domain, vec![], vec![], Vec::<Subdomain>::new());
        assert!(check_quality(&empty, 0.5).is_ok());
    }
}
