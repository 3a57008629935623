//! Each particle's candidate cell centres for [`SizeWeighted`](super::SizeWeighted), kept
//! between coupling steps while the particle stays near where they were found: a Verlet list
//! with a skin, as DEM and MD codes keep neighbour lists.
//!
//! A coarse particle's search scans the buckets of the cell-centre index about its sphere
//! (r about a cell: some 25 centres over nine rows of buckets, four of them inside), and in a
//! coupled run the particles move a small part of a cell per coupling step. So the search is
//! done for a sphere a skin larger, r_list = (1 + [`SKIN`]) r, and its centres kept in the
//! scan's order. While the particle has moved less than the skin, every centre now inside is
//! in the list: |x_c - x| <= r and |x - x_list| + r <= 0.999 r_list give |x_c - x_list| <=
//! 0.999 r_list (the 0.1 % absorbs the round-off of the computed distances). The step then
//! tests only the list's centres (about eight for r = h), with the scan's arithmetic and in
//! its order: the same visits, order and distances as a fresh search, to the bit.

use nalgebra::Vector3;

use super::size_weighted::{CellCentreIndex, HostEntry, SCAN_BUFFER};

/// The list's reach beyond the particle radius, as a fraction of it: the distance a particle
/// may move before its list is found again. A quarter of r = h lists about eight centres, and
/// at 0.05 h of travel a step a list serves five steps or more.
pub const SKIN: f64 = 0.25;

/// Fraction of a list's reach a query may use (the margin for round-off, as the index's host
/// neighbourhoods keep).
const REACH_SAFETY: f64 = 0.999;

/// Compaction threshold: the lists are repacked when the stale entries left by lists found
/// again exceed the live ones by this many.
const SLACK: usize = 4096;

/// A listed centre: its cell and its coordinates (m), copied from the index so that a step
/// reads its lists in sequence instead of gathering centres and cells from all over it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate {
    centre: [f64; 3],
    cell: u32,
}

/// The candidate lists of the particle slots of one [`CellCentreIndex`]; buffers are reused
/// (no allocation once they have grown to a run's particle count and list sizes).
#[derive(Debug, Clone, Default)]
pub struct CandidateLists {
    /// The index the lists were found in ([`CellCentreIndex::id`]) and the slot count.
    owner: Option<(u64, usize)>,
    /// Per slot: where its list was found (m).
    anchors: Vec<[f64; 3]>,
    /// Per slot: the list's reach r_list (m); 0 for no list.
    reach: Vec<f64>,
    /// Per slot: its entries' range in `entries`.
    ranges: Vec<(usize, usize)>,
    /// The lists, each in the scan's order.
    entries: Vec<Candidate>,
    /// Entries of the current lists (the rest of `entries` is stale).
    live: usize,
    /// Repacking buffer.
    spare: Vec<Candidate>,
    /// Lists found since creation (for tests and profiles).
    finds: usize,
    /// The candidates inside one sphere (cell, squared distance): kept here so that a query
    /// does not zero a buffer of its own (1 kB a particle).
    picked: Vec<(u32, f64)>,
}

impl CandidateLists {
    /// No lists yet: each slot's first search finds its list.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// How many lists have been found (searched for) since creation.
    #[must_use]
    pub fn finds(&self) -> usize {
        self.finds
    }

    /// Starts a pass over `n_slots` particle slots searched in `index`: forgets every list
    /// when the index or the slot count changed (a new mesh, particles added or removed), and
    /// repacks the lists when stale entries have piled up.
    pub(crate) fn begin(&mut self, index: &CellCentreIndex, n_slots: usize) {
        let owner = Some((index.id(), n_slots));
        if self.owner != owner {
            self.owner = owner;
            self.anchors.clear();
            self.reach.clear();
            self.ranges.clear();
            self.entries.clear();
            self.live = 0;
            return;
        }
        if self.entries.len() > 2 * self.live + SLACK {
            self.spare.clear();
            for range in &mut self.ranges {
                let start = self.spare.len();
                self.spare
                    .extend_from_slice(&self.entries[range.0..range.1]);
                *range = (start, self.spare.len());
            }
            std::mem::swap(&mut self.entries, &mut self.spare);
        }
    }

