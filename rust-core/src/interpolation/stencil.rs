//! The cells and inverse-distance weights of [`SizeWeighted`](super::SizeWeighted) for every
//! particle, kept while the particles have not moved.
//!
//! A coupling step interpolates several fields at the same particle positions (u, grad p,
//! Du/Dt); the search over the cell-centre index is the costly part of eq 16-17, so it is done
//! once per set of positions and radii, and every field is then a gather over the stored
//! entries. The entries are visited in the order of the direct search, so the sums are
//! bitwise those of [`SizeWeighted::partial_sums_vector`](super::SizeWeighted::partial_sums_vector).

use super::size_weighted::{
    check_partial_inputs, CellCentreIndex, HostEntry, EXACT_HIT_FRACTION, PARTIAL_WIDTH,
};
use crate::error::Result;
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
        for i in 0..particles.len() {
            let (x, r) = (particles.positions[i], particles.radii[i]);
            if r > 0.0 && index.ball_reaches(x, r) {
                let entries = &mut self.entries;
                index.for_each_inside_from(self.hosts[i], x, r, |c, d| {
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
        check_partial_inputs(particles, index, field, partial.len())?;
        if !self.is_current(particles) {
            self.rebuild(particles, index);
        }
        for (i, out) in partial.iter_mut().enumerate() {
            *out = [0.0; PARTIAL_WIDTH];
            for &(c, w) in &self.entries[self.offsets[i]..self.offsets[i + 1]] {
                let u = field[c as usize];
                if w == EXACT {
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
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interpolation::SizeWeighted;
    use crate::test_util::BoxMesh;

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
