//! The whole-mesh diffusion sweep on a mesh whose cells form an (i, j, k) grid: a single-block
//! blockMesh box, graded or not (a rectangular column, the a-priori benchmark), and each rank of
//! one split by decomposePar's `simple` method, which keeps the cells' (i, j, k) order.
//!
//! The face sweep of [`run_diffusion`](super::smoothing) scatters each face's flux into its two
//! cells through the face list: two dependent read-modify-writes per face at addresses the CPU
//! cannot predict. On a grid, the faces of cell c are those to c -/+ s_x, s_y, s_z (the strides
//! of the three axes), so each cell can gather its rate from arrays read in sequence, which
//! the compiler turns into vector code.
//!
//! **Same bits as the face sweep.** OpenFOAM lists internal faces in upper-triangular order (by
//! owner, then by neighbour); the sweep therefore adds to cell c the fluxes of its faces in the
//! order -s_z, -s_y, -s_x, +s_x, +s_y, +s_z (the faces it is neighbour of have smaller owners).
//! The gather adds them in that order, starting from +0, as k (w_other - w_c): the sweep's
//! -(k (w_c - w_other)) exactly (x - y is -(y - x), k (-x) is -(k x)). A missing face (at a
//! wall, or a missing axis, stride 0) adds k = 0 times the difference to a value of the
//! padding or of the next line, a signed zero, which leaves a sum that is never -0 unchanged.
//! (Only a difference that overflows, of fields above 1e307, would make it NaN; the callers'
//! finiteness checks of the result then report it.) So the result equals the face sweep to the
//! bit; a mesh that is not a grid in that order is swept face by face. On a rank of a decomposed
//! mesh the gathered rates are those of the internal faces; the processor faces' fluxes are
//! added after them, as the face sweep adds them.
//!
//! **The uniform sweep** ([`GridScratch::uniform_substeps`]) is the one exception: on a serial
//! grid whose faces all have one conductance and whose cells all have one dtau / V_c (equal
//! cells, Gamma the same everywhere; with `paper`, whose conductances are the mesh's, Gamma
//! must also be the same in every cell) it takes both as constants and walls the grid with
//! ghost cells, which equals the face sweep to round-off rather than to the bit. Its
//! plane-wise form ([`GridScratch::plane_substeps`], `conservative`, equal cells, serial or on
//! a rank of a decomposed box) does the same for each z plane whose faces have one conductance
//! (the planes of a bed and those of its freeboard), and the general update in the other
//! planes.

use super::smoothing::{grow, MeshTopology};

/// Scratch of [`TensorGrid::seeds_cover`]: a flag per block, and each cell's block for the grid
/// extents and block edge in `layout`.
#[derive(Debug, Clone, Default)]
pub(crate) struct CoverScratch {
    blocks: Vec<bool>,
    block_of_cell: Vec<u32>,
    layout: Option<([usize; 3], usize)>,
}

/// The grid a mesh's internal faces form, when they do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct TensorGrid {
    /// Cell-index strides of the axes, increasing; 0 for an axis of one cell (no faces).
    strides: [usize; 3],
    /// Number of cells along each axis.
    extents: [usize; 3],
}

impl TensorGrid {
    /// The grid of `topology` if its internal faces are exactly those of an (i, j, k) grid of
    /// its cells (cell index i + n_i (j + n_j k)), listed in upper-triangular order; else `None`.
    /// One pass over the faces.
    pub(crate) fn detect(topology: &MeshTopology) -> Option<Self> {
        let n_cells = topology.n_cells();
        let n_faces = topology.n_faces();
        if n_faces == 0 {
            return None;
        }
        // The distinct index differences across the faces: the strides.
        let mut strides: Vec<usize> = Vec::with_capacity(3);
        for f in 0..n_faces {
            let (o, n) = (topology.owner[f], topology.neighbour[f]);
            if n <= o {
                return None;
            }
            let delta = (n - o) as usize;
            if !strides.contains(&delta) {
                if strides.len() == 3 {
                    return None;
                }
                strides.push(delta);
            }
        }
        strides.sort_unstable();
        if strides[0] != 1 {
            return None;
        }
        // Extent of each axis: the next stride over this one (the cell count for the last).
        let m = strides.len();
        let mut extents = [1usize; 3];
        for a in 0..m {
            let next = if a + 1 < m { strides[a + 1] } else { n_cells };
            if next % strides[a] != 0 || next / strides[a] < 2 {
                return None;
            }
            extents[a] = next / strides[a];
        }
        // Every face joins a cell to its upper neighbour along one axis, inside the grid, in
        // upper-triangular order (so none comes twice), and there are as many as the grid has.
        let mut expected = 0;
        for &e in &extents[..m] {
            expected += n_cells / e * (e - 1);
        }
        if expected != n_faces {
            return None;
        }
        let mut previous = (-1_i64, -1_i64);
        for f in 0..n_faces {
            let (o, n) = (topology.owner[f] as usize, topology.neighbour[f] as usize);
            let current = (o as i64, n as i64);
            if current <= previous {
                return None;
            }
            previous = current;
            let a = strides[..m].iter().position(|&s| s == n - o)?;
            if (o / strides[a]) % extents[a] + 1 >= extents[a] {
                return None;
            }
        }
        let mut padded = [0usize; 3];
        padded[..m].copy_from_slice(&strides);
        Some(Self {
            strides: padded,
            extents,
        })
    }

    /// Cells along each axis (1 for a missing axis).
    pub(crate) fn extents(&self) -> [usize; 3] {
        self.extents
    }

    /// `true` if the regions of the seeds (host cell `cells[s]`, `layers[s]` face layers) cover
    /// every cell, shown without spreading them: each axis is cut into as few blocks of at most
    /// B cells as it takes, of sizes that differ by one at most, with B - 1 = the smallest
    /// seed's layers / the number of axes. A seed then reaches every cell of its own block
    /// (their L1 distance, the graph distance on a grid, is at most the number of axes times
    /// B - 1), so the grid is covered when every block holds a seed. `false` says only that
    /// this test does not show it. Its cost follows the seeds and the
    /// blocks: for a dense scene it replaces the transform of [`TensorGrid::spread_reach`] when
    /// only the sign of the reach is wanted.
    pub(crate) fn seeds_cover(
        &self,
        cells: &[u32],
        layers: &[i32],
        scratch: &mut CoverScratch,
    ) -> bool {
        let axes = self.strides.iter().filter(|&&s| s != 0).count().max(1);
        let Some(&fewest) = layers.iter().min() else {
            return false;
        };
        let Ok(fewest) = usize::try_from(fewest) else {
            return false;
        };
        let edge = fewest / axes + 1;
        let [ex, ey, ez] = self.extents;
        let per_axis = [ex, ey, ez].map(|e| e.div_ceil(edge));
        let n_blocks = per_axis.iter().product::<usize>();
        // Fewer seeds than blocks cannot hold one in each.
        if cells.len() < n_blocks {
            return false;
        }
        let CoverScratch {
            blocks,
            block_of_cell,
            layout,
        } = scratch;
        // Each cell's block, laid out once per grid and block edge (a seed then costs one load
        // and one store; the quotients of its cell index cost several times that, every call).
        // Index i of an axis of e cells is in block i n / e of its n: blocks of floor(e / n) or
        // ceil(e / n) <= B cells.
        if *layout != Some((self.extents, edge)) {
            let [nx, ny, nz] = per_axis;
            block_of_cell.clear();
            for k in 0..ez {
                for j in 0..ey {
                    let row = nx * (j * ny / ey + ny * (k * nz / ez));
                    block_of_cell.extend((0..ex).map(|i| (row + i * nx / ex) as u32));
                }
            }
            *layout = Some((self.extents, edge));
        }
        blocks.clear();
        blocks.resize(n_blocks, false);
        for &c in cells {
            blocks[block_of_cell[c as usize] as usize] = true;
        }
        blocks.iter().all(|&b| b)
    }

