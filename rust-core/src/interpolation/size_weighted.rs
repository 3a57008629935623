//! `sizeWeighted`: inverse-distance interpolation over the cell centres inside a particle
//! (paper eq 16-17).

use std::ops::Range;
use std::sync::atomic::{AtomicU64, Ordering};

use nalgebra::Vector3;

use super::CandidateLists;
use crate::error::{check_finite, check_finite3, check_len, CouplingError, Result};
use crate::particles::{host_cell, ParticleView};

/// A cell centre closer than this fraction of the particle radius counts as "on" the particle
/// centre: the particle takes that cell's value (guards 1 / 0).
pub const EXACT_HIT_FRACTION: f64 = 1e-12;

/// Largest number of buckets per cell a [`CellCentreIndex`] may allocate.
const MAX_BUCKETS_PER_CELL: usize = 64;

/// Fraction of a host neighbourhood's exact radii (nearest other centre, bucket edge) a query
/// may use without the bucket scan; the 0.1 % left over absorbs the round-off of the distances
/// (see [`CellCentreIndex::for_each_inside_from`]).
const NEIGHBOURHOOD_SAFETY: f64 = 0.999;

/// Entries a bucket scan holds before visiting them (a coarse particle's sphere spans about
/// 25 candidates of which a few are inside; see [`CellCentreIndex::for_each_inside`]).
pub(crate) const SCAN_BUFFER: usize = 64;

/// Most centres one neighbourhood may examine when the index is built; a cell in a denser
/// cluster gets none (the bucket scan then serves its queries), which keeps building the index
/// O(n_cells) on strongly graded meshes.
const NEIGHBOURHOOD_SCAN_LIMIT: usize = 512;

/// The clearance of a cell whose neighbourhood is not listed (its queries scan the buckets).
const NOT_LISTED: f64 = -1.0;

/// A host cell's centre (m) and clearance (m, [`NOT_LISTED`] if none), as a query reads them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct HostEntry {
    cell: usize,
    centre: [f64; 3],
    clearance: f64,
}

/// Uniform-grid bucket index of the cell centres, built once per mesh.
///
/// The bounding box of the centres is cut into cubic buckets of edge `bucket_size` (m); each
/// bucket lists its cells in increasing cell index, so every query visits the cells in a fixed
/// order (deterministic sums).
#[derive(Debug, Clone)]
pub struct CellCentreIndex {
    /// The centre of each entry of `cells` (bucket order): a query reads them in sequence
    /// instead of gathering them by cell index.
    centres: Vec<[f64; 3]>,
    origin: [f64; 3],
    upper: [f64; 3],
    bucket_size: f64,
    dims: [usize; 3],
    starts: Vec<usize>,
    cells: Vec<usize>,
    /// Per row of buckets along x (row j + dims_y k), the bounds of its centres' y and z
    /// (m): `[y_min, y_max, z_min, z_max]`, `[inf, -inf, inf, -inf]` for an empty row. A scan
    /// passes over a row farther than r from the particle in y and z without reading it: on a
    /// grid of cubic cells, a sphere of r = h spans 3 x 3 rows of buckets, of which about pi
    /// reach it.
    row_bounds: Vec<[f64; 4]>,
    /// Per cell (cell order), for the queries from a host cell: its centre (m) and its
    /// clearance, a lower bound on the distance to every other centre (m; [`NOT_LISTED`] if
    /// the cell's neighbourhood is not listed).
    hosts: Vec<[f64; 4]>,
    /// Every centre within `reach` (m) of a listed cell's centre is in its `near` entries.
    reach: f64,
    /// Per cell plus one, the start of its entries in `near`.
    near_starts: Vec<usize>,
    /// Per cell, the positions in `cells` / `centres` of every centre within `reach` of its
    /// centre, itself included, ascending (the order of the bucket scan).
    near: Vec<u32>,
    /// Distinct per build ([`CellCentreIndex::id`]).
    id: u64,
}

/// The next [`CellCentreIndex::id`].
static NEXT_INDEX_ID: AtomicU64 = AtomicU64::new(0);

impl CellCentreIndex {
    /// Builds the index with a bucket edge close to the mean cell spacing,
    /// (bounding-box volume / n_cells)^(1/3).
    ///
    /// # Errors
    /// [`CouplingError::NonFinite`] for a non-finite centre; [`CouplingError::OutOfRange`]
    /// (`cell_centres`) if the extent of the bounding box overflows f64 (centres of about
    /// +-1e308 m).
    pub fn new(cell_centres: &[[f64; 3]]) -> Result<Self> {
        check_finite3("cell_centres", cell_centres)?;
        let (lo, hi) = bounds(cell_centres);
        let n = cell_centres.len().max(1);
        let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let longest = ext[0].max(ext[1]).max(ext[2]);
        if !longest.is_finite() {
            // Centres of about +-1e308: the extent overflows and no bucket edge would do.
            return Err(CouplingError::OutOfRange {
                key: "cell_centres",
                value: longest,
                valid: "a bounding box with a finite extent (< 1.8e308 m)",
            });
        }
        let mut h = if longest > 0.0 {
            let floor = longest * 1e-3;
            (ext.iter().map(|e| e.max(floor)).product::<f64>() / n as f64).cbrt()
        } else {
            1.0
        };
        if !(h.is_finite() && h > 0.0) {
            // The volume product over- or underflowed (extents near the ends of the f64 range):
            // the same edge computed relative to the longest extent.
            let floor = 1e-3;
            let relative = ext
                .iter()
                .map(|e| (e / longest).max(floor))
                .product::<f64>();
            h = longest * (relative / n as f64).cbrt();
        }
        while bucket_count(ext, h) > 8 * n {
            h *= 1.25;
        }
        Ok(Self::build(cell_centres, lo, ext, h))
    }

    /// Builds the index with a given bucket edge (m).
    ///
    /// # Errors
    /// [`CouplingError::NonFinite`]; [`CouplingError::OutOfRange`] (`bucketSize`) unless
    /// positive and large enough for at most 64 buckets per cell.
    pub fn with_bucket_size(cell_centres: &[[f64; 3]], bucket_size: f64) -> Result<Self> {
        check_finite3("cell_centres", cell_centres)?;
        let (lo, hi) = bounds(cell_centres);
        let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let limit = MAX_BUCKETS_PER_CELL * cell_centres.len().max(1);
        if !(bucket_size.is_finite() && bucket_size > 0.0) || bucket_count(ext, bucket_size) > limit
        {
            return Err(CouplingError::OutOfRange {
                key: "bucketSize",
                value: bucket_size,
                valid: "(0, inf) m, with at most 64 buckets per cell",
            });
        }
        Ok(Self::build(cell_centres, lo, ext, bucket_size))
    }