    /// As [`CellCentreIndex::for_each_inside_from`] for slot `slot` (of the pass begun with
    /// [`CandidateLists::begin`]), `host` giving its host cell's entry when needed: the
    /// slot's list while the particle is inside its skin; else the host shortcuts; else the
    /// list found again. All three visit what the scan visits, in its order, with its
    /// distances.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn for_each_inside(
        &mut self,
        index: &CellCentreIndex,
        slot: usize,
        host: impl FnOnce() -> Option<HostEntry>,
        x: [f64; 3],
        r: f64,
        mut visit: impl FnMut(usize, f64),
    ) {
        let reach = (1.0 + SKIN) * r;
        if !((r * r).is_normal() && (reach * reach).is_normal()) {
            // Radii whose squares leave the normal range take the scan's scaled arithmetic.
            index.for_each_inside_from(host(), x, r, visit);
            return;
        }
        if let Some(&reach_listed) = self.reach.get(slot) {
            let moved2 = (Vector3::from(self.anchors[slot]) - Vector3::from(x)).norm_squared();
            let room = REACH_SAFETY * reach_listed - r;
            if room > 0.0 && moved2 < room * room {
                let (start, end) = self.ranges[slot];
                visit_inside(&self.entries[start..end], &mut self.picked, x, r, visit);
                return;
            }
        }
        if index.host_decides(host(), x, r, &mut visit) {
            return;
        }
        // Slot arrays are sized at the first list, so that runs of fine particles only (the
        // host shortcuts) hold none.
        let n_slots = self.owner.map_or(0, |(_, n)| n);
        if self.reach.len() != n_slots {
            self.anchors.resize(n_slots, [0.0; 3]);
            self.reach.resize(n_slots, 0.0);
            self.ranges.resize(n_slots, (0, 0));
        }
        let (start, end) = self.ranges[slot];
        self.live -= end - start;
        let start = self.entries.len();
        let entries = &mut self.entries;
        index.for_each_within(x, reach, |cell, centre| {
            // Cells fit u32: the index holds the cells of a mesh (u32 indices).
            entries.push(Candidate {
                centre,
                cell: cell as u32,
            });
        });
        self.ranges[slot] = (start, self.entries.len());
        self.live += self.entries.len() - start;
        self.anchors[slot] = x;
        self.reach[slot] = reach;
        self.finds += 1;
        visit_inside(&self.entries[start..], &mut self.picked, x, r, visit);
    }
}