    /// The fixpoint of reach[n] >= reach[c] - 1 over the grid's faces (the Gamma regions'
    /// reach: the largest of layers_p - graph distance from seed p, -1 outside every region).
    /// On a grid the graph distance is the L1 distance of the (i, j, k) indices, so the
    /// fixpoint is a max-plus transform that separates by axis: along each axis a forward and
    /// a backward pass, reach = max(reach, reach of the previous cell - 1). That is six passes
    /// in memory order, the y and z ones over whole rows and planes at a time, where the
    /// face-by-face spreading visits each covered cell's neighbours through the face rows. The
    /// fixpoint is unique, so the values are those of any other way to it.
    pub(crate) fn spread_reach(&self, reach: &mut [i32]) {
        for (&stride, &extent) in self.strides.iter().zip(&self.extents) {
            if stride == 0 {
                continue;
            }
            if stride == 1 {
                // Along x each line is a chain of dependent maxima: eight lines at a time, so
                // that eight chains run side by side (the lines left over one by one).
                const LINES: usize = 8;
                let mut groups = reach.chunks_exact_mut(LINES * extent);
                for group in &mut groups {
                    let mut run: [i32; LINES] = std::array::from_fn(|t| group[t * extent]);
                    for m in 1..extent {
                        for (t, run) in run.iter_mut().enumerate() {
                            let r = &mut group[t * extent + m];
                            *run = (*r).max(*run - 1);
                            *r = *run;
                        }
                    }
                    let mut run: [i32; LINES] =
                        std::array::from_fn(|t| group[t * extent + extent - 1]);
                    for m in (0..extent - 1).rev() {
                        for (t, run) in run.iter_mut().enumerate() {
                            let r = &mut group[t * extent + m];
                            *run = (*r).max(*run - 1);
                            *r = *run;
                        }
                    }
                }
                for line in groups.into_remainder().chunks_exact_mut(extent) {
                    let mut run = line[0];
                    for r in &mut line[1..] {
                        run = (*r).max(run - 1);
                        *r = run;
                    }
                    let mut run = line[extent - 1];
                    for r in line[..extent - 1].iter_mut().rev() {
                        run = (*r).max(run - 1);
                        *r = run;
                    }
                }
                continue;
            }
            // Blocks of `extent` slices of `stride` cells: the lines along this axis run
            // across the slices of a block.
            for block in reach.chunks_exact_mut(stride * extent) {
                for m in 1..extent {
                    let (before, after) = block.split_at_mut(stride * m);
                    let previous = &before[stride * (m - 1)..];
                    for (r, &p) in after[..stride].iter_mut().zip(previous) {
                        *r = (*r).max(p - 1);
                    }
                }
                for m in (0..extent - 1).rev() {
                    let (before, after) = block.split_at_mut(stride * (m + 1));
                    let current = &mut before[stride * m..];
                    for (r, &n) in current.iter_mut().zip(&after[..stride]) {
                        *r = (*r).max(n - 1);
                    }
                }
            }
        }
    }

    /// Largest stride: the padding on each side of the gathered arrays.
    fn pad(&self) -> usize {
        self.strides[2].max(self.strides[1]).max(self.strides[0])
    }

    /// The axis of the face from `owner` to `neighbour` (valid after [`TensorGrid::detect`]).
    fn axis_of(&self, owner: u32, neighbour: u32) -> usize {
        let delta = (neighbour - owner) as usize;
        if delta == self.strides[0] {
            0
        } else if delta == self.strides[1] {
            1
        } else {
            2
        }
    }
}

/// Scratch of the grid sweep: the face conductances by axis and the field gathered from,
/// both padded so that every cell reads its six neighbours without a test.
#[derive(Debug, Clone, Default)]
pub(crate) struct GridScratch {
    /// conductance[a][pad + c]: the face from c to c + s_a (0 where there is none).
    conductance: [Vec<f64>; 3],
    /// What `conductance` was made from: (mesh, face version).
    conductance_of: Option<(u64, u64)>,
    /// Full layouts made (see [`GridScratch::set_conductances`]).
    full_layouts: u64,
    /// The gathered field Gamma a (`paper`) or a, at pad + c; zero in the padding.
    source: Vec<f64>,
    /// The next sub-step's field, laid out as `source` (serial `conservative` sweeps, which
    /// keep the field in these two buffers from the first sub-step to the last); zero in the
    /// padding.
    next: Vec<f64>,
    /// (components, cells, pad) of the layout of `source` and `next`: another layout makes both
    /// anew, so that their padding, which no sweep writes, holds zeros and never the values of
    /// another layout's cells.
    layout: (usize, usize, usize),
    /// The one conductance of every laid face, when they are all equal (the same Gamma on a
    /// uniform grid: a dense bed of coarse particles): see [`GridScratch::uniform_substeps`].
    uniform_conductance: Option<f64>,
    /// The two buffers of the uniform sweep, (n_x + 2)(n_y + 2)(n_z + 2) cells: the grid with
    /// a layer of ghost cells on each wall.
    walled: [Vec<f64>; 2],
    /// Calls swept by [`GridScratch::uniform_substeps`] (tests).
    uniform_sweeps: u64,
    /// Per z plane, its one conductance when every internal face of its cells has it, for
    /// [`GridScratch::plane_substeps`]; made from the conductances of `plane_kinds_of`.
    plane_conductance: Vec<Option<f64>>,
    /// The conductances laid out as the walled grid (`walled_conductance[a][w]`: the face from
    /// walled cell w to w + s_a, 0 at the ghosts), for the general planes of
    /// [`GridScratch::plane_substeps`], whose loop then runs as the uniform one does.
    walled_conductance: [Vec<f64>; 3],
    /// The `conductance_of` that `plane_conductance` and `walled_conductance` were made for.
    plane_kinds_of: Option<(u64, u64)>,
    /// Calls swept by [`GridScratch::plane_substeps`] (tests).
    plane_sweeps: u64,
    /// Cell-order values of the processor cells for the uniform sweep of a decomposed rank.
    processor_view: Vec<f64>,
    /// Per processor cell: its index, its place in the walled grid and the ghosts it faces.
    processor_walled: Vec<(usize, usize, [usize; 4])>,
}

