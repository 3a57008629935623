//! Size-weighted interpolation (paper eq 16-17) behind the bridge: the cell-centre index is built
//! once per mesh; per step the C++ side sums the partial sums over the ranks between the calls.

use crate::{guard, vectors, vectors_mut};
use coupling_core::error::CouplingError;
use coupling_core::interpolation::{
    CandidateLists, CellCentreIndex, SizeWeighted, SizeWeightedStencil, PARTIAL_WIDTH,
};
use coupling_core::particles::ParticleView;

pub struct SizeWeightedInterpolation {
    index: CellCentreIndex,
    /// The search of the last positions, reused by the other fields of the same step.
    stencil: SizeWeightedStencil,
    /// Each particle's candidate centres, kept between the steps of a serial run.
    candidates: CandidateLists,
}

pub fn new_size_weighted(cell_centres: &[f64]) -> Result<Box<SizeWeightedInterpolation>, String> {
    guard::run(|| {
        let index = CellCentreIndex::new(vectors("cell centres", cell_centres)?)?;
        Ok::<_, CouplingError>(Box::new(SizeWeightedInterpolation {
            index,
            stencil: SizeWeightedStencil::new(),
            candidates: CandidateLists::new(),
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

/// Up to three vector fields of a step; the first `k` of them are given.
type GivenFields<'a> = [&'a [[f64; 3]]; 3];

/// The non-empty ones of up to three flat vector fields, in order, and their number (the
/// bridge passes an empty slice for a field the step does not interpolate). No allocation:
/// this runs every coupling step.
fn given_fields<'a>(
    fields: [(&'static str, &'a [f64]); 3],
) -> Result<(GivenFields<'a>, usize), CouplingError> {
    let mut given: [&[[f64; 3]]; 3] = [&[]; 3];
    let mut k = 0;
    for (what, field) in fields {
        if !field.is_empty() {
            given[k] = vectors(what, field)?;
            k += 1;
        }
    }
    Ok((given, k))
}

impl SizeWeightedInterpolation {
    /// The partial sums of the step's fields (`first`, then `second` and `third` where not
    /// empty) into `partial`, slot-major: one search and one validation of the particles for
    /// all of them, and one reduction on the C++ side.
    #[allow(clippy::too_many_arguments)]
    pub fn partial_sums(
        &mut self,
        positions: &[f64],
        radii: &[f64],
        cells: &[i32],
        first: &[f64],
        second: &[f64],
        third: &[f64],
        partial: &mut [f64],
    ) -> Result<(), String> {
        guard::run(|| {
            let positions = vectors("positions", positions)?;
            // Every slot with a radius counts here, whatever its host rank.
            let particles = ParticleView::without_velocities(positions, radii, cells)?;
            let (fields, k) =
                given_fields([("first", first), ("second", second), ("third", third)])?;
            let fields = &fields[..k];
            let len = partial.len();
            let (rows, rest) = partial.as_chunks_mut::<PARTIAL_WIDTH>();
            if !rest.is_empty() {
                return Err(CouplingError::LengthMismatch {
                    what: "partial",
                    expected: PARTIAL_WIDTH * positions.len() * fields.len(),
                    found: len,
                });
            }
            self.stencil
                .partial_sums_vectors(&particles, &self.index, fields, rows)
        })
    }

    /// The values of the step's fields at the slots hosted here from the summed partial sums
    /// (zero elsewhere), each into its own output (`first_out` ... `third_out`, empty where
    /// the field is).
    #[allow(clippy::too_many_arguments)]
    pub fn finish(
        &self,
        positions: &[f64],
        radii: &[f64],
        cells: &[i32],
        first: &[f64],
        second: &[f64],
        third: &[f64],
        partial: &[f64],
        first_out: &mut [f64],
        second_out: &mut [f64],
        third_out: &mut [f64],
    ) -> Result<(), String> {
        values_of_step(
            (positions, radii, cells),
            [first, second, third],
            [first_out, second_out, third_out],
            |particles, fields, outs| {
                SizeWeighted::finish_vectors(
                    particles,
                    &self.index,
                    fields,
                    partial_rows(partial)?,
                    outs,
                )
            },
        )
    }

    /// The values of the step's fields at every slot with a host cell, in one pass without
    /// partial sums: for a rank that holds the whole mesh (a serial run), where
    /// [`Self::partial_sums`] and [`Self::finish`] would give the same values to the bit.
    /// Each particle's candidate centres are kept between calls (the same values to the bit).
    #[allow(clippy::too_many_arguments)]
    pub fn interpolate(
        &mut self,
        positions: &[f64],
        radii: &[f64],
        cells: &[i32],
        first: &[f64],
        second: &[f64],
        third: &[f64],
        first_out: &mut [f64],
        second_out: &mut [f64],
        third_out: &mut [f64],
    ) -> Result<(), String> {
        values_of_step(
            (positions, radii, cells),
            [first, second, third],
            [first_out, second_out, third_out],
            |particles, fields, outs| {
                SizeWeighted::interpolate_vectors_with(
                    &mut self.candidates,
                    particles,
                    &self.index,
                    fields,
                    outs,
                )
            },
        )
    }
}

/// The particle slots, the given fields and their outputs of a step's interpolation, checked
/// and viewed for `compute`, whose error becomes the bridge's.
fn values_of_step(
    (positions, radii, cells): (&[f64], &[f64], &[i32]),
    fields: [&[f64]; 3],
    outs: [&mut [f64]; 3],
    compute: impl FnOnce(
        &ParticleView,
        &[&[[f64; 3]]],
        &mut [&mut [[f64; 3]]],
    ) -> Result<(), CouplingError>,
) -> Result<(), String> {
    guard::run(|| {
        let positions = vectors("positions", positions)?;
        let particles = ParticleView::without_velocities(positions, radii, cells)?;
        let [first, second, third] = fields;
        let (given, k) = given_fields([("first", first), ("second", second), ("third", third)])?;
        let (mut outs, n_outs) = given_outs(fields, outs)?;
        compute(&particles, &given[..k], &mut outs[..n_outs])
    })
}

/// Up to three vector outputs of a step; the first `k` of them are given.
type GivenOuts<'a> = [&'a mut [[f64; 3]]; 3];

/// The outputs of the given fields (those with a non-empty slice), in order, and their number.
fn given_outs<'a>(
    fields: [&[f64]; 3],
    outs: [&'a mut [f64]; 3],
) -> Result<(GivenOuts<'a>, usize), CouplingError> {
    let mut given: GivenOuts<'a> = [&mut [], &mut [], &mut []];
    let mut k = 0;
    for ((what, field), out) in ["first_out", "second_out", "third_out"]
        .into_iter()
        .zip(fields)
        .zip(outs)
    {
        if !field.is_empty() {
            given[k] = vectors_mut(what, out)?;
            k += 1;
        }
    }
    Ok((given, k))
}