    fn build(cell_centres: &[[f64; 3]], origin: [f64; 3], ext: [f64; 3], h: f64) -> Self {
        let dims = ext.map(|e| dims_for(e, h));
        let mut index = Self {
            centres: cell_centres.to_vec(),
            origin,
            upper: [origin[0] + ext[0], origin[1] + ext[1], origin[2] + ext[2]],
            bucket_size: h,
            dims,
            starts: vec![0; dims[0] * dims[1] * dims[2] + 1],
            cells: vec![0; cell_centres.len()],
            row_bounds: vec![
                [
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY
                ];
                dims[1] * dims[2]
            ],
            hosts: Vec::new(),
            reach: NEIGHBOURHOOD_SAFETY * h,
            near_starts: Vec::new(),
            near: Vec::new(),
            id: NEXT_INDEX_ID.fetch_add(1, Ordering::Relaxed),
        };
        for x in cell_centres {
            let b = index.bucket_of(x);
            index.starts[b + 1] += 1;
        }
        for b in 1..index.starts.len() {
            index.starts[b] += index.starts[b - 1];
        }
        let mut fill = index.starts.clone();
        for (c, x) in cell_centres.iter().enumerate() {
            let b = index.bucket_of(x);
            index.cells[fill[b]] = c;
            index.centres[fill[b]] = *x;
            fill[b] += 1;
            let bounds = &mut index.row_bounds[b / dims[0]];
            *bounds = [
                bounds[0].min(x[1]),
                bounds[1].max(x[1]),
                bounds[2].min(x[2]),
                bounds[3].max(x[2]),
            ];
        }
        (index.hosts, index.near_starts, index.near) = neighbourhoods(&index, cell_centres);
        index
    }

    /// Number of cells indexed.
    #[must_use]
    pub fn n_cells(&self) -> usize {
        self.centres.len()
    }

    /// Bucket edge, m.
    #[must_use]
    pub fn bucket_size(&self) -> f64 {
        self.bucket_size
    }

    /// `true` if the ball of radius `r` (m) about `x` reaches the bounding box of the centres.
    #[must_use]
    pub fn ball_reaches(&self, x: [f64; 3], r: f64) -> bool {
        !self.centres.is_empty()
            && (0..3).all(|a| x[a] + r >= self.origin[a] && x[a] - r <= self.upper[a])
    }

    fn axis_bucket(&self, axis: usize, x: f64) -> usize {
        // `as` truncates towards zero and saturates (NaN to 0): clamped to the grid this equals
        // floor-then-clamp for every input, without a call to libm's floor in the query.
        let t = ((x - self.origin[axis]) / self.bucket_size) as usize;
        t.min(self.dims[axis] - 1)
    }

    /// The host-cell entry of a query (see [`CellCentreIndex::for_each_inside_from`]); `None`
    /// for a cell outside the index (`-1`: not on this rank). A caller with many particles
    /// gathers these first, in one loop whose loads do not wait for each other: right after
    /// the fluid solve they mostly miss the cache.
    pub(crate) fn host_entry(&self, cell: i32) -> Option<HostEntry> {
        let cell = usize::try_from(cell).ok()?;
        let &[x, y, z, clearance] = self.hosts.get(cell)?;
        Some(HostEntry {
            cell,
            centre: [x, y, z],
            clearance,
        })
    }

    /// As [`CellCentreIndex::for_each_inside`], with the entry of a cell `host` (any cell of
    /// the index, the particle's host cell in practice) that may save the bucket scan. A centre
    /// inside the sphere is within |x - x_host| + r of the host centre, so:
    /// - below the host's clearance (every other centre is farther) only the host centre can
    ///   lie inside;
    /// - below the index's reach, only the centres listed for the host can, visited in the
    ///   scan's order.
    ///
    /// Each candidate is tested with the same arithmetic as in the scan: same visits, same
    /// order, same distances to the bit. `None`, or a sphere too large, scans the buckets.
    pub(crate) fn for_each_inside_from(
        &self,
        host: Option<HostEntry>,
        x: [f64; 3],
        r: f64,
        mut visit: impl FnMut(usize, f64),
    ) {
        if !self.host_decides(host, x, r, &mut visit) {
            self.for_each_inside(x, r, visit);
        }
    }

    /// The host-cell part of [`CellCentreIndex::for_each_inside_from`]: visits the centres
    /// inside the sphere and returns `true` when the host's clearance or its listed
    /// neighbourhood settles the query, else visits nothing and returns `false` (the caller
    /// then scans).
    #[inline]
    pub(crate) fn host_decides(
        &self,
        host: Option<HostEntry>,
        x: [f64; 3],
        r: f64,
        visit: &mut impl FnMut(usize, f64),
    ) -> bool {
        let r2 = r * r;
        let (Some(host), true) = (host, r2.is_normal()) else {
            return false;
        };
        // |x - x_host| + r < limit, tested as d^2 < (limit - r)^2: no square root before the
        // branch (the 0.1 % margin of the limits covers the different round-off).
        let p = Vector3::from(x);
        let d2 = (Vector3::from(host.centre) - p).norm_squared();
        let room = host.clearance - r;
        if room > 0.0 && d2 < room * room {
            if d2 <= r2 {
                visit(host.cell, d2.sqrt());
            }
            return true;
        }
        let room = self.reach - r;
        if host.clearance != NOT_LISTED && room > 0.0 && d2 < room * room {
            let listed = self.near_starts[host.cell]..self.near_starts[host.cell + 1];
            for &k in &self.near[listed] {
                let k = k as usize;
                let d2 = (Vector3::from(self.centres[k]) - p).norm_squared();
                if d2 <= r2 {
                    visit(self.cells[k], d2.sqrt());
                }
            }
            return true;
        }
        false
    }

    /// Calls `found(cell, centre)` for every centre with |x - x_c| <= `reach` (m), in the
    /// order of [`CellCentreIndex::for_each_inside`]'s visits: a particle's candidate list
    /// ([`CandidateLists`](super::CandidateLists)). `reach^2` must be a normal number (the
    /// callers check).
    pub(crate) fn for_each_within(
        &self,
        x: [f64; 3],
        reach: f64,
        mut found: impl FnMut(usize, [f64; 3]),
    ) {
        let p = Vector3::from(x);
        let reach2 = reach * reach;
        self.for_each_bucket_run(x, reach, Some(reach2), |run| {
            for q in run {
                let centre = self.centres[q];
                if (Vector3::from(centre) - p).norm_squared() <= reach2 {
                    found(self.cells[q], centre);
                }
            }
        });
    }

    /// Identifies this index (and its clones) among those built in this process: a
    /// [`CandidateLists`](super::CandidateLists) holds positions into one index.
    pub(crate) fn id(&self) -> u64 {
        self.id
    }

    fn bucket_of(&self, x: &[f64; 3]) -> usize {
        let [i, j, k] = [0, 1, 2].map(|a| self.axis_bucket(a, x[a]));
        i + self.dims[0] * (j + self.dims[1] * k)
    }

    /// Calls `visit(cell, distance)` for every cell centre with |x - x_c| <= r, in bucket order
    /// and increasing cell index within a bucket.
    ///
    /// The buckets of one row along x are consecutive, so their entries are one contiguous run:
    /// each run's distances are computed without a branch, the entries inside written to a
    /// small buffer whose end advances only for them, and the buffer visited in the scan's
    /// order. A coarse particle's sphere (r about a cell) spans about 25 centres of 3^3
    /// buckets and holds about four: a branch per centre, taken at random, cost a third of
    /// the scan.
    pub(crate) fn for_each_inside(&self, x: [f64; 3], r: f64, mut visit: impl FnMut(usize, f64)) {
        let p = Vector3::from(x);
        let r2 = r * r;
        if !r2.is_normal() {
            // r^2 overflows (r > ~1.3e154 m) or is subnormal: compare and measure in units of
            // r, so that the distances stay exact to round-off instead of becoming inf (or 0).
            self.for_each_bucket_run(x, r, None, |run| {
                for q in run {
                    let d2 = ((Vector3::from(self.centres[q]) - p) / r).norm_squared();
                    if d2 <= 1.0 {
                        visit(self.cells[q], r * d2.sqrt());
                    }
                }
            });
            return;
        }
        let mut picked = [(0_usize, 0.0_f64); SCAN_BUFFER];
        let mut n_picked = 0;
        self.for_each_bucket_run(x, r, Some(r2), |run| {
            if n_picked + run.len() > SCAN_BUFFER {
                // Too many for the buffer: what it holds first, then this run one by one if it
                // alone would overflow it (a sphere of many cells).
                for &(q, d2) in &picked[..n_picked] {
                    visit(self.cells[q], d2.sqrt());
                }
                n_picked = 0;
                if run.len() > SCAN_BUFFER {
                    for q in run {
                        let d2 = (Vector3::from(self.centres[q]) - p).norm_squared();
                        if d2 <= r2 {
                            visit(self.cells[q], d2.sqrt());
                        }
                    }
                    return;
                }
            }
            for q in run {
                let d2 = (Vector3::from(self.centres[q]) - p).norm_squared();
                // n_picked < SCAN_BUFFER here (checked for the whole run above): the mask only
                // spares the bounds check.
                picked[n_picked % SCAN_BUFFER] = (q, d2);
                n_picked += usize::from(d2 <= r2);
            }
        });
        for &(q, d2) in &picked[..n_picked] {
            visit(self.cells[q], d2.sqrt());
        }
    }