impl GridScratch {
    /// Lays the face conductances `faces` (owner, neighbour, k) out by axis, unless they are
    /// those of `key` = (mesh, face version) already. `update` = (previous version, faces):
    /// the faces rewritten since the previous version of the same mesh; when the layout is that
    /// version's, only those faces are laid again (the same values as a full layout, which a
    /// moving `conservative` scene would otherwise redo every step).
    pub(crate) fn set_conductances(
        &mut self,
        grid: &TensorGrid,
        n_cells: usize,
        faces: &[(u32, u32, f64)],
        key: (u64, u64),
        update: Option<(u64, &[u32])>,
    ) {
        if self.conductance_of == Some(key) {
            return;
        }
        let pad = grid.pad();
        if let Some((previous, changed)) = update {
            if self.conductance_of == Some((key.0, previous)) {
                for &f in changed {
                    let (o, n, k) = faces[f as usize];
                    self.conductance[grid.axis_of(o, n)][pad + o as usize] = k;
                    // A face of another value ends the uniform sweep until the next full
                    // layout (which a scene whose Gamma becomes uniform again gets only with a
                    // new mesh or a full rebuild: a missed shortcut, never a wrong field).
                    if self.uniform_conductance != Some(k) {
                        self.uniform_conductance = None;
                    }
                }
                self.conductance_of = Some(key);
                return;
            }
        }
        for k in &mut self.conductance {
            k.clear();
            k.resize(n_cells + pad, 0.0);
        }
        for &(o, n, k) in faces {
            self.conductance[grid.axis_of(o, n)][pad + o as usize] = k;
        }
        let first = faces.first().map(|&(_, _, k)| k);
        self.uniform_conductance = first.filter(|&k0| faces.iter().all(|&(_, _, k)| k == k0));
        self.conductance_of = Some(key);
        self.full_layouts += 1;
    }

    /// How many times the conductances were laid out over every face (tests).
    #[cfg(test)]
    pub(crate) fn full_layouts(&self) -> u64 {
        self.full_layouts
    }

    /// How many calls took the uniform sweep (tests).
    #[cfg(test)]
    pub(crate) fn uniform_sweeps(&self) -> u64 {
        self.uniform_sweeps
    }

    /// How many calls took the plane-wise sweep (tests).
    #[cfg(test)]
    pub(crate) fn plane_sweeps(&self) -> u64 {
        self.plane_sweeps
    }

    /// `steps` explicit sub-steps over the whole grid of a serial mesh: field_c += dtau / V_c
    /// sum_f k_f (s_other - s_c), with s = Gamma a (`gamma`) or a, summed in the face sweep's
    /// order (module doc). `set_conductances` must have been called for this operator.
    ///
    /// Without Gamma (`conservative`) the field stays in two padded buffers, each sub-step
    /// writing the next one's source, a_c + r_c dtau / V_c: the bits of updating the field in
    /// place, without copying it into the source before every sub-step (14 % of the call on the
    /// dense scene), for a second buffer of the source's size. With `paper` the source is
    /// Gamma a, made from the field anew each sub-step.
    ///
    /// `uniform_step_over_volume`: the one dtau / V_c of every cell, when they are all equal;
    /// with it, a sweep whose faces all have one conductance takes
    /// [`GridScratch::uniform_substeps`] (the same sums to round-off, not to the bit) with
    /// `conservative`, and with `paper` when Gamma is the same in every cell.
    pub(crate) fn substeps<const N: usize>(
        &mut self,
        grid: &TensorGrid,
        gamma: Option<&[f64]>,
        step_over_volume: &[f64],
        uniform_step_over_volume: Option<f64>,
        field: &mut [[f64; N]],
        steps: usize,
    ) {
        if steps == 0 {
            return;
        }
        // With `paper` the flux is k (Gamma_N a_N - Gamma_P a_P): k Gamma (a_N - a_P) where
        // Gamma is the same in every cell (one pass to tell, against fifteen sub-steps).
        let same_gamma = match gamma {
            None => Some(1.0),
            Some(gamma) => gamma
                .first()
                .copied()
                .filter(|&g0| gamma.iter().all(|&g| g == g0)),
        };
        if let (Some(g), Some((k, s))) = (same_gamma, self.uniform(grid, uniform_step_over_volume))
        {
            self.uniform_substeps(grid, k * s * g, field, steps);
            return;
        }
        if let (None, Some(s)) = (gamma, self.plane_wise(grid, uniform_step_over_volume)) {
            self.plane_substeps(grid, s, field, steps);
            return;
        }
        let n = field.len();
        let step_over_volume = &step_over_volume[..n];
        if gamma.is_some() {
            // (Writing the next sub-step's Gamma a while updating, instead of a pass of its own,
            // was no faster: two stores per cell.)
            for _ in 0..steps {
                self.gather_source(grid, gamma, field);
                sum_rates(
                    grid,
                    &self.conductance,
                    &self.source,
                    n,
                    |c, _, r: [f64; N]| {
                        let s = step_over_volume[c];
                        for j in 0..N {
                            field[c][j] += r[j] * s;
                        }
                    },
                );
            }
            return;
        }
        self.start_two_buffers(grid, field);
        let pad = grid.pad();
        for _ in 0..steps {
            let next = &mut self.next.as_chunks_mut::<N>().0[pad..pad + n];
            sum_rates(
                grid,
                &self.conductance,
                &self.source,
                n,
                |c, own, r: [f64; N]| {
                    let s = step_over_volume[c];
                    for j in 0..N {
                        next[c][j] = own[j] + r[j] * s;
                    }
                },
            );
            std::mem::swap(&mut self.source, &mut self.next);
        }
        field.copy_from_slice(&self.source.as_chunks::<N>().0[pad..pad + n]);
    }

