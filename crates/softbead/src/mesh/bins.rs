//! A uniform grid of bins over axis-aligned boxes, for point queries: which of
//! the boxes may contain a point. Each box is entered in every bin it overlaps
//! (CSR lists); the bin width is chosen so that there is about one box per bin.
//! Used to locate points in cells (field transfer) and near surface patches
//! (surface remeshing).

use super::Point;

/// Largest number of bins along one axis.
const MAX_BINS_PER_AXIS: usize = 512;

/// A uniform grid of bins over the cells' bounding boxes (CSR lists of cells).
#[derive(Clone, Debug)]
pub(crate) struct BinGrid {
    lo: Point,
    inv_width: [f64; 3],
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl BinGrid {
    pub(crate) fn new(boxes: &[(Point, Point)]) -> Self {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let finite = |b: &(Point, Point)| b.0.iter().chain(&b.1).all(|x| x.is_finite());
        let mut num_finite = 0usize;
        for b in boxes.iter().filter(|b| finite(b)) {
            num_finite += 1;
            for a in 0..3 {
                lo[a] = lo[a].min(b.0[a]);
                hi[a] = hi[a].max(b.1[a]);
            }
        }
        if num_finite == 0 {
            return BinGrid {
                lo: [0.0; 3],
                inv_width: [0.0; 3],
                dims: [1, 1, 1],
                start: vec![0, 0],
                items: Vec::new(),
            };
        }
        let extent = [0, 1, 2].map(|a| hi[a] - lo[a]);
        let max_extent = extent.iter().copied().fold(0.0, f64::max);
        let mut width = (extent
            .iter()
            .map(|e| e.max(1e-3 * max_extent))
            .product::<f64>()
            / num_finite as f64)
            .cbrt();
        if !(width.is_finite() && width > 0.0) {
            width = max_extent.max(1.0);
        }
        let dims = extent.map(|e| ((e / width).ceil() as usize).clamp(1, MAX_BINS_PER_AXIS));
        let inv_width = [0, 1, 2].map(|a| {
            if extent[a] > 0.0 {
                dims[a] as f64 / extent[a]
            } else {
                0.0
            }
        });
        let mut grid = BinGrid {
            lo,
            inv_width,
            dims,
            start: Vec::new(),
            items: Vec::new(),
        };
        let num_bins = dims[0] * dims[1] * dims[2];
        let mut count = vec![0u32; num_bins + 1];
        let ranges: Vec<Option<[[usize; 2]; 3]>> = boxes
            .iter()
            .map(|b| finite(b).then(|| grid.range(b.0, b.1)))
            .collect();
        for r in ranges.iter().flatten() {
            grid.for_bins(r, |bin| count[bin + 1] += 1);
        }
        for b in 0..num_bins {
            count[b + 1] += count[b];
        }
        let mut next = count.clone();
        let mut items = vec![0u32; count[num_bins] as usize];
        for (k, r) in ranges.iter().enumerate() {
            if let Some(r) = r {
                grid.for_bins(r, |bin| {
                    items[next[bin] as usize] = k as u32;
                    next[bin] += 1;
                });
            }
        }
        grid.start = count;
        grid.items = items;
        grid
    }

    /// Bin coordinate of `x` along `a`, clamped into the grid.
    #[inline]
    fn clamped(&self, a: usize, x: f64) -> usize {
        let t = ((x - self.lo[a]) * self.inv_width[a]).floor();
        if t >= 0.0 {
            (t as usize).min(self.dims[a] - 1)
        } else {
            0
        }
    }

    fn range(&self, lo: Point, hi: Point) -> [[usize; 2]; 3] {
        [0, 1, 2].map(|a| [self.clamped(a, lo[a]), self.clamped(a, hi[a])])
    }

    fn for_bins(&self, r: &[[usize; 2]; 3], mut f: impl FnMut(usize)) {
        for i in r[0][0]..=r[0][1] {
            for j in r[1][0]..=r[1][1] {
                for k in r[2][0]..=r[2][1] {
                    f((i * self.dims[1] + j) * self.dims[2] + k);
                }
            }
        }
    }

    /// The cells whose boxes may contain `p` (empty outside the grid).
    #[inline]
    pub(crate) fn candidates(&self, p: Point) -> &[u32] {
        let mut idx = [0usize; 3];
        for a in 0..3 {
            let t = ((p[a] - self.lo[a]) * self.inv_width[a]).floor();
            // `!(t >= 0)` also rejects NaN.
            if !(t >= 0.0 && t <= self.dims[a] as f64) {
                return &[];
            }
            idx[a] = (t as usize).min(self.dims[a] - 1);
        }
        let bin = (idx[0] * self.dims[1] + idx[1]) * self.dims[2] + idx[2];
        &self.items[self.start[bin] as usize..self.start[bin + 1] as usize]
    }
}
