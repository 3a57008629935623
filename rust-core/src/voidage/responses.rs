//! Unit responses of the explicit diffusion: for a scene with few non-zero cells (a handful of
//! coarse particles in a large mesh), the diffusion of a field is composed from the response of
//! the operator to a unit value in each of those cells, kept while the operator stays the same.
//!
//! The sub-steps of [`run_diffusion`](super::smoothing) are a linear map L^n of the field, fixed
//! by the face conductances, the pseudo-time step and the step count (the plan). For a field
//! that is non-zero in the seed cells s only, L^n a = sum_s a_s G_s with G_s = L^n e_s, the
//! response to a unit value in cell s. A particle that stays in its cell keeps its seed and,
//! with Gamma unchanged around it, its G_s, so a coupling step costs one pass over the cells G_s
//! covers, per field, instead of n sub-steps over the cells within n face layers of it; and the
//! four exchange fields (`smoothExchange`), which sit in the same cells as the voidage, reuse the
//! responses the voidage made in the same step.
//!
//! Each G_s is made by the same sub-steps, with the same operations in the same order, as the
//! narrow-band sweep of a field that is 1 in cell s and 0 elsewhere, so it is that sweep's result
//! to the bit. The composed field differs from the sweep of the whole field by round-off only
//! (a_s G_s against L^n (a_s e_s), and the order of the sums over seeds): the total is conserved
//! to round-off because each G_s is, and it is non-negative because each G_s is. Which way a
//! field is diffused depends only on the seeds and the mesh, never on what the cache holds, so
//! the result of a step does not depend on the steps before it.

use super::halo::CellFaces;

/// Largest number of seed cells whose field is composed from responses.
pub(crate) const MAX_SEEDS: usize = 64;

/// The responses are used while the seeds' separate reaches, counted as octahedra of `steps`
/// face layers, add up to at most this multiple of the cells within reach of all of them: each
/// response costs the sub-steps over its own reach once, so seeds that crowd together (whose
/// reaches overlap) are cheaper swept together.
pub(crate) const OVERLAP_LIMIT: f64 = 2.0;

/// Entries (cells of all responses) kept across calls; the cache is emptied at the start of a
/// call whose new responses could pass it (2^22 entries, 48 MB).
const MAX_ENTRIES: usize = 1 << 22;

/// Cells within `steps` face layers of one cell of a structured hexahedral mesh (an octahedron):
/// (2 s + 1)(2 s^2 + 2 s + 3) / 3.
#[must_use]
pub(crate) fn octahedron_cells(steps: usize) -> f64 {
    let s = steps as f64;
    (2.0 * s + 1.0) * (2.0 * s * s + 2.0 * s + 3.0) / 3.0
}

/// The explicit operator of one plan, as the sub-steps read it.
#[derive(Clone, Copy)]
pub(crate) struct Operator<'a> {
    pub(crate) adjacency: &'a CellFaces,
    /// (owner, neighbour, conductance) per internal face, m; `paper` weights the values instead.
    pub(crate) faces: &'a [(u32, u32, f64)],
    /// dtau / V_c, 1/m.
    pub(crate) step_over_volume: &'a [f64],
    /// Gamma_c for `paper` (flux c_f (Gamma_N a_N - Gamma_P a_P)), `None` for `conservative`.
    pub(crate) paper_gamma: Option<&'a [f64]>,
    pub(crate) steps: usize,
}

/// Identity of the operator the responses were made with: mesh, conductances (their version
/// counter), step count and pseudo-time step (bits), `paper`.
pub(crate) type OperatorKey = (u64, u64, usize, u64, bool);