    /// `steps` explicit sub-steps of `conservative` over the whole grid of a rank of a
    /// decomposed mesh. Each sub-step gathers the internal faces' rates (as
    /// [`GridScratch::internal_rates`]), lets `processor_faces` add the processor faces' fluxes
    /// to them from the sub-step's field (a halo exchange: called on every rank, once per
    /// sub-step), and writes a_c + rate_c dtau / V_c into the other buffer, leaving the rates at
    /// zero. The field stays in the two buffers until the last sub-step, as in
    /// [`GridScratch::substeps`]: the face sweep's bits without a copy per sub-step.
    ///
    /// With one conductance on every internal face and one dtau / V_c in every cell
    /// (`uniform_step_over_volume`), [`GridScratch::walled_substeps_with_processor_faces`]
    /// instead (round-off apart).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn substeps_with_processor_faces<const N: usize>(
        &mut self,
        grid: &TensorGrid,
        step_over_volume: &[f64],
        uniform_step_over_volume: Option<f64>,
        processor_cells: &[i32],
        field: &mut [[f64; N]],
        rate: &mut [[f64; N]],
        steps: usize,
        mut processor_faces: impl FnMut(&[[f64; N]], &mut [[f64; N]]),
    ) {
        if steps == 0 {
            return;
        }
        if let Some((k, s)) = self.uniform(grid, uniform_step_over_volume) {
            let rate = &mut rate[..field.len()];
            let extents = grid.extents;
            self.walled_substeps_with_processor_faces(
                grid,
                s,
                processor_cells,
                field,
                rate,
                steps,
                processor_faces,
                |source, out, z| uniform_planes(source, out, extents, z, k * s),
            );
            self.uniform_sweeps += 1;
            return;
        }
        if let Some(s) = self.plane_wise(grid, uniform_step_over_volume) {
            let rate = &mut rate[..field.len()];
            let extents = grid.extents;
            // Out of the scratch for the sweep, which borrows the scratch (no allocation).
            let kinds = std::mem::take(&mut self.plane_conductance);
            let conductance = std::mem::take(&mut self.walled_conductance);
            self.walled_substeps_with_processor_faces(
                grid,
                s,
                processor_cells,
                field,
                rate,
                steps,
                processor_faces,
                |source, out, z| {
                    plane_wise_planes(source, out, &kinds, &conductance, extents, z, s)
                },
            );
            (self.plane_conductance, self.walled_conductance) = (kinds, conductance);
            self.plane_sweeps += 1;
            return;
        }
        let n = field.len();
        let (step_over_volume, rate) = (&step_over_volume[..n], &mut rate[..n]);
        self.start_two_buffers(grid, field);
        let pad = grid.pad();
        for _ in 0..steps {
            sum_rates(grid, &self.conductance, &self.source, n, |c, _, r| {
                rate[c] = r
            });
            let current = &self.source.as_chunks::<N>().0[pad..pad + n];
            processor_faces(current, rate);
            let next = &mut self.next.as_chunks_mut::<N>().0[pad..pad + n];
            for (((a, r), s), own) in next
                .iter_mut()
                .zip(rate.iter_mut())
                .zip(step_over_volume)
                .zip(current)
            {
                for j in 0..N {
                    a[j] = own[j] + r[j] * s;
                    r[j] = 0.0;
                }
            }
            std::mem::swap(&mut self.source, &mut self.next);
        }
        field.copy_from_slice(&self.source.as_chunks::<N>().0[pad..pad + n]);
    }

    /// The internal faces' part of a sub-step on a rank of a decomposed mesh: rate_c = sum_f
    /// k_f (s_other - s_c) over the internal faces, in the face sweep's order, so that the
    /// processor faces' fluxes can then be added and the field updated as the sweep does.
    pub(crate) fn internal_rates<const N: usize>(
        &mut self,
        grid: &TensorGrid,
        gamma: Option<&[f64]>,
        field: &[[f64; N]],
        rate: &mut [[f64; N]],
    ) {
        self.gather_source(grid, gamma, field);
        let rate = &mut rate[..field.len()];
        sum_rates(
            grid,
            &self.conductance,
            &self.source,
            field.len(),
            |c, _, r| rate[c] = r,
        );
    }

    /// The one face conductance k and the one dtau / V_c = s of a three-axis grid, when the
    /// uniform sweep may take them as constants.
    fn uniform(&self, grid: &TensorGrid, step_over_volume: Option<f64>) -> Option<(f64, f64)> {
        self.uniform_conductance
            .zip(step_over_volume)
            .filter(|_| three_axes(grid))
    }

    /// The one dtau / V_c = s of a three-axis grid some of whose z planes have one conductance
    /// each, when the plane-wise sweep may take it (`conservative`: the caller's part).
    fn plane_wise(&mut self, grid: &TensorGrid, step_over_volume: Option<f64>) -> Option<f64> {
        let s = step_over_volume.filter(|_| three_axes(grid))?;
        self.classify_planes(grid);
        Some(s).filter(|_| self.plane_conductance.iter().any(Option::is_some))
    }

    /// Finds, for each z plane, whether every internal face of its cells (the x and y faces in
    /// the plane, the z faces on both sides) has one conductance, unless that is known for the
    /// conductances held, and when one has lays the conductances out as the walled grid for
    /// the other planes. Each check is a pass over contiguous runs of the laid conductances
    /// (the x faces a row at a time: the last cell of a row has none).
    fn classify_planes(&mut self, grid: &TensorGrid) {
        if self.plane_kinds_of.is_some() && self.plane_kinds_of == self.conductance_of {
            return;
        }
        self.plane_kinds_of = self.conductance_of;
        let [ex, ey, ez] = grid.extents;
        let (pad, cz) = (grid.pad(), ex * ey);
        let [kx, ky, kz] = &self.conductance;
        let all = |run: &[f64], k0: f64| run.iter().fold(true, |same, &k| same & (k == k0));
        self.plane_conductance.clear();
        for z in 0..ez {
            let first = pad + cz * z;
            let k0 = kx[first];
            let mut same = (0..ey).all(|y| all(&kx[first + ex * y..first + ex * y + ex - 1], k0))
                && all(&ky[first..first + ex * (ey - 1)], k0);
            if z + 1 < ez {
                same &= all(&kz[first..first + cz], k0);
            }
            if z > 0 {
                same &= all(&kz[first - cz..first], k0);
            }
            self.plane_conductance.push(Some(k0).filter(|_| same));
        }
        if self.plane_conductance.iter().all(Option::is_none) {
            return; // the plane-wise sweep is not taken: no layout needed
        }
        let sz = (ex + 2) * (ey + 2);
        for (walled, laid) in self.walled_conductance.iter_mut().zip(&self.conductance) {
            walled.clear();
            walled.resize(sz * (ez + 2), 0.0);
            lay_walled::<1>(
                walled.as_chunks_mut().0,
                laid[pad..pad + cz * ez].as_chunks().0,
                grid.extents,
            );
        }
    }

    /// `steps` sub-steps of `conservative` on a three-axis grid whose cells all have one
    /// dtau / V = `s` and some of whose z planes have one conductance each (a bed: Gamma 1 in
    /// the planes of the bed, 0.001 in those of the freeboard, several values only about the
    /// regions' edge). On the walled grid of [`GridScratch::uniform_substeps`], each plane of one
    /// conductance k takes the uniform update with k s, and each other plane the general one,
    /// a_c + s sum_f k_f (a_other - a_c) over its faces in the face sweep's order from the laid
    /// conductances (a wall's ghost holds a_c and its conductance is 0: a +0 term, as the
    /// padded sweep's). So the planes of the second kind give the general sweep's bits from the
    /// same values, and the field equals the face sweep to round-off.
    fn plane_substeps<const N: usize>(
        &mut self,
        grid: &TensorGrid,
        s: f64,
        field: &mut [[f64; N]],
        steps: usize,
    ) {
        let extents = grid.extents;
        let (kinds, conductance) = (&self.plane_conductance, &self.walled_conductance);
        walled_substeps(&mut self.walled, extents, field, steps, |source, out, z| {
            plane_wise_planes(source, out, kinds, conductance, extents, z, s)
        });
        self.plane_sweeps += 1;
    }

    /// `steps` sub-steps of `conservative` (or of `paper` with one Gamma everywhere, taken into
    /// `ks`) on a three-axis grid whose faces all have one conductance k and whose cells all
    /// have one dtau / V = s: a_c (1 - 6 k s) + k s sum_f a_other, which is a_c + k s sum_f
    /// (a_other - a_c) with six additions a cell where the differences took eleven. The six
    /// conductances and dtau / V_c that the general sweep loads per cell are constants, so a
    /// sub-step reads seven values and writes one (0.78-0.80x the time of the voidage call on
    /// the dense scene, 0.48-0.55x with the four components of smoothExchange; the neighbour
    /// sum took it to 0.85x of that, 0.82x with four components); its bits differ from the
    /// face sweep's by round-off (a few ulp of the largest value). Two
    /// sub-steps per pass over the planes (each plane read twice while in the cache) were
    /// measured and dropped: 0.97-1.02x, also with four components (1.2 MB a buffer).
    ///
    /// The walls: the field sits in a grid with one layer of ghost cells on each wall, set to
    /// the value of the cell they face after every sub-step (`mirror_plane`), so a wall face
    /// adds k s a_c to the sum that the (1 - 6 k s) takes away again: no flux, as in the face
    /// sweep which has no such face, to round-off (each value is counted six times in all, once
    /// a face side or ghost, so the total is kept to a few ulp a cell).
    /// Each z plane is one loop over its cells and the x ghosts between its rows (long loops
    /// that vectorise; a loop per row of 31 cells did not); those ghosts get values that the
    /// mirror then overwrites, so no value computed for a ghost outlives its sub-step, and the
    /// ghosts along the edges are never computed. A cell's new value is a weighted mean of the
    /// old ones under the stability limit, so nothing grows.
    fn uniform_substeps<const N: usize>(
        &mut self,
        grid: &TensorGrid,
        ks: f64,
        field: &mut [[f64; N]],
        steps: usize,
    ) {
        let extents = grid.extents;
        walled_substeps(&mut self.walled, extents, field, steps, |source, out, z| {
            uniform_planes(source, out, extents, z, ks)
        });
        self.uniform_sweeps += 1;
    }

    /// [`GridScratch::uniform_substeps`] on a rank of a decomposed mesh whose internal faces all
    /// have one conductance and whose cells all have one dtau / V = `step_over_volume`
    /// (`conservative`). Each sub-step hands `processor_faces` the current values of the
    /// `processor_cells` (in a cell-order buffer whose other entries are stale: it reads only
    /// those) to add the processor faces' fluxes to `rate`, as in
    /// [`GridScratch::substeps_with_processor_faces`]; `plane` then makes each plane from the
    /// internal faces (the uniform update, or the plane-wise ones where only some planes have
    /// one conductance), the walls of the walled grid standing for the processor faces, and
    /// each processor cell gets rate_c dtau / V, its rate set back to zero and the ghosts it
    /// faces set to its new value.
    #[allow(clippy::too_many_arguments)]
    fn walled_substeps_with_processor_faces<const N: usize>(
        &mut self,
        grid: &TensorGrid,
        step_over_volume: f64,
        processor_cells: &[i32],
        field: &mut [[f64; N]],
        rate: &mut [[f64; N]],
        steps: usize,
        mut processor_faces: impl FnMut(&[[f64; N]], &mut [[f64; N]]),
        mut planes: impl FnMut(&[[f64; N]], &mut [[f64; N]], usize) -> usize,
    ) {
        let extents = grid.extents;
        let [ex, ey, _] = extents;
        let sy = ex + 2;
        // Each processor cell's place in the walled grid and the x and y ghosts it faces (the
        // z ghost planes are mirrored whole): worked out once per call, not per sub-step.
        self.processor_walled.clear();
        self.processor_walled
            .extend(processor_cells.iter().map(|&c| {
                let c = c as usize;
                let (i, j, k) = (c % ex, (c / ex) % ey, c / (ex * ey));
                let w = i + 1 + sy * (j + 1 + (ey + 2) * (k + 1));
                let mut ghosts = [w; 4];
                for (g, (wall, ghost)) in ghosts.iter_mut().zip([
                    (i == 0, w - 1),
                    (i + 1 == ex, w + 1),
                    (j == 0, w - sy),
                    (j + 1 == ey, w + sy),
                ]) {
                    if wall {
                        *g = ghost;
                    }
                }
                (c, w, ghosts)
            }));
        walled_in(&mut self.walled, extents, field);
        grow(&mut self.processor_view, N * field.len());
        let view = self.processor_view[..N * field.len()]
            .as_chunks_mut::<N>()
            .0;
        let [current, next] = &mut self.walled;
        for _ in 0..steps {
            let source = current.as_chunks::<N>().0;
            for &(c, w, _) in &self.processor_walled {
                view[c] = source[w];
            }
            processor_faces(view, rate);
            let out = next.as_chunks_mut::<N>().0;
            make_planes(source, out, extents, &mut planes);
            for &(c, w, ghosts) in &self.processor_walled {
                let (a, r) = (&mut out[w], &mut rate[c]);
                for k in 0..N {
                    a[k] += r[k] * step_over_volume;
                    r[k] = 0.0;
                }
                // A ghost the cell does not face is the cell itself (a write of its own value).
                let value = out[w];
                for g in ghosts {
                    out[g] = value;
                }
            }
            mirror_ends(out, extents);
            std::mem::swap(current, next);
        }
        walled_out(&self.walled, extents, field);
    }

    /// The field in `source` and `next` sized alike, for the sweeps that keep the field in
    /// the two buffers (`conservative`).
    fn start_two_buffers<const N: usize>(&mut self, grid: &TensorGrid, field: &[[f64; N]]) {
        self.gather_source(grid, None, field);
        let len = self.source.len();
        if self.next.len() != len {
            self.next.clear();
            self.next.resize(len, 0.0);
        }
    }

    /// The padded field the rates are gathered from: Gamma a (`gamma`) or a.
    fn gather_source<const N: usize>(
        &mut self,
        grid: &TensorGrid,
        gamma: Option<&[f64]>,
        field: &[[f64; N]],
    ) {
        let n = field.len();
        let pad = grid.pad();
        let len = N * (n + 2 * pad);
        if self.layout != (N, n, pad) || self.source.len() != len {
            self.source.clear();
            self.source.resize(len, 0.0);
            self.next.clear();
            self.layout = (N, n, pad);
        }
        let inner = &mut self.source.as_chunks_mut::<N>().0[pad..pad + n];
        match gamma {
            Some(gamma) => {
                for ((s, a), &g) in inner.iter_mut().zip(field).zip(gamma) {
                    for j in 0..N {
                        s[j] = g * a[j];
                    }
                }
            }
            None => inner.copy_from_slice(field),
        }
    }
}