    /// Calls `scan(run)` for each row along x of the buckets that the box of half-edge `r`
    /// (m) about `x` touches, in bucket order: `run` is the positions of that row's entries in
    /// `cells` / `centres`, contiguous because the buckets of a row are consecutive.
    ///
    /// With `r2` (r^2, m^2) a row is passed over when its bounds in y and z alone put every
    /// centre of it farther than that: with dy, dz the distances from `x` to the row's ranges,
    /// a centre's squared distance as the scans compute it, (dx^2 + dy_c^2) + dz_c^2, is at
    /// least dy^2 + dz^2 in floating point too (each rounding is monotone and every term is
    /// non-negative), so no centre with d^2 <= r2 is ever passed over.
    #[inline]
    fn for_each_bucket_run(
        &self,
        x: [f64; 3],
        r: f64,
        r2: Option<f64>,
        mut scan: impl FnMut(Range<usize>),
    ) {
        let lo = [0, 1, 2].map(|a| self.axis_bucket(a, x[a] - r));
        let hi = [0, 1, 2].map(|a| self.axis_bucket(a, x[a] + r));
        for k in lo[2]..=hi[2] {
            for j in lo[1]..=hi[1] {
                let row = j + self.dims[1] * k;
                if let Some(r2) = r2 {
                    let [y_min, y_max, z_min, z_max] = self.row_bounds[row];
                    // An empty row's bounds make both distances +inf.
                    let dy = (y_min - x[1]).max(x[1] - y_max).max(0.0);
                    let dz = (z_min - x[2]).max(x[2] - z_max).max(0.0);
                    if dy * dy + dz * dz > r2 {
                        continue;
                    }
                }
                let first = self.dims[0] * row;
                scan(self.starts[first + lo[0]]..self.starts[first + hi[0] + 1]);
            }
        }
    }

    /// The scan as first written, bucket by bucket with a branch per centre: the reference
    /// the run-wise [`CellCentreIndex::for_each_inside`] must equal (tests).
    #[cfg(test)]
    fn for_each_inside_by_bucket(&self, x: [f64; 3], r: f64, mut visit: impl FnMut(usize, f64)) {
        let lo = [0, 1, 2].map(|a| self.axis_bucket(a, x[a] - r));
        let hi = [0, 1, 2].map(|a| self.axis_bucket(a, x[a] + r));
        let p = Vector3::from(x);
        let r2 = r * r;
        let scaled = !r2.is_normal();
        for k in lo[2]..=hi[2] {
            for j in lo[1]..=hi[1] {
                for i in lo[0]..=hi[0] {
                    let b = i + self.dims[0] * (j + self.dims[1] * k);
                    let bucket = self.starts[b]..self.starts[b + 1];
                    for (&c, &centre) in
                        self.cells[bucket.clone()].iter().zip(&self.centres[bucket])
                    {
                        let delta = Vector3::from(centre) - p;
                        if scaled {
                            let d2 = (delta / r).norm_squared();
                            if d2 <= 1.0 {
                                visit(c, r * d2.sqrt());
                            }
                        } else {
                            let d2 = delta.norm_squared();
                            if d2 <= r2 {
                                visit(c, d2.sqrt());
                            }
                        }
                    }
                }
            }
        }
    }
}

/// The host neighbourhoods of [`CellCentreIndex`]: per cell its centre and clearance, and the
/// lists. For cell c with centre x_c in bucket B, the 3x3x3 buckets around B hold every centre
/// within the bucket edge h of x_c (x_c lies in B, so a centre two buckets away is farther than
/// h along one axis). From them: the clearance, 0.999 min(nearest other centre, h), and the
/// list of the centres within h (the index's reach is 0.999 h), in the bucket scan's order.
/// Not listed: a cell with more than [`NEIGHBOURHOOD_SCAN_LIMIT`] centres around, and every
/// cell where h is below 1e-9 of the coordinates' magnitude (their round-off would then be
/// comparable to the margin).
fn neighbourhoods(
    index: &CellCentreIndex,
    cell_centres: &[[f64; 3]],
) -> (Vec<[f64; 4]>, Vec<usize>, Vec<u32>) {
    let h = index.bucket_size;
    let magnitude = cell_centres
        .iter()
        .flat_map(|x| x.iter().map(|v| v.abs()))
        .fold(0.0, f64::max);
    // Positions are stored as u32 (the mesh's cells are u32 indices).
    let usable = h.is_finite() && h > 1e-9 * magnitude && u32::try_from(index.n_cells()).is_ok();
    let mut hosts = Vec::with_capacity(cell_centres.len());
    let mut near_starts = Vec::with_capacity(cell_centres.len() + 1);
    let mut near: Vec<u32> = Vec::new();
    for (c, &x) in cell_centres.iter().enumerate() {
        let start = near.len();
        near_starts.push(start);
        let own = [0, 1, 2].map(|a| index.axis_bucket(a, x[a]));
        let lo = own.map(|b| b.saturating_sub(1));
        let hi = [0, 1, 2].map(|a| (own[a] + 1).min(index.dims[a] - 1));
        let p = Vector3::from(x);
        let (mut nearest, mut examined, mut complete) = (h, 0, usable);
        'rows: for k in lo[2]..=hi[2] {
            for j in lo[1]..=hi[1] {
                let row = index.dims[0] * (j + index.dims[1] * k);
                let bucket = index.starts[row + lo[0]]..index.starts[row + hi[0] + 1];
                examined += bucket.len();
                if !complete || examined > NEIGHBOURHOOD_SCAN_LIMIT {
                    near.truncate(start);
                    complete = false;
                    break 'rows;
                }
                for position in bucket {
                    let d = (Vector3::from(index.centres[position]) - p).norm();
                    if d <= h {
                        near.push(position as u32); // fits: checked by `usable`
                        if index.cells[position] != c {
                            nearest = nearest.min(d);
                        }
                    }
                }
            }
        }
        let clearance = if complete {
            NEIGHBOURHOOD_SAFETY * nearest
        } else {
            NOT_LISTED
        };
        hosts.push([x[0], x[1], x[2], clearance]);
    }
    near_starts.push(near.len());
    (hosts, near_starts, near)
}

fn bounds(centres: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for x in centres {
        for a in 0..3 {
            lo[a] = lo[a].min(x[a]);
            hi[a] = hi[a].max(x[a]);
        }
    }
    if centres.is_empty() {
        ([0.0; 3], [0.0; 3])
    } else {
        (lo, hi)
    }
}