/// The responses of one operator, per seed cell, and the scratch that makes them.
#[derive(Debug, Clone, Default)]
pub(crate) struct UnitResponses {
    made_for: Option<OperatorKey>,
    /// Per cell: 1 + the index in `spans` of its response, 0 for none.
    slot: Vec<u32>,
    /// Cells with a response (to clear `slot`).
    held: Vec<u32>,
    /// Entries of each response in `cells` / `weights`, and its largest |weight|.
    spans: Vec<(usize, usize, f64)>,
    cells: Vec<u32>,
    weights: Vec<f64>,
    /// One response in the making: cells by face layers from the seed, their local index
    /// (u32::MAX for none, between calls everywhere), the cells within d layers, values, rates.
    order: Vec<u32>,
    local: Vec<u32>,
    layer_end: Vec<usize>,
    value: Vec<f64>,
    source: Vec<f64>,
    rate: Vec<f64>,
    /// Face rows of `order` (local index across, conductance) and dtau / V per listed cell.
    row_start: Vec<usize>,
    row_entries: Vec<(u32, f64)>,
    step_scale: Vec<f64>,
    /// sum_s |a_s| max |G_s| over the seeds and components of the last composition: no entry of
    /// its result is larger (up to rounding).
    last_bound: f64,
    /// The seeds' values of the field being composed, N per seed.
    seed_values: Vec<f64>,
}

impl UnitResponses {
    /// Replaces `field`, non-zero in the cells `seeds` only (in cell order), by L^n field,
    /// composed from the seeds' responses, made with `operator` for those not held for `key`.
    pub(crate) fn diffuse<const N: usize>(
        &mut self,
        key: OperatorKey,
        operator: Operator<'_>,
        seeds: &[u32],
        field: &mut [[f64; N]],
    ) {
        let n_cells = field.len();
        if self.slot.len() != n_cells || self.made_for != Some(key) {
            self.clear(n_cells);
            self.made_for = Some(key);
        }
        // Room for the missing responses (estimated as octahedra; exact on a hexahedral mesh): the
        // cache is emptied between calls, never during one, so that all of this call's
        // responses are held when they are composed.
        let missing = seeds
            .iter()
            .filter(|&&s| self.slot[s as usize] == 0)
            .count();
        let bound = octahedron_cells(operator.steps).min(n_cells as f64);
        if self.cells.len() as f64 + missing as f64 * bound > MAX_ENTRIES as f64 {
            self.clear(n_cells);
            self.made_for = Some(key);
        }
        for &s in seeds {
            if self.slot[s as usize] == 0 {
                self.make(operator, s);
            }
        }
        self.seed_values.clear();
        for &s in seeds {
            let s = s as usize;
            self.seed_values.extend_from_slice(&field[s]);
            field[s] = [0.0; N];
        }
        self.last_bound = 0.0;
        for (k, &s) in seeds.iter().enumerate() {
            let (start, end, largest) = self.spans[self.slot[s as usize] as usize - 1];
            let a = &self.seed_values[k * N..(k + 1) * N];
            self.last_bound += largest * a.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
            for (&c, &w) in self.cells[start..end].iter().zip(&self.weights[start..end]) {
                let out = &mut field[c as usize];
                for j in 0..N {
                    out[j] += a[j] * w;
                }
            }
        }
    }

    /// The cells covered by the responses of `seeds` (each held), seed by seed.
    pub(crate) fn covered<'a>(&'a self, seeds: &'a [u32]) -> impl Iterator<Item = usize> + 'a {
        seeds.iter().flat_map(move |&s| {
            let (start, end, _) = self.spans[self.slot[s as usize] as usize - 1];
            self.cells[start..end].iter().map(|&c| c as usize)
        })
    }

    /// sum_s |a_s| max |G_s| of the last [`UnitResponses::diffuse`]: a bound on the magnitude of
    /// every entry it wrote (each is a sum of a_s G_s[c] over the seeds), up to rounding.
    pub(crate) fn last_bound(&self) -> f64 {
        self.last_bound
    }

    /// Number of responses held.
    #[cfg(test)]
    pub(crate) fn held(&self) -> usize {
        self.held.len()
    }