/// The walled-grid index of the first cell of row `row` (cell order: y + n_y z) of a grid of
/// `extents` cells inside one layer of ghosts.
fn walled_row([ex, ey, _]: [usize; 3], row: usize) -> usize {
    let (sy, sz) = (ex + 2, (ex + 2) * (ey + 2));
    1 + sy * (row % ey + 1) + sz * (row / ey + 1)
}

/// Lays the cell-order `cells` of a grid of `extents` into the walled grid `walled`, row by
/// row (the ghosts are left as they are).
fn lay_walled<const N: usize>(walled: &mut [[f64; N]], cells: &[[f64; N]], extents: [usize; 3]) {
    let ex = extents[0];
    for (row, values) in cells.chunks_exact(ex).enumerate() {
        let first = walled_row(extents, row);
        walled[first..first + ex].copy_from_slice(values);
    }
}

/// Grows the two walled buffers to `extents` and `N` components and lays `field` into the
/// first with its ghosts set. They only grow, so that the voidage (one component) and the
/// exchange fields (four) of a coupling step share them without zeroing 2.3 MB a step on the
/// dense scene; what a longer layout left in the ghosts along the edges is read only for the x
/// ghosts that the mirror overwrites.
fn walled_in<const N: usize>(walled: &mut [Vec<f64>; 2], extents: [usize; 3], field: &[[f64; N]]) {
    let [ex, ey, ez] = extents;
    let sz = (ex + 2) * (ey + 2);
    for buffer in walled.iter_mut() {
        grow(buffer, N * sz * (ez + 2));
    }
    let start = walled[0].as_chunks_mut::<N>().0;
    lay_walled(start, field, extents);
    for z in 1..=ez {
        mirror_plane(start, z, extents);
    }
    mirror_ends(start, extents);
}