fn dims_for(extent: f64, h: f64) -> usize {
    let d = (extent / h).floor() + 1.0;
    if d < 1e9 {
        d as usize
    } else {
        usize::MAX / 4
    }
}

fn bucket_count(ext: [f64; 3], h: f64) -> usize {
    ext.iter()
        .map(|&e| dims_for(e, h))
        .fold(1usize, |acc, d| acc.saturating_mul(d))
}

/// Size-weighted interpolation (paper eq 16-17).
///
/// For particle p of radius r_p (m) at x_p, the cells whose centres x_i lie inside the sphere
/// (|x_p - x_i| <= r_p) get the weights
///
/// w_i = (1 / |x_p - x_i|) / sum_j (1 / |x_p - x_j|),   u(x_p) = sum_i w_i u_i.
///
/// If no centre lies inside (particle smaller than the cells), the host-cell value is used; a
/// centre within 1e-12 r_p of x_p is taken as exactly hit and its value used alone (guarding
/// 1 / 0). Particles not on this rank (`cell == -1`) get zero. Weights sum to one, so a constant
/// field is reproduced; a linear field is reproduced where the inside centres are symmetric about
/// x_p.
#[derive(Debug, Clone, Copy, Default)]
pub struct SizeWeighted;

impl SizeWeighted {
    /// Interpolates a vector cell field (one entry per indexed cell) to every particle.
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`], [`CouplingError::InvalidCell`],
    /// [`CouplingError::NonFinite`]. `out` is untouched on error.
    pub fn interpolate_vector(
        particles: &ParticleView,
        index: &CellCentreIndex,
        field: &[[f64; 3]],
        out: &mut [[f64; 3]],
    ) -> Result<()> {
        check_len("field", index.n_cells(), field.len())?;
        check_finite3("field", field)?;
        check_inputs(particles, index, out.len())?;
        for (i, o) in out.iter_mut().enumerate() {
            *o = interpolate(
                particles,
                index,
                i,
                |c| Vector3::from(field[c]),
                Vector3::zeros(),
            )
            .into();
        }
        Ok(())
    }

    /// Interpolates a scalar cell field to every particle (as
    /// [`SizeWeighted::interpolate_vector`]).
    ///
    /// # Errors
    /// As [`SizeWeighted::interpolate_vector`].
    pub fn interpolate_scalar(
        particles: &ParticleView,
        index: &CellCentreIndex,
        field: &[f64],
        out: &mut [f64],
    ) -> Result<()> {
        check_len("field", index.n_cells(), field.len())?;
        check_finite("field", field)?;
        check_inputs(particles, index, out.len())?;
        for (i, o) in out.iter_mut().enumerate() {
            *o = interpolate(particles, index, i, |c| field[c], 0.0);
        }
        Ok(())
    }

    /// Diagnostic: the (cell, weight) pairs used for a particle of `radius` (m) at `position`
    /// (m), written into `out` (cleared first; its capacity is reused). Empty if no centre lies
    /// inside (the caller's fallback is the host cell); a single `(cell, 1.0)` on an exact hit.
    ///
    /// # Errors
    /// [`CouplingError::NonFinite`] / [`CouplingError::OutOfRange`] for a bad position or radius.
    pub fn weights(
        index: &CellCentreIndex,
        position: [f64; 3],
        radius: f64,
        out: &mut Vec<(usize, f64)>,
    ) -> Result<()> {
        check_finite3("position", &[position])?;
        if !(radius.is_finite() && radius > 0.0) {
            return Err(CouplingError::OutOfRange {
                key: "radius",
                value: radius,
                valid: "(0, inf) m",
            });
        }
        out.clear();
        let mut exact = None;
        let mut sum = 0.0;
        index.for_each_inside(position, radius, |c, d| {
            if d <= EXACT_HIT_FRACTION * radius {
                exact.get_or_insert(c);
            } else if exact.is_none() {
                out.push((c, 1.0 / d));
                sum += 1.0 / d;
            }
        });
        if let Some(c) = exact {
            out.clear();
            out.push((c, 1.0));
        } else {
            for (_, w) in out.iter_mut() {
                *w /= sum;
            }
        }
        Ok(())
    }
}

/// Entries per particle of the partial sums of [`SizeWeighted::partial_sums_vector`].
pub const PARTIAL_WIDTH: usize = 8;

impl SizeWeighted {
    /// Eq 17 on a decomposed mesh, step 1: for every particle slot with a radius (whatever its
    /// host rank), the sums over the cell centres of *this rank* inside the sphere:
    /// `[sum w, sum w u_x, sum w u_y, sum w u_z, exact hits, sum of exact-hit u (3)]`,
    /// w = 1 / |x_p - x_i|. Summed over the ranks (the caller's all-reduce) and passed to
    /// [`SizeWeighted::finish_vector`] on the host rank, they give exactly the serial result,
    /// cell centres on the other side of a processor boundary included. Particles whose sphere
    /// misses this rank's bounding box cost one box test.
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`], [`CouplingError::NonFinite`].
    pub fn partial_sums_vector(
        particles: &ParticleView,
        index: &CellCentreIndex,
        field: &[[f64; 3]],
        partial: &mut [[f64; PARTIAL_WIDTH]],
    ) -> Result<()> {
        check_partial_inputs(particles, index, field, partial.len())?;
        for (i, out) in partial.iter_mut().enumerate() {
            *out = [0.0; PARTIAL_WIDTH];
            add_centres_inside(
                particles,
                index,
                None,
                i,
                &[field],
                std::slice::from_mut(out),
            );
        }
        Ok(())
    }

    /// Step 2: the interpolated value of every particle hosted on this rank from the partial
    /// sums over all ranks (exact hit, else the weighted mean, else the host-cell value); zero
    /// for particles not on this rank.
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`], [`CouplingError::InvalidCell`],
    /// [`CouplingError::NonFinite`].
    pub fn finish_vector(
        particles: &ParticleView,
        index: &CellCentreIndex,
        field: &[[f64; 3]],
        partial: &[[f64; PARTIAL_WIDTH]],
        out: &mut [[f64; 3]],
    ) -> Result<()> {
        Self::finish_vectors(particles, index, &[field], partial, &mut [out])
    }

    /// Step 2 for several fields at once, from the partial sums of
    /// [`SizeWeightedStencil::partial_sums_vectors`](super::SizeWeightedStencil::partial_sums_vectors)
    /// (row `i k + j`: particle i, field j); `outs[j]` gets field j's values. The host cells
    /// are checked once for all the fields.
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`] (`fields` and `outs` differ in number, or a length),
    /// [`CouplingError::InvalidCell`], [`CouplingError::NonFinite`]. On error the outputs may
    /// be partly written (the bridge turns it into a FatalError).
    pub fn finish_vectors(
        particles: &ParticleView,
        index: &CellCentreIndex,
        fields: &[&[[f64; 3]]],
        partial: &[[f64; PARTIAL_WIDTH]],
        outs: &mut [&mut [[f64; 3]]],
    ) -> Result<()> {
        let k = fields.len();
        check_len("outs", k, outs.len())?;
        check_len("partial", particles.len() * k, partial.len())?;
        for (field, out) in fields.iter().zip(outs.iter()) {
            check_len("field", index.n_cells(), field.len())?;
            check_len("out", particles.len(), out.len())?;
        }
        // Every host cell is checked before anything is written (the outputs' lengths above).
        check_inputs(particles, index, particles.len())?;
        for i in 0..particles.len() {
            let host = usize::try_from(particles.cells[i]).ok(); // < n_cells: checked
            for (j, (field, out)) in fields.iter().zip(outs.iter_mut()).enumerate() {
                out[i] = match host {
                    Some(host) => value_from_partial(&partial[i * k + j], field, host, i)?,
                    None => [0.0; 3],
                };
            }
        }
        Ok(())
    }

    /// Eq 17 for several fields at once when this rank holds the whole mesh (a serial run):
    /// the partial sums of each particle stay in registers and are finished at once, with no
    /// partial-sum rows written and read back and one check of the particles. Each value is
    /// bitwise what [`SizeWeightedStencil::partial_sums_vectors`](super::SizeWeightedStencil::partial_sums_vectors)
    /// followed by [`SizeWeighted::finish_vectors`] gives (the same sums in the same order);
    /// zero for a particle outside the mesh. One search per particle for up to
    /// [`FIELDS_PER_SEARCH`] fields.
    ///
    /// The fields are not checked cell by cell beforehand (a coupling step would pay a pass over
    /// every field for the few cells the particles reach): every result is checked instead,
    /// which a non-finite value in a cell it reads makes non-finite, and only then are the
    /// fields searched, to name the first bad cell.
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`], [`CouplingError::InvalidCell`] (nothing written),
    /// [`CouplingError::NonFinite`] (`field` and its first bad cell when a field holds a NaN or
    /// an infinity, else `partial` and the particle; the outputs may then be partly written).
    pub fn interpolate_vectors(
        particles: &ParticleView,
        index: &CellCentreIndex,
        fields: &[&[[f64; 3]]],
        outs: &mut [&mut [[f64; 3]]],
    ) -> Result<()> {
        interpolate_vectors_searching(particles, index, None, fields, outs)
    }

    /// [`SizeWeighted::interpolate_vectors`] with each particle's candidate centres kept in
    /// `candidates` between calls (a coupled run's steps): the same values to the bit, the
    /// bucket scan done again only for the particles that have moved beyond their lists' skin
    /// (see [`CandidateLists`]).
    ///
    /// # Errors
    /// As [`SizeWeighted::interpolate_vectors`].
    pub fn interpolate_vectors_with(
        candidates: &mut CandidateLists,
        particles: &ParticleView,
        index: &CellCentreIndex,
        fields: &[&[[f64; 3]]],
        outs: &mut [&mut [[f64; 3]]],
    ) -> Result<()> {
        interpolate_vectors_searching(particles, index, Some(candidates), fields, outs)
    }
}

/// [`SizeWeighted::interpolate_vectors`], searching the index directly or through `candidates`.
fn interpolate_vectors_searching(
    particles: &ParticleView,
    index: &CellCentreIndex,
    mut candidates: Option<&mut CandidateLists>,
    fields: &[&[[f64; 3]]],
    outs: &mut [&mut [[f64; 3]]],
) -> Result<()> {
    check_len("outs", fields.len(), outs.len())?;
    for (field, out) in fields.iter().zip(outs.iter()) {
        check_len("field", index.n_cells(), field.len())?;
        check_len("out", particles.len(), out.len())?;
    }
    check_inputs(particles, index, particles.len())?;
    let named = |error: CouplingError| {
        fields
            .iter()
            .try_for_each(|field| check_finite3("field", field))
            .err()
            .unwrap_or(error)
    };
    for (fields, outs) in fields
        .chunks(FIELDS_PER_SEARCH)
        .zip(outs.chunks_mut(FIELDS_PER_SEARCH))
    {
        if let Some(candidates) = candidates.as_deref_mut() {
            candidates.begin(index, particles.len());
        }
        for i in 0..particles.len() {
            let Some(host) = usize::try_from(particles.cells[i]).ok() else {
                for out in outs.iter_mut() {
                    out[i] = [0.0; 3];
                }
                continue;
            };
            let mut sums = [[0.0; PARTIAL_WIDTH]; FIELDS_PER_SEARCH];
            add_centres_inside(
                particles,
                index,
                candidates.as_deref_mut(),
                i,
                fields,
                &mut sums,
            );
            for ((sum, field), out) in sums.iter().zip(fields).zip(outs.iter_mut()) {
                out[i] = value_from_partial(sum, field, host, i).map_err(named)?;
            }
        }
    }
    Ok(())
}

/// Fields that [`SizeWeighted::interpolate_vectors`] sums in one search (a coupling step has at
/// most three: U, grad p, Du/Dt).
pub const FIELDS_PER_SEARCH: usize = 3;

/// Eq 17 from one particle's partial sums `s` (summed over the ranks): the exact hits' mean,
/// else the inverse-distance mean, else the host cell's value.
///
/// # Errors
/// [`CouplingError::NonFinite`] for particle `i` if the result is not finite.
#[inline]
fn value_from_partial(
    s: &[f64; PARTIAL_WIDTH],
    field: &[[f64; 3]],
    host: usize,
    i: usize,
) -> Result<[f64; 3]> {
    let v = if s[4] > 0.0 {
        [s[5] / s[4], s[6] / s[4], s[7] / s[4]]
    } else if s[0] > 0.0 {
        [s[1] / s[0], s[2] / s[0], s[3] / s[0]]
    } else {
        field[host]
    };
    if v.iter().all(|c| c.is_finite()) {
        Ok(v)
    } else {
        Err(CouplingError::NonFinite {
            what: "partial",
            index: i,
        })
    }
}

/// Adds the centres inside particle `i`'s sphere to its partial sums `sums[j]` of `fields[j]`
/// (nothing for an empty slot or a sphere that misses this rank's centres), in the search's
/// order; through `candidates` (slot i of its pass) when given.
#[inline]
pub(crate) fn add_centres_inside(
    particles: &ParticleView,
    index: &CellCentreIndex,
    candidates: Option<&mut CandidateLists>,
    i: usize,
    fields: &[&[[f64; 3]]],
    sums: &mut [[f64; PARTIAL_WIDTH]],
) {
    let (x, r) = (particles.positions[i], particles.radii[i]);
    if r <= 0.0 || !index.ball_reaches(x, r) {
        return;
    }
    let visit = |c: usize, d: f64| {
        let exact = d <= EXACT_HIT_FRACTION * r;
        let w = if exact { 0.0 } else { 1.0 / d };
        for (sum, field) in sums.iter_mut().zip(fields) {
            add_to_partial(sum, exact, w, field[c]);
        }
    };
    match candidates {
        Some(candidates) => {
            let host = || index.host_entry(particles.cells[i]);
            candidates.for_each_inside(index, i, host, x, r, visit);
        }
        None => index.for_each_inside_from(index.host_entry(particles.cells[i]), x, r, visit),
    }
}

/// Adds one centre's value `u` to a particle's partial sums: to the exact-hit count and sum, or
/// with the inverse-distance weight `w` (1/m) to the weighted ones.
#[inline]
pub(crate) fn add_to_partial(out: &mut [f64; PARTIAL_WIDTH], exact: bool, w: f64, u: [f64; 3]) {
    if exact {
        out[4] += 1.0;
        out[5] += u[0];
        out[6] += u[1];
        out[7] += u[2];
    } else {
        out[0] += w;
        out[1] += w * u[0];
        out[2] += w * u[1];
        out[3] += w * u[2];
    }
}

/// The checks of the partial-sum step: lengths and a finite field.
pub(crate) fn check_partial_inputs(
    particles: &ParticleView,
    index: &CellCentreIndex,
    field: &[[f64; 3]],
    n_partial: usize,
) -> Result<()> {
    particles.check_lengths()?;
    check_len("field", index.n_cells(), field.len())?;
    check_len("partial", particles.len(), n_partial)?;
    check_finite3("field", field)
}

fn check_inputs(particles: &ParticleView, index: &CellCentreIndex, n_out: usize) -> Result<()> {
    particles.check_lengths()?;
    check_len("out", particles.len(), n_out)?;
    for i in 0..particles.len() {
        host_cell(particles.cells, i, index.n_cells())?;
    }
    Ok(())
}

/// Eq 17 for particle `i` (inputs validated).
fn interpolate<V>(
    particles: &ParticleView,
    index: &CellCentreIndex,
    i: usize,
    value: impl Fn(usize) -> V,
    zero: V,
) -> V
where
    V: Copy + std::ops::Add<Output = V> + std::ops::Mul<f64, Output = V>,
{
    let Ok(Some(host)) = host_cell(particles.cells, i, index.n_cells()) else {
        return zero;
    };
    let r = particles.radii[i];
    let mut exact = None;
    let mut sum_w = 0.0;
    let mut sum_wu = zero;
    let entry = index.host_entry(particles.cells[i]);
    index.for_each_inside_from(entry, particles.positions[i], r, |c, d| {
        if d <= EXACT_HIT_FRACTION * r {
            exact.get_or_insert(c);
        } else {
            let w = 1.0 / d;
            sum_w += w;
            sum_wu = sum_wu + value(c) * w;
        }
    });
    match exact {
        Some(c) => value(c),
        None if sum_w > 0.0 => sum_wu * (1.0 / sum_w),
        None => value(host),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::BoxMesh;
    use crate::test_util::SplitMix64;

    fn linear(x: &[f64; 3]) -> [f64; 3] {
        [
            1.0 + 2.0 * x[0] - 3.0 * x[1] + 0.5 * x[2],
            -x[2],
            4.0 * x[0] + x[1],
        ]
    }

    fn one(pos: [f64; 3], r: f64, cell: i32) -> (Vec<[f64; 3]>, Vec<f64>, Vec<i32>) {
        (vec![pos], vec![r], vec![cell])
    }

    fn interp(
        index: &CellCentreIndex,
        field: &[[f64; 3]],
        pos: [f64; 3],
        r: f64,
        cell: i32,
    ) -> [f64; 3] {
        let (p, rr, c) = one(pos, r, cell);
        let view = ParticleView::new(&p, &p, &rr, &c).unwrap();
        let mut out = [[f64::NAN; 3]];
        SizeWeighted::interpolate_vector(&view, index, field, &mut out).unwrap();
        out[0]
    }

    fn close3(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() <= tol * (1.0 + b[k].abs()))
    }

    #[test]
    fn weights_sum_to_one() {
        let m = BoxMesh::new(8, 7, 6, 0.01);
        let index = CellCentreIndex::new(&m.centres).unwrap();
        let mut rng = SplitMix64::new(1);
        let mut w = Vec::new();
        let mut nonempty = 0;
        for _ in 0..200 {
            let x = [
                rng.range(0.0, 0.08),
                rng.range(0.0, 0.07),
                rng.range(0.0, 0.06),
            ];
            SizeWeighted::weights(&index, x, rng.range(0.002, 0.02), &mut w).unwrap();
            if !w.is_empty() {
                nonempty += 1;
                let s: f64 = w.iter().map(|(_, w)| w).sum();
                assert!((s - 1.0).abs() < 1e-14);
                assert!(w.iter().all(|&(_, w)| w > 0.0 && w <= 1.0));
            }
        }
        assert!(nonempty > 100);
    }

    /// The host-cell shortcut must visit exactly what the bucket scan visits (cells, order and
    /// distances to the bit), on a graded, jittered mesh and for spheres right at the clearance.
    #[test]
    fn host_shortcut_visits_exactly_what_the_scan_visits() {
        let mut rng = SplitMix64::new(7);
        let mut centres = Vec::new();
        // Graded spacing along x (0.5 mm to 4 mm) with jitter: the clearances vary cell to cell.
        let mut x0 = 0.0;
        for i in 0..24 {
            let dx = 0.0005 * (1.0 + 0.3 * f64::from(i));
            for j in 0..10 {
                for k in 0..6 {
                    centres.push([
                        x0 + rng.range(-0.2, 0.2) * dx,
                        0.002 * f64::from(j) + rng.range(-0.0003, 0.0003),
                        0.003 * f64::from(k) + rng.range(-0.0004, 0.0004),
                    ]);
                }
            }
            x0 += dx;
        }
        centres.push(centres[17]); // two cells on one centre: clearance 0, always the scan
        let index = CellCentreIndex::new(&centres).unwrap();
        assert_eq!(index.hosts[17][3], 0.0);
        let visits = |host: Option<usize>, x: [f64; 3], r: f64| {
            let mut out = Vec::new();
            let entry = host.and_then(|c| index.host_entry(i32::try_from(c).ok()?));
            index.for_each_inside_from(entry, x, r, |c, d| out.push((c, d.to_bits())));
            out
        };
        let (mut shortcut, mut hit, mut listed, mut several) = (0, 0, 0, 0);
        for n in 0..20_000 {
            let host = rng.next_u64() as usize % centres.len();
            let [cx, cy, cz, clearance] = index.hosts[host];
            let reach = if clearance == NOT_LISTED {
                0.0
            } else {
                index.reach
            };
            // Offsets and radii around the clearance, so both sides of the test are taken.
            let scale = if clearance > 0.0 { clearance } else { 0.001 };
            let offset = rng.range(0.0, 1.2) * scale;
            let dir = [
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            ];
            let len = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2])
                .sqrt()
                .max(1e-12);
            let x = [
                cx + offset * dir[0] / len,
                cy + offset * dir[1] / len,
                cz + offset * dir[2] / len,
            ];
            let r = if n % 2 == 0 {
                rng.range(0.0, 1.0) * (scale - offset).abs() + 1e-7
            } else {
                rng.range(0.0, 3.0) * scale + 1e-7
            };
            let scan = visits(None, x, r);
            assert_eq!(visits(Some(host), x, r), scan, "host {host} x {x:?} r {r}");
            if clearance > 0.0 && offset + r < 0.999 * clearance {
                shortcut += 1;
                hit += usize::from(!scan.is_empty());
            } else if offset + r < 0.999 * reach && offset + r > clearance {
                listed += 1;
                several += usize::from(scan.len() > 1);
            }
        }
        // Both branches of the clearance shortcut (host centre inside or not) and the listed
        // neighbourhood with several centres inside are exercised.
        assert!(
            shortcut > 4000 && hit > 1000 && shortcut - hit > 1000,
            "{shortcut} {hit}"
        );
        assert!(listed > 1000 && several > 300, "{listed} {several}");
    }

    /// The run-wise scan visits exactly what the bucket-by-bucket scan visits (cells, order and
    /// distances to the bit): spheres from a fraction of a cell to most of the mesh (so that
    /// the buffer fills), runs longer than the buffer (on a line of centres, and on three rows
    /// whose middle one is long, so that the buffer holds the first row's centres when it
    /// comes), subnormal and huge radii (the scaled path), centres exactly on a sphere, and
    /// spheres off the mesh.
    #[test]
    fn rows_beyond_the_sphere_in_y_and_z_are_not_scanned() {
        // Unit cubes, one centre a bucket: a sphere of r = 1 about a centre spans 3 x 3 rows
        // of buckets, and its centre row and the four rows beside it (at distance 1) can hold
        // a centre inside; the four diagonal rows (sqrt 2 away) cannot.
        let centres: Vec<[f64; 3]> = (0..1000)
            .map(|c| [c % 10, c / 10 % 10, c / 100].map(|i| f64::from(i) + 0.5))
            .collect();
        let index = CellCentreIndex::with_bucket_size(&centres, 1.0).unwrap();
        assert_eq!(index.dims, [10, 10, 10]);
        let runs = |r2: Option<f64>| {
            let mut n = 0;
            index.for_each_bucket_run([4.5, 4.5, 4.5], 1.0, r2, |_| n += 1);
            n
        };
        assert_eq!(runs(None), 9);
        assert_eq!(runs(Some(1.0)), 5);
        // Outside the box: no row is scanned.
        let mut n = 0;
        index.for_each_bucket_run([4.5, 12.0, 4.5], 1.0, Some(1.0), |_| n += 1);
        assert_eq!(n, 0);
    }

    #[test]
    fn run_scan_visits_what_the_bucket_scan_visits() {
        let mut rng = SplitMix64::new(11);
        let mut block = Vec::new();
        for i in 0..30 {
            for j in 0..12 {
                for k in 0..9 {
                    block.push([
                        0.001 * (f64::from(i) + rng.range(-0.3, 0.3)),
                        0.0015 * (f64::from(j) + rng.range(-0.3, 0.3)),
                        0.002 * (f64::from(k) + rng.range(-0.3, 0.3)),
                    ]);
                }
            }
        }
        // Two cells on one centre.
        block.push(block[40]);
        // One row of buckets: a sphere across it makes a single run of up to 300 entries.
        let line: Vec<[f64; 3]> = (0..300)
            .map(|i| [0.001 * (f64::from(i) + rng.range(-0.3, 0.3)), 0.0, 0.0])
            .collect();
        // Three rows of buckets (edge 1 mm) along x, of 40, 100 and 30 centres over 10 mm.
        let rows: Vec<[f64; 3]> = [(40, 0.0005), (100, 0.0015), (30, 0.0025)]
            .iter()
            .flat_map(|&(n, y)| (0..n).map(move |i| [0.01 * f64::from(i) / f64::from(n), y, 0.0]))
            .collect();
        let indexes = [
            (CellCentreIndex::new(&block).unwrap(), &block, 0.03),
            (CellCentreIndex::new(&line).unwrap(), &line, 0.3),
            (
                CellCentreIndex::with_bucket_size(&rows, 0.001).unwrap(),
                &rows,
                0.01,
            ),
        ];
        assert_eq!(indexes[2].0.dims, [10, 3, 1]);
        let (mut buffer_filled, mut long_run, mut after_buffered, mut on_sphere) = (0, 0, 0, 0);
        for (set, (index, centres, extent)) in indexes.iter().enumerate() {
            let visits = |x: [f64; 3], r: f64, run_wise: bool| {
                let mut out = Vec::new();
                let record = |c: usize, d: f64| out.push((c, d.to_bits()));
                if run_wise {
                    index.for_each_inside(x, r, record);
                } else {
                    index.for_each_inside_by_bucket(x, r, record);
                }
                out
            };
            for n in 0..6000 {
                let x = [
                    rng.range(-0.1, 1.1) * extent,
                    rng.range(-0.005, 0.022),
                    rng.range(-0.005, 0.022),
                ];
                let x = if set == 2 { [x[0], 0.0015, 0.0] } else { x };
                let r = match n % 6 {
                    0 => rng.range(0.0, 0.001),
                    1 | 2 => rng.range(0.0005, 0.003),
                    3 => rng.range(0.1, 1.0) * extent,
                    4 => [5e-320, 1e-160, 2e154, 1e300][n / 6 % 4],
                    // Exactly the distance of one centre, which d^2 <= r^2 may take or not:
                    // both scans must decide alike.
                    _ => {
                        on_sphere += 1;
                        let c = centres[rng.below(centres.len() as u64) as usize];
                        (Vector3::from(c) - Vector3::from(x)).norm()
                    }
                };
                let by_bucket = visits(x, r, false);
                assert_eq!(visits(x, r, true), by_bucket, "x {x:?} r {r}");
                // The buffered paths (the scaled one visits directly).
                if (r * r).is_normal() {
                    buffer_filled += usize::from(by_bucket.len() > SCAN_BUFFER);
                    long_run += usize::from(set == 1 && by_bucket.len() > SCAN_BUFFER);
                    let in_row = |lo: usize, hi: usize| {
                        by_bucket.iter().filter(|v| (lo..hi).contains(&v.0)).count()
                    };
                    after_buffered +=
                        usize::from(set == 2 && in_row(0, 40) > 0 && in_row(40, 140) > 64);
                }
            }
        }
        assert!(
            buffer_filled > 500 && long_run > 200 && after_buffered > 100 && on_sphere > 1000,
            "{buffer_filled} {long_run} {after_buffered} {on_sphere}"
        );
    }

    /// A dense cluster (a wall layer of a strongly graded mesh) gets no clearance, so building
    /// the index stays linear in the cells; its neighbours far from it keep theirs.
    #[test]
    fn clustered_centres_get_no_clearance() {
        let mut centres: Vec<[f64; 3]> = (0..1000)
            .map(|i| {
                [
                    1e-6 * f64::from(i % 10),
                    1e-6 * f64::from(i / 10 % 10),
                    1e-6 * f64::from(i / 100),
                ]
            })
            .collect();
        let lone = centres.len();
        centres.push([0.5, 0.5, 0.5]);
        centres.push([1.0, 1.0, 1.0]);
        let index = CellCentreIndex::new(&centres).unwrap();
        assert!(index.hosts[..lone].iter().all(|h| h[3] == NOT_LISTED));
        assert!(index.hosts[lone][3] > 0.0);
        let mut visits = 0;
        let entry = index.host_entry(3);
        index.for_each_inside_from(entry, [4e-6, 0.0, 0.0], 2.5e-6, |_, _| visits += 1);
        assert!(
            visits > 10,
            "the cluster is still searched through its buckets: {visits}"
        );
    }

    #[test]
    fn linear_field_reproduced_at_symmetric_positions() {
        let h = 0.01;
        let m = BoxMesh::new(6, 6, 6, h);
        let index = CellCentreIndex::new(&m.centres).unwrap();
        let field: Vec<[f64; 3]> = m.centres.iter().map(linear).collect();
        // Cell vertex: 8 centres at h sqrt(3) / 2, next ring at h sqrt(11) / 2.
        let vertex = [3.0 * h, 3.0 * h, 3.0 * h];
        let host = m.cell(3, 3, 3) as i32;
        let mut w = Vec::new();
        SizeWeighted::weights(&index, vertex, h, &mut w).unwrap();
        assert_eq!(w.len(), 8);
        assert!(close3(
            interp(&index, &field, vertex, h, host),
            linear(&vertex),
            1e-14
        ));
        // Face centre: 2 centres at h / 2.
        let face = [3.0 * h, 2.5 * h, 2.5 * h];
        SizeWeighted::weights(&index, face, 0.6 * h, &mut w).unwrap();
        assert_eq!(w.len(), 2);
        assert!(close3(
            interp(&index, &field, face, 0.6 * h, host),
            linear(&face),
            1e-14
        ));
        // Cell centre of a large particle: exact hit takes the cell's own value.
        let centre = m.centres[m.cell(2, 2, 2)];
        let cell = m.cell(2, 2, 2) as i32;
        assert_eq!(
            interp(&index, &field, centre, 1.5 * h, cell),
            field[cell as usize]
        );
        SizeWeighted::weights(&index, centre, 1.5 * h, &mut w).unwrap();
        assert_eq!(w, vec![(cell as usize, 1.0)]);
    }

    #[test]
    fn small_particle_falls_back_to_host_cell_and_off_rank_is_zero() {
        let h = 0.01;
        let m = BoxMesh::new(4, 4, 4, h);
        let index = CellCentreIndex::new(&m.centres).unwrap();
        let field: Vec<[f64; 3]> = m.centres.iter().map(linear).collect();
        let host = m.cell(1, 2, 3);
        let x = [1.2 * h, 2.3 * h, 3.9 * h];
        assert_eq!(interp(&index, &field, x, 0.1 * h, host as i32), field[host]);
        assert_eq!(interp(&index, &field, x, 2.0 * h, -1), [0.0; 3]);
        let (p, r, c) = one(x, 0.1 * h, 64);
        let view = ParticleView::new(&p, &p, &r, &c).unwrap();
        let mut out = [[0.0; 3]];
        assert_eq!(
            SizeWeighted::interpolate_vector(&view, &index, &field, &mut out),
            Err(CouplingError::InvalidCell { index: 0, cell: 64 })
        );
        assert!(SizeWeighted::interpolate_vector(&view, &index, &field[1..], &mut out).is_err());
    }

    /// The bucket search finds exactly the centres a brute-force loop finds.
    #[test]
    fn matches_brute_force_on_scattered_centres() {
        let mut rng = SplitMix64::new(42);
        let centres: Vec<[f64; 3]> = (0..500)
            .map(|_| {
                [
                    rng.range(0.0, 0.1),
                    rng.range(0.0, 0.1),
                    rng.range(0.0, 0.5),
                ]
            })
            .collect();
        let field: Vec<f64> = (0..500).map(|_| rng.range(-1.0, 1.0)).collect();
        for index in [
            CellCentreIndex::new(&centres).unwrap(),
            CellCentreIndex::with_bucket_size(&centres, 0.008).unwrap(),
            CellCentreIndex::with_bucket_size(&centres, 1.0).unwrap(),
        ] {
            let n = 300;
            let pos: Vec<[f64; 3]> = (0..n)
                .map(|_| {
                    [
                        rng.range(-0.01, 0.11),
                        rng.range(-0.01, 0.11),
                        rng.range(0.0, 0.5),
                    ]
                })
                .collect();
            let radii: Vec<f64> = (0..n).map(|_| rng.range(0.002, 0.03)).collect();
            let cells: Vec<i32> = (0..n).map(|_| rng.below(500) as i32).collect();
            let view = ParticleView::new(&pos, &pos, &radii, &cells).unwrap();
            let mut out = vec![0.0; n];
            SizeWeighted::interpolate_scalar(&view, &index, &field, &mut out).unwrap();
            for i in 0..n {
                let (mut sw, mut swu) = (0.0, 0.0);
                for (c, x) in centres.iter().enumerate() {
                    let d = (Vector3::from(*x) - Vector3::from(pos[i])).norm();
                    if d <= radii[i] {
                        sw += 1.0 / d;
                        swu += field[c] / d;
                    }
                }
                let expect = if sw > 0.0 {
                    swu / sw
                } else {
                    field[cells[i] as usize]
                };
                assert!((out[i] - expect).abs() < 1e-13, "particle {i}");
            }
        }
    }

    /// Two "ranks" (centres split at x = 0.04) with summed partial sums give the serial values.
    #[test]
    fn partial_sums_over_split_mesh_match_serial() {
        let h = 0.01;
        let m = BoxMesh::new(8, 5, 5, h);
        let field: Vec<[f64; 3]> = m.centres.iter().map(linear).collect();
        let index = CellCentreIndex::new(&m.centres).unwrap();
        let mut rng = SplitMix64::new(3);
        let n = 100;
        let pos: Vec<[f64; 3]> = (0..n)
            .map(|_| {
                [
                    rng.range(0.0, 0.08),
                    rng.range(0.0, 0.05),
                    rng.range(0.0, 0.05),
                ]
            })
            .collect();
        let mut pos = pos;
        pos[0] = m.centres[m.cell(3, 2, 2)]; // exact hit
        let radii: Vec<f64> = (0..n).map(|_| rng.range(0.002, 0.02)).collect();
        let host = |x: &[f64; 3]| {
            m.cell(
                (x[0] / h) as usize,
                (x[1] / h) as usize,
                (x[2] / h) as usize,
            )
        };
        let cells: Vec<i32> = pos.iter().map(|x| host(x) as i32).collect();
        let view = ParticleView::new(&pos, &pos, &radii, &cells).unwrap();
        let mut serial = vec![[0.0; 3]; n];
        SizeWeighted::interpolate_vector(&view, &index, &field, &mut serial).unwrap();

        let mut total = vec![[0.0; PARTIAL_WIDTH]; n];
        let mut parts = Vec::new();
        for r in 0..2 {
            let global: Vec<usize> = (0..m.centres.len())
                .filter(|&c| usize::from(c % 8 >= 4) == r)
                .collect();
            let centres: Vec<[f64; 3]> = global.iter().map(|&g| m.centres[g]).collect();
            let f: Vec<[f64; 3]> = global.iter().map(|&g| field[g]).collect();
            let idx = CellCentreIndex::new(&centres).unwrap();
            let local: Vec<i32> = cells
                .iter()
                .map(|&c| {
                    global
                        .iter()
                        .position(|&g| g == c as usize)
                        .map_or(-1, |l| l as i32)
                })
                .collect();
            let mut partial = vec![[0.0; PARTIAL_WIDTH]; n];
            let v = ParticleView::new(&pos, &pos, &radii, &local).unwrap();
            SizeWeighted::partial_sums_vector(&v, &idx, &f, &mut partial).unwrap();
            for (t, p) in total.iter_mut().zip(&partial) {
                for k in 0..PARTIAL_WIDTH {
                    t[k] += p[k];
                }
            }
            parts.push((idx, f, local));
        }
        let mut checked = 0;
        for (idx, f, local) in &parts {
            let v = ParticleView::new(&pos, &pos, &radii, local).unwrap();
            let mut out = vec![[0.0; 3]; n];
            SizeWeighted::finish_vector(&v, idx, f, &total, &mut out).unwrap();
            for i in (0..n).filter(|&i| local[i] >= 0) {
                assert!(close3(out[i], serial[i], 1e-13), "particle {i}");
                checked += 1;
            }
        }
        assert_eq!(checked, n);
    }

    #[test]
    fn index_handles_degenerate_layouts_and_rejects_bad_buckets() {
        let line: Vec<[f64; 3]> = (0..10).map(|i| [i as f64, 0.0, 0.0]).collect();
        let index = CellCentreIndex::new(&line).unwrap();
        let mut w = Vec::new();
        SizeWeighted::weights(&index, [4.5, 0.0, 0.0], 0.6, &mut w).unwrap();
        assert_eq!(w.iter().map(|&(c, _)| c).collect::<Vec<_>>(), vec![4, 5]);
        let point = [[1.0, 2.0, 3.0]];
        assert_eq!(CellCentreIndex::new(&point).unwrap().n_cells(), 1);
        assert_eq!(CellCentreIndex::new(&[]).unwrap().n_cells(), 0);
        assert!(CellCentreIndex::with_bucket_size(&line, 0.0).is_err());
        assert!(CellCentreIndex::with_bucket_size(&line, 1e-6).is_err());
        assert!(CellCentreIndex::new(&[[f64::NAN, 0.0, 0.0]]).is_err());
        assert!(SizeWeighted::weights(&index, [0.0; 3], -1.0, &mut w).is_err());
    }
}