    /// Forgets every response (keeps the buffers).
    fn clear(&mut self, n_cells: usize) {
        if self.slot.len() == n_cells {
            for &c in &self.held {
                self.slot[c as usize] = 0;
            }
        } else {
            self.slot.clear();
            self.slot.resize(n_cells, 0);
            self.local.clear();
            self.local.resize(n_cells, u32::MAX);
        }
        self.held.clear();
        self.spans.clear();
        self.cells.clear();
        self.weights.clear();
    }

    /// Makes the response of `seed`: the sub-steps of the narrow-band sweep on a unit value in
    /// `seed`, over the cells within `steps` face layers of it (the field is zero beyond
    /// `step` layers at sub-step `step`).
    fn make(&mut self, operator: Operator<'_>, seed: u32) {
        let Operator {
            adjacency,
            faces,
            step_over_volume,
            paper_gamma,
            steps,
        } = operator;
        self.order.clear();
        self.layer_end.clear();
        self.order.push(seed);
        self.local[seed as usize] = 0;
        self.layer_end.push(1);
        let mut layer_start = 0;
        for _ in 0..steps {
            let end = self.order.len();
            for i in layer_start..end {
                for &other in adjacency.neighbours_of(self.order[i] as usize) {
                    if self.local[other as usize] == u32::MAX {
                        self.local[other as usize] = self.order.len() as u32;
                        self.order.push(other);
                    }
                }
            }
            layer_start = end;
            self.layer_end.push(self.order.len());
        }
        let n = self.order.len();
        // The face rows of the listed cells, in face order, with the local index of the cell
        // across; cells beyond the list (zero throughout) point at the extra zero entry n.
        self.row_start.clear();
        self.row_entries.clear();
        self.row_start.push(0);
        self.step_scale.clear();
        for &c in &self.order {
            let c = c as usize;
            for (&f, &other) in adjacency.of(c).iter().zip(adjacency.neighbours_of(c)) {
                let j = self.local[other as usize];
                let j = if j == u32::MAX { n as u32 } else { j };
                self.row_entries.push((j, faces[f as usize].2));
            }
            self.row_start.push(self.row_entries.len());
            self.step_scale.push(step_over_volume[c]);
        }
        self.value.clear();
        self.value.resize(n, 0.0);
        self.value[0] = 1.0;
        self.source.clear();
        self.source.resize(n + 1, 0.0);
        self.rate.clear();
        self.rate.resize(n, 0.0);
        for step in 0..steps {
            // The face flux is k (s_N - s_P) with s = Gamma a (`paper`) or s = a; a is zero
            // beyond `step` layers, so s is too.
            let within = self.layer_end[step];
            match paper_gamma {
                Some(gamma) => {
                    for i in 0..within {
                        self.source[i] = gamma[self.order[i] as usize] * self.value[i];
                    }
                }
                None => self.source[..within].copy_from_slice(&self.value[..within]),
            }
            let live = self.layer_end[step + 1];
            for i in 0..live {
                let own = self.source[i];
                let mut r = 0.0;
                for &(j, k) in &self.row_entries[self.row_start[i]..self.row_start[i + 1]] {
                    r += k * (self.source[j as usize] - own);
                }
                self.rate[i] = r;
            }
            for i in 0..live {
                self.value[i] += self.rate[i] * self.step_scale[i];
            }
        }
        let start = self.cells.len();
        let mut largest = 0.0_f64;
        for (&c, &w) in self.order.iter().zip(&self.value) {
            if w != 0.0 {
                self.cells.push(c);
                self.weights.push(w);
                largest = largest.max(w.abs());
            }
        }
        self.spans.push((start, self.cells.len(), largest));
        self.slot[seed as usize] = self.spans.len() as u32;
        self.held.push(seed);
        for &c in &self.order {
            self.local[c as usize] = u32::MAX;
        }
    }
}