/// The cells of the first walled buffer back into `field`.
fn walled_out<const N: usize>(walled: &[Vec<f64>; 2], extents: [usize; 3], field: &mut [[f64; N]]) {
    let ex = extents[0];
    let end = walled[0].as_chunks::<N>().0;
    for (row, values) in field.chunks_exact_mut(ex).enumerate() {
        let first = walled_row(extents, row);
        values.copy_from_slice(&end[first..first + ex]);
    }
}

/// Makes every plane of `out` with `planes(source, out, z)` from z = 1 up (it makes plane z and
/// returns how many planes from z it made: 1, or 2 for a pair) and mirrors the ghosts of each
/// plane made while it is in the L1 cache (a pass over all ghosts after the sub-step took 8 %
/// of the call).
fn make_planes<const N: usize>(
    source: &[[f64; N]],
    out: &mut [[f64; N]],
    extents: [usize; 3],
    planes: &mut impl FnMut(&[[f64; N]], &mut [[f64; N]], usize) -> usize,
) {
    let mut z = 1;
    while z <= extents[2] {
        let made = planes(source, out, z);
        for made_z in z..z + made {
            mirror_plane(out, made_z, extents);
        }
        z += made;
    }
}

/// `steps` sub-steps of `field` on the walled grid, laid into `walled[0]` (where they also end)
/// and back: each makes the planes of the other buffer with [`make_planes`], then the two z
/// ghost planes.
fn walled_substeps<const N: usize>(
    walled: &mut [Vec<f64>; 2],
    extents: [usize; 3],
    field: &mut [[f64; N]],
    steps: usize,
    mut planes: impl FnMut(&[[f64; N]], &mut [[f64; N]], usize) -> usize,
) {
    walled_in(walled, extents, field);
    let [current, next] = &mut *walled;
    for _ in 0..steps {
        let (source, out) = (current.as_chunks::<N>().0, next.as_chunks_mut::<N>().0);
        make_planes(source, out, extents, &mut planes);
        mirror_ends(out, extents);
        std::mem::swap(current, next);
    }
    walled_out(walled, extents, field);
}

/// Plane `z` (1 to n_z in the walled grid) of a uniform sub-step: a_c (1 - 6 k s) + k s
/// sum_f a_other for its cells (the neighbours summed in pairs; summed in a chain, the time was
/// the same), and values for the x ghosts between its rows that the mirror then replaces: one
/// loop from cell (1, 1, z) to (n_x, n_y, z), which vectorises (a loop per row of 31 cells did
/// not).
#[inline(always)]
fn uniform_plane<const N: usize>(
    source: &[[f64; N]],
    out: &mut [[f64; N]],
    [ex, ey, _]: [usize; 3],
    z: usize,
    ks: f64,
) {
    let (sy, sz) = (ex + 2, (ex + 2) * (ey + 2));
    let span = ex + sy * (ey - 1);
    let keep = 1.0 - 6.0 * ks;
    let first = 1 + sy + sz * z;
    let at = |offset: usize| &source[offset..offset + span];
    let (lower_z, lower_y) = (at(first - sz), at(first - sy));
    let (upper_y, upper_z) = (at(first + sy), at(first + sz));
    let along_x = &source[first - 1..first + span + 1];
    let plane = &mut out[first..first + span];
    for (c, a) in plane.iter_mut().enumerate() {
        let own = along_x[c + 1];
        for j in 0..N {
            let neighbours = (lower_z[c][j] + upper_z[c][j])
                + (lower_y[c][j] + upper_y[c][j])
                + (along_x[c][j] + along_x[c + 2][j]);
            a[j] = keep * own[j] + ks * neighbours;
        }
    }
}

/// The planes of a uniform sub-step from `z` on: `z` and `z + 1` as a pair
/// ([`uniform_plane_pair`]) while the grid has both, else `z` alone. Returns how many it made.
#[inline(always)]
fn uniform_planes<const N: usize>(
    source: &[[f64; N]],
    out: &mut [[f64; N]],
    extents: [usize; 3],
    z: usize,
    ks: f64,
) -> usize {
    if z < extents[2] {
        uniform_plane_pair(source, out, extents, z, ks);
        2
    } else {
        uniform_plane(source, out, extents, z, ks);
        1
    }
}

/// The planes of a plane-wise sub-step from `z` on (`kinds[z - 1]`: plane z's one conductance,
/// or `None` for several): two planes of the same conductance as a pair, one of one
/// conductance with the uniform update, another with the general one. Returns how many it
/// made.
#[inline(always)]
fn plane_wise_planes<const N: usize>(
    source: &[[f64; N]],
    out: &mut [[f64; N]],
    kinds: &[Option<f64>],
    conductance: &[Vec<f64>; 3],
    extents: [usize; 3],
    z: usize,
    s: f64,
) -> usize {
    match (kinds[z - 1], kinds.get(z).copied().flatten()) {
        (Some(k), Some(above)) if above == k => {
            uniform_plane_pair(source, out, extents, z, k * s);
            2
        }
        (Some(k), _) => {
            uniform_plane(source, out, extents, z, k * s);
            1
        }
        (None, _) => {
            general_plane(source, out, conductance, extents, z, s);
            1
        }
    }
}

/// Planes `z` and `z + 1` (z + 1 <= n_z) of a uniform sub-step in one loop: each cell's update
/// is [`uniform_plane`]'s, with its terms in the same order (the same bits), but the two planes
/// share the loads of the values between them: a cell of plane z is the lower z neighbour of
/// the one above it, which is its upper z neighbour. 12 loads for two cells where two passes
/// take 14; in a stand-alone loop on the dense scene's grid 0.38-0.39 against 0.42-0.46 ns per
/// cell, and the dense scene's voidage call about 0.95x (`docs/performance.md`, Zen 5). Written
/// with its slices cut here: built from a struct of the two planes' slices, the loop with four
/// components took twice as long.
#[inline(always)]
fn uniform_plane_pair<const N: usize>(
    source: &[[f64; N]],
    out: &mut [[f64; N]],
    extents: [usize; 3],
    z: usize,
    ks: f64,
) {
    let [ex, ey, _] = extents;
    let (sy, sz) = (ex + 2, (ex + 2) * (ey + 2));
    let span = ex + sy * (ey - 1);
    let keep = 1.0 - 6.0 * ks;
    let first = 1 + sy + sz * z;
    let at = |offset: usize| &source[offset..offset + span];
    let (below, lower_y, upper_y) = (at(first - sz), at(first - sy), at(first + sy));
    let (lower_y_above, upper_y_above, above) =
        (at(first + sz - sy), at(first + sz + sy), at(first + 2 * sz));
    let along_x = &source[first - 1..first + span + 1];
    let along_x_above = &source[first + sz - 1..first + sz + span + 1];
    let (lower, upper) = out[first..first + sz + span].split_at_mut(sz);
    let (lower, upper) = (&mut lower[..span], &mut upper[..span]);
    for (c, (a, a_above)) in lower.iter_mut().zip(upper.iter_mut()).enumerate() {
        let (own, own_above) = (along_x[c + 1], along_x_above[c + 1]);
        for j in 0..N {
            let neighbours = (below[c][j] + own_above[j])
                + (lower_y[c][j] + upper_y[c][j])
                + (along_x[c][j] + along_x[c + 2][j]);
            a[j] = keep * own[j] + ks * neighbours;
            let neighbours_above = (own[j] + above[c][j])
                + (lower_y_above[c][j] + upper_y_above[c][j])
                + (along_x_above[c][j] + along_x_above[c + 2][j]);
            a_above[j] = keep * own_above[j] + ks * neighbours_above;
        }
    }
}

