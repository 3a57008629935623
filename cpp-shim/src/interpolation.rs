//! Size-weighted interpolation (paper eq 16-17) behind the bridge: the cell-centre index is built
//! once per mesh; per step the C++ side sums the partial sums over the ranks between the calls.

use crate::{guard, vectors, vectors_mut};
use coupling_core::error::CouplingError;
use coupling_core::interpolation::{
    CellCentreIndex, SizeWeighted, SizeWeightedStencil, PARTIAL_WIDTH,
};
use coupling_core::particles::ParticleView;

pub struct SizeWeightedInterpolation {
    index: CellCentreIndex,
    /// The search of the last positions, reused by the other fields of the same step.
    stencil: SizeWeightedStencil,
}

pub fn new_size_weighted(cell_centres: &[f64]) -> Result<Box<SizeWeightedInterpolation>, String> {
    guard::run(|| {
        let index = CellCentreIndex::new(vectors("cell centres", cell_centres)?)?;
        Ok::<_, CouplingError>(Box::new(SizeWeightedInterpolation {
            index,
            stencil: SizeWeightedStencil::new(),
        }))
    })
}

pub fn size_weighted_partial_width() -> usize {
    PARTIAL_WIDTH
}

fn partial_rows(flat: &[f64]) -> Result<&[[f64; PARTIAL_WIDTH]], CouplingError> {
    let (rows, rest) = flat.as_chunks::<PARTIAL_WIDTH>();
    if rest.is_empty() {
        Ok(rows)
    } else {
        Err(CouplingError::LengthMismatch {
            what: "partial",
            expected: PARTIAL_WIDTH * (rows.len() + 1),
            found: flat.len(),
        })
    }
}

impl SizeWeightedInterpolation {
    pub fn partial_sums(
        &mut self,
        positions: &[f64],
        radii: &[f64],
        cells: &[i32],
        field: &[f64],
        partial: &mut [f64],
    ) -> Result<(), String> {
        guard::run(|| {
            let positions = vectors("positions", positions)?;
            // Every slot with a radius counts here, whatever its host rank.
            let particles = ParticleView::without_velocities(positions, radii, cells)?;
            let len = partial.len();
            let (rows, rest) = partial.as_chunks_mut::<PARTIAL_WIDTH>();
            if !rest.is_empty() {
                return Err(CouplingError::LengthMismatch {
                    what: "partial",
                    expected: PARTIAL_WIDTH * positions.len(),
                    found: len,
                });
            }
            self.stencil.partial_sums_vector(
                &particles,
                &self.index,
                vectors("field", field)?,
                rows,
            )
        })
    }

    pub fn finish(
        &self,
        positions: &[f64],
        radii: &[f64],
        cells: &[i32],
        field: &[f64],
        partial: &[f64],
        out: &mut [f64],
    ) -> Result<(), String> {
        guard::run(|| {
            let positions = vectors("positions", positions)?;
            let particles = ParticleView::without_velocities(positions, radii, cells)?;
            SizeWeighted::finish_vector(
                &particles,
                &self.index,
                vectors("field", field)?,
                partial_rows(partial)?,
                vectors_mut("out", out)?,
            )
        })
    }
}