/// Calls `visit(cell, distance)` for the candidates with |x - x_c| <= r, in the list's order,
/// with the scan's arithmetic. Branch-free as the scan's runs (a list of about eight centres
/// holds about four inside), through `picked` (grown to [`SCAN_BUFFER`] entries once).
#[inline]
fn visit_inside(
    listed: &[Candidate],
    picked: &mut Vec<(u32, f64)>,
    x: [f64; 3],
    r: f64,
    mut visit: impl FnMut(usize, f64),
) {
    if picked.len() != SCAN_BUFFER {
        picked.resize(SCAN_BUFFER, (0, 0.0));
    }
    let p = Vector3::from(x);
    let r2 = r * r;
    for chunk in listed.chunks(SCAN_BUFFER) {
        let mut n_picked = 0;
        for candidate in chunk {
            let d2 = (Vector3::from(candidate.centre) - p).norm_squared();
            // n_picked < SCAN_BUFFER here (at most the chunk's earlier entries): the mask only
            // spares the bounds check.
            picked[n_picked % SCAN_BUFFER] = (candidate.cell, d2);
            n_picked += usize::from(d2 <= r2);
        }
        for &(cell, d2) in &picked[..n_picked] {
            visit(cell as usize, d2.sqrt());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interpolation::{SizeWeighted, SizeWeightedStencil, PARTIAL_WIDTH};
    use crate::particles::ParticleView;
    use crate::test_util::{BoxMesh, SplitMix64};

    /// Scattered centres (a strongly irregular mesh) and a box of cubic cells.
    fn meshes(rng: &mut SplitMix64) -> Vec<Vec<[f64; 3]>> {
        let scattered = (0..600)
            .map(|_| [0, 1, 2].map(|a| rng.range(0.0, if a == 2 { 0.3 } else { 0.1 })))
            .collect();
        let grid = BoxMesh::new(12, 12, 12, 0.01).centres;
        vec![scattered, grid]
    }

    /// `frames` positions of `n` particles, each moving a step of its own (0 to 0.3 of its
    /// radius, some not at all) in a fixed direction, with radii from fine to coarse.
    fn moving(rng: &mut SplitMix64, n: usize, frames: usize) -> (Vec<Vec<[f64; 3]>>, Vec<f64>) {
        let radii: Vec<f64> = (0..n)
            .map(|i| match i % 4 {
                0 => 0.001,
                1 => 0.006,
                2 => 0.01,
                _ => rng.range(0.004, 0.02),
            })
            .collect();
        let start: Vec<[f64; 3]> = (0..n)
            .map(|_| [0, 1, 2].map(|a| rng.range(-0.01, if a == 2 { 0.31 } else { 0.11 })))
            .collect();
        let steps: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let size = if i % 5 == 0 { 0.0 } else { rng.range(0.0, 0.3) };
                rng.vec3(-1.0, 1.0)
                    .map(|c| c * size * radii[i] / 3f64.sqrt())
            })
            .collect();
        let frames = (0..frames)
            .map(|t| {
                start
                    .iter()
                    .zip(&steps)
                    .map(|(x, d)| [0, 1, 2].map(|a| x[a] + t as f64 * d[a]))
                    .collect()
            })
            .collect();
        (frames, radii)
    }

    fn visits(f: impl FnOnce(&mut dyn FnMut(usize, f64))) -> Vec<(usize, u64)> {
        let mut seen = Vec::new();
        f(&mut |c, d| seen.push((c, d.to_bits())));
        seen
    }

    #[test]
    fn kept_lists_visit_what_the_scan_visits() {
        let mut rng = SplitMix64::new(7);
        for centres in meshes(&mut rng) {
            let index = CellCentreIndex::new(&centres).unwrap();
            let n = 200;
            let (frames, radii) = moving(&mut rng, n, 30);
            let hosts: Vec<i32> = (0..n)
                .map(|_| rng.below(centres.len() as u64) as i32)
                .collect();
            let mut lists = CandidateLists::new();
            let mut listed = 0;
            for positions in &frames {
                lists.begin(&index, n);
                for i in 0..n {
                    let (x, r) = (positions[i], radii[i]);
                    let host = || index.host_entry(hosts[i]);
                    let scanned = visits(|v| index.for_each_inside_from(host(), x, r, v));
                    let kept = visits(|v| lists.for_each_inside(&index, i, host, x, r, v));
                    assert_eq!(kept, scanned, "particle {i} at {x:?}, r = {r}");
                    listed += usize::from(!scanned.is_empty());
                }
            }
            // Lists were kept across frames, and found again as the particles moved on.
            let coarse_slots = lists.reach.iter().filter(|&&r| r > 0.0).count();
            assert!(coarse_slots > n / 3, "{coarse_slots} slots with lists");
            assert!(
                lists.finds() > coarse_slots && lists.finds() < 30 * coarse_slots / 3,
                "{} finds for {coarse_slots} slots over 30 frames",
                lists.finds()
            );
            assert!(listed > 30 * n / 5, "{listed} non-empty visits");
        }
    }

    #[test]
    fn lists_are_forgotten_with_their_index_or_slot_count_and_repacked() {
        let mut rng = SplitMix64::new(8);
        let centres = BoxMesh::new(10, 10, 10, 0.01).centres;
        let (first, second) = (
            CellCentreIndex::new(&centres).unwrap(),
            CellCentreIndex::new(&centres).unwrap(),
        );
        let (x, r) = ([0.05, 0.05, 0.05], 0.012);
        let mut lists = CandidateLists::new();
        let run = |index: &CellCentreIndex, n: usize, lists: &mut CandidateLists| {
            lists.begin(index, n);
            visits(|v| lists.for_each_inside(index, 0, || None, x, r, v))
        };
        let seen = run(&first, 1, &mut lists);
        assert!(seen.len() > 4);
        assert_eq!(run(&first, 1, &mut lists), seen);
        assert_eq!(lists.finds(), 1);
        assert_eq!(run(&second, 1, &mut lists), seen);
        assert_eq!(lists.finds(), 2, "another index");
        assert_eq!(run(&second, 2, &mut lists), seen);
        assert_eq!(lists.finds(), 3, "another slot count");
        // Lists found again and again leave stale entries, repacked at the next pass.
        let mut moved = x;
        for _ in 0..2000 {
            moved[0] = 0.05 + rng.range(-0.01, 0.01);
            lists.begin(&second, 2);
            let kept = visits(|v| lists.for_each_inside(&second, 0, || None, moved, r, v));
            let scanned = visits(|v| second.for_each_inside(moved, r, v));
            assert_eq!(kept, scanned);
        }
        assert!(lists.finds() > 1000);
        assert!(lists.entries.len() <= 2 * lists.live + SLACK + 64);
        assert_eq!(lists.live, lists.ranges[0].1 - lists.ranges[0].0);
    }

    #[test]
    fn kept_candidates_give_the_direct_values_bitwise() {
        let mut rng = SplitMix64::new(9);
        let mesh = BoxMesh::new(14, 14, 14, 0.01);
        let index = CellCentreIndex::new(&mesh.centres).unwrap();
        let n = 150;
        let (frames, radii) = moving(&mut rng, n, 12);
        let u: Vec<[f64; 3]> = (0..mesh.centres.len())
            .map(|_| rng.vec3(-1.0, 1.0))
            .collect();
        let g: Vec<[f64; 3]> = (0..mesh.centres.len())
            .map(|_| rng.vec3(-5.0, 5.0))
            .collect();
        let (mut lists, mut stencil) = (CandidateLists::new(), SizeWeightedStencil::new());
        for positions in &frames {
            let cells: Vec<i32> = positions.iter().map(|&x| host_of(&mesh, x)).collect();
            let p = ParticleView::without_velocities(positions, &radii, &cells).unwrap();
            let direct = {
                let (mut a, mut b) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
                SizeWeighted::interpolate_vectors(&p, &index, &[&u, &g], &mut [&mut a, &mut b])
                    .unwrap();
                (a, b)
            };
            let (mut a, mut b) = (vec![[9.0; 3]; n], vec![[9.0; 3]; n]);
            SizeWeighted::interpolate_vectors_with(
                &mut lists,
                &p,
                &index,
                &[&u, &g],
                &mut [&mut a, &mut b],
            )
            .unwrap();
            assert_eq!(bits(&a), bits(&direct.0));
            assert_eq!(bits(&b), bits(&direct.1));
            // The rank-wise form (partial sums) through its kept candidates.
            let mut kept = vec![[0.0; PARTIAL_WIDTH]; 2 * n];
            stencil
                .partial_sums_vectors(&p, &index, &[&u, &g], &mut kept)
                .unwrap();
            let mut fresh = vec![[0.0; PARTIAL_WIDTH]; 2 * n];
            for (j, field) in [&u, &g].into_iter().enumerate() {
                let mut one = vec![[0.0; PARTIAL_WIDTH]; n];
                SizeWeighted::partial_sums_vector(&p, &index, field, &mut one).unwrap();
                for i in 0..n {
                    fresh[2 * i + j] = one[i];
                }
            }
            let flat = |rows: &[[f64; PARTIAL_WIDTH]]| -> Vec<u64> {
                rows.iter().flatten().map(|v| v.to_bits()).collect()
            };
            assert_eq!(flat(&kept), flat(&fresh));
        }
        assert!(lists.finds() < 12 * n / 2, "{} finds", lists.finds());
        // A NaN in a cell that a sphere reads: the error names the field's cell, as the
        // direct search's does.
        let positions = &frames[0];
        let cells: Vec<i32> = positions.iter().map(|&x| host_of(&mesh, x)).collect();
        let p = ParticleView::without_velocities(positions, &radii, &cells).unwrap();
        let read = (0..n)
            .find(|&i| radii[i] > 0.005 && cells[i] >= 0)
            .map(|i| cells[i] as usize)
            .unwrap();
        let mut bad = g.clone();
        bad[read][1] = f64::NAN;
        let (mut a, mut b) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
        let direct =
            SizeWeighted::interpolate_vectors(&p, &index, &[&u, &bad], &mut [&mut a, &mut b]);
        let kept = SizeWeighted::interpolate_vectors_with(
            &mut lists,
            &p,
            &index,
            &[&u, &bad],
            &mut [&mut a, &mut b],
        );
        assert!(direct.is_err());
        assert_eq!(format!("{kept:?}"), format!("{direct:?}"));
    }

    /// The box cell holding `x`, -1 outside (not on this rank).
    fn host_of(mesh: &BoxMesh, x: [f64; 3]) -> i32 {
        let h = 0.01;
        let ijk = x.map(|v| (v / h).floor());
        if (0..3).all(|a| ijk[a] >= 0.0 && (ijk[a] as usize) < mesh.dims[a]) {
            mesh.cell(ijk[0] as usize, ijk[1] as usize, ijk[2] as usize) as i32
        } else {
            -1
        }
    }

    fn bits(values: &[[f64; 3]]) -> Vec<u64> {
        values.iter().flatten().map(|v| v.to_bits()).collect()
    }
}