/// Plane `z` (1 to n_z in the walled grid) of a general sub-step on the walled grid: a_c +
/// s sum_f k_f (a_other - a_c), the faces in the face sweep's order (-z, -y, -x, +x, +y, +z),
/// with the conductances laid out as the grid (`conductance[a][w]`, the face from w to w + s_a;
/// 0 at a wall, whose ghost then adds +0 as the padding does in [`sum_rates`]): [`sum_rates`]'
/// bits. One loop over the plane's cells and the x ghosts between its rows, as
/// [`uniform_plane`]; the mirror replaces the ghosts' values.
#[inline(always)]
fn general_plane<const N: usize>(
    source: &[[f64; N]],
    out: &mut [[f64; N]],
    [kx, ky, kz]: &[Vec<f64>; 3],
    [ex, ey, _]: [usize; 3],
    z: usize,
    s: f64,
) {
    let (sy, sz) = (ex + 2, (ex + 2) * (ey + 2));
    let span = ex + sy * (ey - 1);
    let first = 1 + sy + sz * z;
    let at = |offset: usize| &source[offset..offset + span];
    let (lower_z, lower_y) = (at(first - sz), at(first - sy));
    let (upper_y, upper_z) = (at(first + sy), at(first + sz));
    let along_x = &source[first - 1..first + span + 1];
    let (k_lower_z, k_lower_y) = (&kz[first - sz..][..span], &ky[first - sy..][..span]);
    let (k_upper_y, k_upper_z) = (&ky[first..][..span], &kz[first..][..span]);
    let k_along_x = &kx[first - 1..first + span];
    let plane = &mut out[first..first + span];
    for (c, a) in plane.iter_mut().enumerate() {
        let own = along_x[c + 1];
        let mut r = [0.0; N];
        for (kf, across) in [
            (k_lower_z[c], lower_z[c]),
            (k_lower_y[c], lower_y[c]),
            (k_along_x[c], along_x[c]),
            (k_along_x[c + 1], along_x[c + 2]),
            (k_upper_y[c], upper_y[c]),
            (k_upper_z[c], upper_z[c]),
        ] {
            for j in 0..N {
                r[j] += kf * (across[j] - own[j]);
            }
        }
        for j in 0..N {
            a[j] = own[j] + r[j] * s;
        }
    }
}

/// `true` for a grid with three axes (the walled sweeps' condition).
fn three_axes(grid: &TensorGrid) -> bool {
    grid.strides[1] != 0 && grid.strides[2] != 0
}

/// Sets the ghost cells of plane `z` of a walled grid (`extents` cells inside a layer of
/// ghosts, x fastest) to the values of the cells they face: the x ghosts of every row, then the
/// two y ghost rows. The ghosts along the grid's edges are read by no cell and left as they are.
fn mirror_plane<const N: usize>(walled: &mut [[f64; N]], z: usize, [ex, ey, _]: [usize; 3]) {
    let (sy, sz) = (ex + 2, (ex + 2) * (ey + 2));
    let plane = sz * z;
    for y in 1..=ey {
        let row = plane + sy * y;
        walled[row] = walled[row + 1];
        walled[row + ex + 1] = walled[row + ex];
    }
    let (low, high) = (plane + sy + 1, plane + sy * ey + 1);
    walled.copy_within(low..low + ex, low - sy);
    walled.copy_within(high..high + ex, high + sy);
}

/// The two z ghost planes of a walled grid, once its planes' own ghosts are set.
fn mirror_ends<const N: usize>(walled: &mut [[f64; N]], [ex, ey, ez]: [usize; 3]) {
    let sz = (ex + 2) * (ey + 2);
    walled.copy_within(sz..2 * sz, 0);
    walled.copy_within(sz * ez..sz * (ez + 1), sz * (ez + 1));
}

