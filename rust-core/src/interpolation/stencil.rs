//! The cells and inverse-distance weights of [`SizeWeighted`](super::SizeWeighted) for every
//! particle, kept while the particles have not moved.
//!
//! A coupling step interpolates several fields at the same particle positions (u, grad p,
//! Du/Dt); the search over the cell-centre index is the costly part of eq 16-17, so it is done
//! once per set of positions and radii, and every field is then a gather over the stored
//! entries. The entries are visited in the order of the direct search, so the sums are
//! bitwise those of [`SizeWeighted::partial_sums_vector`](super::SizeWeighted::partial_sums_vector).
//! When the positions have changed, each particle's candidates are those kept in its
//! [`CandidateLists`] while it stays within their skin.

use super::candidates::CandidateLists;
use super::size_weighted::{
    add_to_partial, CellCentreIndex, HostEntry, EXACT_HIT_FRACTION, PARTIAL_WIDTH,
};
use crate::error::{check_finite3, check_len, Result};
use crate::particles::ParticleView;

/// Weight stored for a centre on the particle centre (taken alone, eq 17's guard).
const EXACT: f64 = -1.0;

/// The search results of the last positions and radii; buffers are reused (no allocation
/// once they have grown to the particle count and stencil size of a run).
#[derive(Debug, Clone, Default)]
pub struct SizeWeightedStencil {
    positions: Vec<[f64; 3]>,
    radii: Vec<f64>,
    offsets: Vec<usize>,
    entries: Vec<(u32, f64)>,
    /// The host-cell entries of the particles, gathered before the searches.
    hosts: Vec<Option<HostEntry>>,
    /// Each particle's candidate centres, kept between position sets.
    candidates: CandidateLists,
    searches: usize,
}

impl SizeWeightedStencil {
    /// An empty stencil (the first [`SizeWeightedStencil::partial_sums_vector`] searches).
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// How many times the stencil was built (for tests and profiles).
    #[must_use]
    pub fn searches(&self) -> usize {
        self.searches
    }

    fn is_current(&self, particles: &ParticleView) -> bool {
        self.offsets.len() == particles.len() + 1
            && self.radii.len() == particles.len()
            && self
                .radii
                .iter()
                .zip(particles.radii)
                .all(|(a, b)| a.to_bits() == b.to_bits())
            && self
                .positions
                .iter()
                .zip(particles.positions)
                .all(|(a, b)| (0..3).all(|k| a[k].to_bits() == b[k].to_bits()))
    }

    fn rebuild(&mut self, particles: &ParticleView, index: &CellCentreIndex) {
        self.positions.clear();
        self.positions.extend_from_slice(particles.positions);
        self.radii.clear();
        self.radii.extend_from_slice(particles.radii);
        self.offsets.clear();
        self.entries.clear();
        self.offsets.push(0);
        // Gathered in a loop of its own, so that the cache misses overlap (see `host_entry`).
        self.hosts.clear();
        self.hosts
            .extend(particles.cells.iter().map(|&c| index.host_entry(c)));
        self.candidates.begin(index, particles.len());
        for i in 0..particles.len() {
            let (x, r) = (particles.positions[i], particles.radii[i]);
            if r > 0.0 && index.ball_reaches(x, r) {
                let entries = &mut self.entries;
                let host = || self.hosts[i];
                self.candidates
                    .for_each_inside(index, i, host, x, r, |c, d| {
                        // Cell indices come from the index, whose size fits the u32 cells of a mesh.
                        let weight = if d <= EXACT_HIT_FRACTION * r {
                            EXACT
                        } else {
                            1.0 / d
                        };
                        entries.push((c as u32, weight));
                    });
            }
            self.offsets.push(self.entries.len());
        }
        self.searches += 1;
    }

    /// [`SizeWeighted::partial_sums_vector`](super::SizeWeighted::partial_sums_vector) with the
    /// search reused while positions and radii are bitwise those of the previous call.
    ///
    /// # Errors
    /// As the direct form: [`crate::error::CouplingError::LengthMismatch`],
    /// [`crate::error::CouplingError::NonFinite`] (`field`). Nothing is written then.
    pub fn partial_sums_vector(
        &mut self,
        particles: &ParticleView,
        index: &CellCentreIndex,
        field: &[[f64; 3]],
        partial: &mut [[f64; PARTIAL_WIDTH]],
    ) -> Result<()> {
        self.partial_sums_vectors(particles, index, &[field], partial)
    }