/// Hands each cell's s_c and rate sum_f k_f (s_other - s_c) to `sink`, in cell order, from the
/// padded `source` and the conductances laid out by axis (a free function, so that a sink may
/// write the scratch's other buffer).
#[inline]
fn sum_rates<const N: usize>(
    grid: &TensorGrid,
    conductance: &[Vec<f64>; 3],
    source: &[f64],
    n: usize,
    mut sink: impl FnMut(usize, [f64; N], [f64; N]),
) {
    let pad = grid.pad();
    let source = &source.as_chunks::<N>().0;
    let [sx, sy, sz] = grid.strides;
    // The x axis has stride 1 on every grid (`detect` guarantees it), so a cell's x neighbours
    // and itself are read from one window (index c is cell c - 1, c + 1 the cell, c + 2 cell
    // c + 1) and its two x faces from another (c the face to c - 1, c + 1 the face to c + 1):
    // fewer pointers than a slice per neighbour, which leaves the loop without reloads from
    // the stack.
    debug_assert_eq!(sx, 1);
    // The other slices are cell-aligned: index c of `lower_z` is cell c - s_z, and so on.
    let at = |offset: usize| &source[offset..offset + n];
    let (lower_z, lower_y) = (at(pad - sz), at(pad - sy));
    let (upper_y, upper_z) = (at(pad + sy), at(pad + sz));
    let along_x = &source[pad - 1..pad + n + 1];
    let k = |a: usize, offset: usize| &conductance[a][offset..offset + n];
    let (k_lower_z, k_lower_y) = (k(2, pad - sz), k(1, pad - sy));
    let (k_upper_y, k_upper_z) = (k(1, pad), k(2, pad));
    let k_along_x = &conductance[0][pad - 1..pad + n];
    for c in 0..n {
        let own = along_x[c + 1];
        let mut r = [0.0; N];
        for (kf, across) in [
            (k_lower_z[c], lower_z[c]),
            (k_lower_y[c], lower_y[c]),
            (k_along_x[c], along_x[c]),
            (k_along_x[c + 1], along_x[c + 2]),
            (k_upper_y[c], upper_y[c]),
            (k_upper_z[c], upper_z[c]),
        ] {
            for j in 0..N {
                r[j] += kf * (across[j] - own[j]);
            }
        }
        sink(c, own, r);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::{BoxMesh, SplitMix64};

    #[test]
    fn a_cover_shown_by_blocks_is_a_cover() {
        let mut rng = SplitMix64::new(7);
        let mut scratch = CoverScratch::default();
        let mut shown = [0; 4];
        for (d, dims) in [[13, 11, 9], [17, 1, 12], [40, 1, 1], [8, 8, 8]]
            .into_iter()
            .enumerate()
        {
            let m = BoxMesh::new(dims[0], dims[1], dims[2], 0.01);
            let grid = TensorGrid::detect(&m.topology()).unwrap();
            let n = m.volumes.len();
            for trial in 0..300 {
                // Seeds of 1-6 layers or more, from one to half the cells, at random cells.
                let fewest = 1 + rng.below(6) as i32;
                let count = 1 + rng.below(n as u64 / 2) as usize;
                let cells: Vec<u32> = (0..count).map(|_| rng.below(n as u64) as u32).collect();
                let layers: Vec<i32> = (0..count)
                    .map(|s| {
                        if s == 0 {
                            fewest
                        } else {
                            fewest + rng.below(3) as i32
                        }
                    })
                    .collect();
                if !grid.seeds_cover(&cells, &layers, &mut scratch) {
                    continue;
                }
                shown[d] += 1;
                let mut reach = vec![-1; n];
                for (&c, &l) in cells.iter().zip(&layers) {
                    reach[c as usize] = reach[c as usize].max(l);
                }
                grid.spread_reach(&mut reach);
                let outside = reach.iter().filter(|&&r| r < 0).count();
                assert_eq!(
                    outside, 0,
                    "{dims:?}, trial {trial}: cells outside every region"
                );
            }
        }
        // Both answers come up for every grid, so the covers checked are not only the easy ones.
        assert!(
            shown.iter().all(|&k| (20..280).contains(&k)),
            "covers shown: {shown:?}"
        );
    }

    #[test]
    fn a_box_is_a_grid_and_a_shuffled_or_partial_one_is_not() {
        let m = BoxMesh::new(4, 3, 2, 0.1);
        let grid = TensorGrid::detect(&m.topology()).expect("a box is a grid");
        assert_eq!(grid.extents(), [4, 3, 2]);
        assert_eq!(grid.strides, [1, 4, 12]);
        // One layer of cells: two axes.
        let flat = BoxMesh::new(5, 3, 1, 0.1);
        let grid = TensorGrid::detect(&flat.topology()).unwrap();
        assert_eq!((grid.extents(), grid.strides), ([5, 3, 1], [1, 5, 0]));
        // Faces out of upper-triangular order, a missing face, a face across a row's end.
        let mut swapped = m.clone();
        swapped.owner.swap(0, 1);
        swapped.neighbour.swap(0, 1);
        assert!(TensorGrid::detect(&swapped.topology()).is_none());
        let mut fewer = m.clone();
        fewer.owner.pop();
        fewer.neighbour.pop();
        fewer.coefficient.pop();
        assert!(TensorGrid::detect(&fewer.topology()).is_none());
        let mut wrapped = m.clone();
        // Cell 3 ends its row: its +x face would go to cell 4, the start of the next row.
        let f = (0..wrapped.owner.len())
            .find(|&f| wrapped.owner[f] == 3 && wrapped.neighbour[f] == 7)
            .unwrap();
        wrapped.neighbour[f] = 4;
        assert!(TensorGrid::detect(&wrapped.topology()).is_none());
    }

    /// A scratch used on one layout, then on another of the same buffer length (7 x 1 x 1
    /// cells with four components, 6 x 4 x 1 with one: 36 entries each), holds zeros in the
    /// padding of both buffers, which no sweep writes, and sweeps as a fresh scratch does.
    #[test]
    fn another_layout_of_the_same_length_starts_from_zero_padding() {
        let sweep = |m: &BoxMesh, field: &mut [f64], scratch: &mut GridScratch| {
            let grid = TensorGrid::detect(&m.topology()).unwrap();
            let faces: Vec<(u32, u32, f64)> = (0..m.owner.len())
                .map(|f| (m.owner[f] as u32, m.neighbour[f] as u32, m.coefficient[f]))
                .collect();
            let step_over_volume = vec![0.1 / m.coefficient[0]; m.volumes.len()];
            scratch.set_conductances(
                &grid,
                m.volumes.len(),
                &faces,
                (m.owner.len() as u64, 0),
                None,
            );
            match field.len() / m.volumes.len() {
                4 => scratch.substeps(
                    &grid,
                    None,
                    &step_over_volume,
                    None,
                    field.as_chunks_mut::<4>().0,
                    3,
                ),
                _ => scratch.substeps(
                    &grid,
                    None,
                    &step_over_volume,
                    None,
                    field.as_chunks_mut::<1>().0,
                    3,
                ),
            }
            grid.pad()
        };
        let (line, plane) = (BoxMesh::new(7, 1, 1, 0.1), BoxMesh::new(6, 4, 1, 0.1));
        let mut four: Vec<f64> = (0..28).map(|i| 1.0 + i as f64).collect();
        let mut scratch = GridScratch::default();
        sweep(&line, &mut four, &mut scratch);
        let start: Vec<f64> = (0..24).map(|i| (i % 5) as f64).collect();
        let (mut reused, mut fresh) = (start.clone(), start);
        let pad = sweep(&plane, &mut reused, &mut scratch);
        sweep(&plane, &mut fresh, &mut GridScratch::default());
        assert_eq!(scratch.source.len(), 36);
        for buffer in [&scratch.source, &scratch.next] {
            assert!(buffer[..pad]
                .iter()
                .chain(&buffer[pad + 24..])
                .all(|&v| v == 0.0));
        }
        for (r, f) in reused.iter().zip(&fresh) {
            assert_eq!(r.to_bits(), f.to_bits());
        }
    }

    /// The paired planes of the uniform sweep give each plane's own update to the bit, for one
    /// and four components, on a grid whose rows are not square: an index slip between the two
    /// planes (a neighbour taken from the wrong plane or row) changes the values, since the
    /// field is random.
    #[test]
    fn paired_planes_equal_single_planes_to_the_bit() {
        fn check<const N: usize>(extents: [usize; 3]) {
            let [ex, ey, ez] = extents;
            let len = (ex + 2) * (ey + 2) * (ez + 2);
            let mut rng = crate::test_util::SplitMix64::new(71);
            let source: Vec<[f64; N]> = (0..len)
                .map(|_| std::array::from_fn(|_| rng.unit()))
                .collect();
            let (mut single, mut paired) = (vec![[0.0; N]; len], vec![[0.0; N]; len]);
            for z in 1..=ez {
                uniform_plane(&source, &mut single, extents, z, 0.15);
            }
            for z in (1..ez).step_by(2) {
                uniform_plane_pair(&source, &mut paired, extents, z, 0.15);
            }
            if ez % 2 == 1 {
                uniform_plane(&source, &mut paired, extents, ez, 0.15);
            }
            let mut nonzero = 0;
            for (s, p) in single.iter().zip(&paired) {
                for j in 0..N {
                    assert_eq!(
                        s[j].to_bits(),
                        p[j].to_bits(),
                        "{extents:?}, {N} components"
                    );
                    nonzero += usize::from(s[j] != 0.0);
                }
            }
            assert!(
                nonzero >= N * ex * ey * ez,
                "{extents:?}: the planes were made"
            );
        }
        for extents in [[5, 3, 4], [4, 6, 7], [3, 2, 2]] {
            check::<1>(extents);
            check::<4>(extents);
        }
    }
}