    /// The partial sums of several fields at the same particles in one pass: row `i k + j` of
    /// `partial` (k = `fields.len()`) is particle i's for field j, each bitwise what
    /// [`SizeWeightedStencil::partial_sums_vector`] gives for that field alone. One search,
    /// one pass over the stored entries, and on a decomposed mesh one reduction, for all the
    /// fields of a coupling step.
    ///
    /// # Errors
    /// [`crate::error::CouplingError::LengthMismatch`] (a field, or `partial` not n k rows),
    /// [`crate::error::CouplingError::NonFinite`] (a field). Nothing is written then.
    pub fn partial_sums_vectors(
        &mut self,
        particles: &ParticleView,
        index: &CellCentreIndex,
        fields: &[&[[f64; 3]]],
        partial: &mut [[f64; PARTIAL_WIDTH]],
    ) -> Result<()> {
        particles.check_lengths()?;
        for field in fields {
            check_len("field", index.n_cells(), field.len())?;
            check_finite3("field", field)?;
        }
        let k = fields.len();
        check_len("partial", particles.len() * k, partial.len())?;
        if k == 0 {
            return Ok(());
        }
        if !self.is_current(particles) {
            self.rebuild(particles, index);
        }
        for (i, rows) in partial.chunks_exact_mut(k).enumerate() {
            rows.fill([0.0; PARTIAL_WIDTH]);
            for &(c, w) in &self.entries[self.offsets[i]..self.offsets[i + 1]] {
                for (out, field) in rows.iter_mut().zip(fields) {
                    add_to_partial(out, w == EXACT, w, field[c as usize]);
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interpolation::SizeWeighted;
    use crate::test_util::BoxMesh;
    use crate::CouplingError;

    fn field(mesh: &BoxMesh) -> Vec<[f64; 3]> {
        mesh.centres
            .iter()
            .map(|x| [x[0].sin() + 2.0 * x[1], x[2] * x[2], 1.0 - x[0] * x[1]])
            .collect()
    }

    #[test]
    fn reused_stencil_gives_the_direct_sums_bitwise_and_searches_once_per_position_set() {
        let h = 0.01;
        let mesh = BoxMesh::new(8, 8, 8, h);
        let index = CellCentreIndex::new(&mesh.centres).unwrap();
        let mut positions = vec![
            [0.031, 0.042, 0.027],
            [0.045, 0.045, 0.045], // on a cell centre: the exact-hit branch
            [0.001, 0.079, 0.04],
            [0.5, 0.5, 0.5], // outside the mesh
        ];
        let radii = [0.018, 0.012, 0.004, 0.01];
        let cells = [0, 1, 2, -1];
        let fields = [field(&mesh), mesh.centres.clone()];
        let mut stencil = SizeWeightedStencil::new();
        for round in 0..2 {
            let view = ParticleView::new(&positions, &positions, &radii, &cells).unwrap();
            for f in &fields {
                let mut direct = vec![[0.0; PARTIAL_WIDTH]; 4];
                let mut cached = vec![[7.0; PARTIAL_WIDTH]; 4];
                SizeWeighted::partial_sums_vector(&view, &index, f, &mut direct).unwrap();
                stencil
                    .partial_sums_vector(&view, &index, f, &mut cached)
                    .unwrap();
                for (a, b) in direct.iter().zip(&cached) {
                    assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
                }
                assert!(direct[1][4] > 0.0, "the exact hit is exercised");
            }
            assert_eq!(stencil.searches(), round + 1);
            positions[0][2] += 1e-9; // one particle moves: the next round searches again
        }
    }

    /// A 6 x 5 x 4 box of 1 cm cells and its centre index.
    fn small_mesh() -> (BoxMesh, CellCentreIndex) {
        let mesh = BoxMesh::new(6, 5, 4, 0.01);
        let index = CellCentreIndex::new(&mesh.centres).unwrap();
        (mesh, index)
    }

    #[test]
    fn several_fields_at_once_give_each_field_alone_bitwise() {
        let (mesh, index) = small_mesh();
        let positions = [
            [0.031, 0.022, 0.017],
            [0.025, 0.025, 0.025], // on a cell centre
            [0.001, 0.049, 0.02],
            [0.5, 0.5, 0.5],
        ];
        let radii = [0.014, 0.012, 0.003, 0.01];
        let cells = [0, 1, 2, -1];
        let view = ParticleView::new(&positions, &positions, &radii, &cells).unwrap();
        let fields = [
            field(&mesh),
            mesh.centres.clone(),
            vec![[1.0, -2.0, 0.5]; mesh.centres.len()],
        ];
        let refs: Vec<&[[f64; 3]]> = fields.iter().map(Vec::as_slice).collect();
        let (n, k) = (positions.len(), fields.len());
        let mut together = vec![[9.0; PARTIAL_WIDTH]; n * k];
        let mut stencil = SizeWeightedStencil::new();
        stencil
            .partial_sums_vectors(&view, &index, &refs, &mut together)
            .unwrap();
        let mut outs = vec![vec![[7.0; 3]; n]; k];
        let mut out_refs: Vec<&mut [[f64; 3]]> = outs.iter_mut().map(Vec::as_mut_slice).collect();
        SizeWeighted::finish_vectors(&view, &index, &refs, &together, &mut out_refs).unwrap();
        for (j, f) in fields.iter().enumerate() {
            let mut alone = vec![[0.0; PARTIAL_WIDTH]; n];
            SizeWeighted::partial_sums_vector(&view, &index, f, &mut alone).unwrap();
            let mut out = vec![[0.0; 3]; n];
            SizeWeighted::finish_vector(&view, &index, f, &alone, &mut out).unwrap();
            for i in 0..n {
                let bits = |r: &[f64]| r.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(
                    bits(&together[i * k + j]),
                    bits(&alone[i]),
                    "particle {i} field {j}"
                );
                assert_eq!(bits(&outs[j][i]), bits(&out[i]), "particle {i} field {j}");
            }
        }
        assert_eq!(stencil.searches(), 1);
        assert_eq!(outs[0][3], [0.0; 3], "a particle off this rank gets zero");
        // Mismatched counts are refused.
        assert!(stencil
            .partial_sums_vectors(&view, &index, &refs, &mut together[1..])
            .is_err());
        let mut two: Vec<&mut [[f64; 3]]> =
            outs.iter_mut().take(2).map(Vec::as_mut_slice).collect();
        assert!(SizeWeighted::finish_vectors(&view, &index, &refs, &together, &mut two).is_err());
    }

    /// The serial one-pass form gives the values of the two-step form (partial sums, then
    /// finish) to the bit, for one to four fields (four take two searches), with the exact-hit,
    /// weighted, host-fallback and off-rank branches; and refuses a bad value it reads.
    #[test]
    fn one_pass_gives_the_two_step_values_bitwise() {
        let (mesh, index) = small_mesh();
        let positions = [
            [0.031, 0.022, 0.017],
            [0.025, 0.025, 0.025], // on a cell centre
            [0.012, 0.031, 0.02],  // a small sphere holding no centre: the host value
            [0.5, 0.5, 0.5],       // off this rank
            [0.041, 0.011, 0.033],
        ];
        let radii = [0.014, 0.012, 0.001, 0.01, 0.003];
        let cells = [0, 1, 2, -1, 3];
        let view = ParticleView::new(&positions, &positions, &radii, &cells).unwrap();
        let n = positions.len();
        let fields = [
            field(&mesh),
            mesh.centres.clone(),
            vec![[1.0, -2.0, 0.5]; mesh.centres.len()],
            mesh.centres.iter().map(|x| [x[1], x[2], x[0]]).collect(),
        ];
        let bits = |v: &[[f64; 3]]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
        for k in 1..=fields.len() {
            let refs: Vec<&[[f64; 3]]> = fields[..k].iter().map(Vec::as_slice).collect();
            let mut partial = vec![[0.0; PARTIAL_WIDTH]; n * k];
            SizeWeightedStencil::new()
                .partial_sums_vectors(&view, &index, &refs, &mut partial)
                .unwrap();
            let mut two_step = vec![vec![[7.0; 3]; n]; k];
            let mut outs: Vec<&mut [[f64; 3]]> =
                two_step.iter_mut().map(Vec::as_mut_slice).collect();
            SizeWeighted::finish_vectors(&view, &index, &refs, &partial, &mut outs).unwrap();
            let mut one_pass = vec![vec![[9.0; 3]; n]; k];
            let mut outs: Vec<&mut [[f64; 3]]> =
                one_pass.iter_mut().map(Vec::as_mut_slice).collect();
            SizeWeighted::interpolate_vectors(&view, &index, &refs, &mut outs).unwrap();
            for j in 0..k {
                assert_eq!(
                    bits(&one_pass[j]),
                    bits(&two_step[j]),
                    "{k} fields, field {j}"
                );
            }
            assert_eq!(one_pass[0][2], fields[0][2], "the host value");
            assert_eq!(one_pass[0][3], [0.0; 3], "off this rank");
        }
        // A bad value in a cell that a particle reads (particle 2's host) is refused, naming
        // the field and the cell (the fields are searched only once a result is bad).
        let mut bad = field(&mesh);
        bad[2][1] = f64::INFINITY;
        let mut out = vec![[9.0; 3]; n];
        let refs = [bad.as_slice()];
        assert_eq!(
            SizeWeighted::interpolate_vectors(&view, &index, &refs, &mut [&mut out]),
            Err(CouplingError::NonFinite {
                what: "field",
                index: 2
            })
        );
    }

    #[test]
    fn bad_field_is_refused_before_anything_is_written() {
        let mesh = BoxMesh::new(2, 2, 2, 0.01);
        let index = CellCentreIndex::new(&mesh.centres).unwrap();
        let positions = [[0.01, 0.01, 0.01]];
        let view = ParticleView::new(&positions, &positions, &[0.01], &[0]).unwrap();
        let mut f = field(&mesh);
        f[3][1] = f64::NAN;
        let mut partial = vec![[5.0; PARTIAL_WIDTH]];
        let mut stencil = SizeWeightedStencil::new();
        assert!(stencil
            .partial_sums_vector(&view, &index, &f, &mut partial)
            .is_err());
        assert_eq!(partial, vec![[5.0; PARTIAL_WIDTH]]);
        assert!(stencil
            .partial_sums_vector(&view, &index, &f[1..], &mut partial)
            .is_err());
    }
}
