//! Pieces shared by the voidage models: PCM accumulation and bounding by `alphaMin`.

#[cfg(doc)]
use crate::error::CouplingError;
use crate::error::{check_finite, check_len, Result};
use crate::particles::ParticleView;

/// What a voidage model did on this rank in one call.
///
/// Volume bookkeeping is exact: `sum_c (1 - alpha_f,c) V_c + clipped_volume == particle_volume`
/// (to round-off), so no solid volume is lost silently.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VoidageReport {
    /// Total volume of the particles located on this rank (`cell != -1`), m^3.
    pub particle_volume: f64,
    /// Solid volume removed by bounding alpha_f to `[alphaMin, 1]`, m^3: solid that did not fit
    /// under `alphaMin`, minus round-off-sized undershoots below zero solid fraction.
    pub clipped_volume: f64,
    /// Number of cells whose fluid fraction was raised to `alphaMin`.
    pub clipped_cells: usize,
    /// Largest cell solid fraction 1 - alpha_f before bounding (may exceed 1 with PCM).
    pub max_solid_fraction: f64,
    /// Number of particles located on this rank.
    pub located: usize,
}

/// Writes the PCM solid fraction of every cell (sum of V_p of the particles hosted / V_c) into
/// `solid` and returns `(located particle volume m^3, located count)`.
///
/// All host cells are checked before anything is written.
pub(crate) fn pcm_solid_fraction(
    particles: &ParticleView,
    cell_volumes: &[f64],
    solid: &mut [f64],
) -> Result<(f64, usize)> {
    particles.check_lengths()?;
    let n_cells = cell_volumes.len();
    check_len("fluid_fraction", n_cells, solid.len())?;
    for i in 0..particles.len() {
        particles.host_cell(i, n_cells)?;
    }
    solid.fill(0.0);
    let mut volume = 0.0;
    let mut located = 0;
    for i in 0..particles.len() {
        if let Ok(Some(c)) = particles.host_cell(i, n_cells) {
            let vp = particles.volume(i);
            solid[c] += vp;
            volume += vp;
            located += 1;
        }
    }
    for (s, v) in solid.iter_mut().zip(cell_volumes) {
        *s /= v;
    }
    Ok((volume, located))
}

/// Bounded fluid fraction of one cell, the solid volume removed (m^3) and whether the cell was
/// raised to `alpha_min`.
fn bound_one(solid: f64, cell_volume: f64, alpha_min: f64) -> (f64, f64, bool) {
    let alpha = 1.0 - solid;
    if alpha < alpha_min {
        (alpha_min, (solid - (1.0 - alpha_min)) * cell_volume, true)
    } else if solid < 0.0 {
        // Round-off undershoot of a diffused field: alpha_f = 1, bookkeeping stays exact.
        (1.0, solid * cell_volume, false)
    } else {
        (alpha, 0.0, false)
    }
}

/// Name of the solid fraction field in the [`CouplingError::NonFinite`] errors.
pub(crate) const SOLID_FRACTION: &str = "cell solid fraction";

/// Bounds in place: `field` holds solid fractions 1 - alpha_f on entry and fluid fractions
/// bounded to `[alpha_min, 1]` on exit. Returns `(clipped volume m^3, clipped cells, max solid
/// fraction before bounding)`.
///
/// # Errors
/// [`CouplingError::NonFinite`] ([`SOLID_FRACTION`]) if a solid fraction is NaN or infinite (an
/// overflow upstream); `field` is then unchanged.
pub(crate) fn bound_in_place(
    field: &mut [f64],
    cell_volumes: &[f64],
    alpha_min: f64,
) -> Result<(f64, usize, f64)> {
    check_finite(SOLID_FRACTION, field)?;
    let max_solid = largest(field);
    let mut clipped_volume = 0.0;
    let mut clipped_cells = 0;
    // The clipped volumes are summed in cell order, but only the non-zero ones: the sum starts
    // at +0 and a sum of non-zero terms is never -0, so x + 0 == x and the bits are those of
    // the plain sum. Each block bounds its cells without a chain of additions (vectorised),
    // then adds the few non-zero terms it found, in order; most blocks have none.
    const BLOCK: usize = 64;
    for (cells, volumes) in field.chunks_mut(BLOCK).zip(cell_volumes.chunks(BLOCK)) {
        let mut clipped = [0.0; BLOCK];
        let mut non_zero = 0u64;
        for (i, ((x, &v), c)) in cells.iter_mut().zip(volumes).zip(&mut clipped).enumerate() {
            let (a, volume, raised) = bound_one(*x, v, alpha_min);
            *x = a;
            *c = volume;
            non_zero |= u64::from(volume != 0.0) << i;
            clipped_cells += usize::from(raised);
        }
        while non_zero != 0 {
            clipped_volume += clipped[non_zero.trailing_zeros() as usize];
            non_zero &= non_zero - 1;
        }
    }
    Ok((clipped_volume, clipped_cells, max_solid))
}

/// The largest value, at least +0; a zero result is +0 whatever the signs of the zeros met.
fn largest(values: &[f64]) -> f64 {
    let max = fold_in_four_lanes(values, 0.0, f64::max);
    if max == 0.0 {
        0.0
    } else {
        max
    }
}

/// `values` folded by `op` from `start` in four independent lanes, then the lanes and the
/// remainder folded together: for an operation exact in any order (a minimum, a maximum) the
/// result of a sequential scan, without one chain of dependent operations.
pub(crate) fn fold_in_four_lanes(values: &[f64], start: f64, op: fn(f64, f64) -> f64) -> f64 {
    let mut lanes = [start; 4];
    let mut chunks = values.chunks_exact(4);
    for chunk in &mut chunks {
        for (lane, &x) in lanes.iter_mut().zip(chunk) {
            *lane = op(*lane, x);
        }
    }
    let rest = chunks.remainder().iter().fold(start, |m, &x| op(m, x));
    lanes.iter().fold(rest, |m, &x| op(m, x))
}

/// Fluid fraction of each particle's host cell, 1 for particles not on this rank.
pub(crate) fn particle_fluid_fractions(
    particles: &ParticleView,
    fluid_fraction: &[f64],
    out: &mut [f64],
) -> Result<()> {
    check_len("particle_fluid_fraction", particles.len(), out.len())?;
    for (i, o) in out.iter_mut().enumerate() {
        *o = match particles.host_cell(i, fluid_fraction.len())? {
            Some(c) => fluid_fraction[c],
            None => 1.0,
        };
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounding_bookkeeping_is_exact_including_round_off_undershoot() {
        let volumes = [2.0, 1.0, 1.0, 1.0];
        let mut field = [-1e-18, 0.5, 0.9, 0.0];
        let (clipped, cells, max_solid) = bound_in_place(&mut field, &volumes, 0.3).unwrap();
        assert_eq!(field, [1.0, 0.5, 0.3, 1.0]);
        assert_eq!(cells, 1);
        assert_eq!(max_solid, 0.9);
        // 0.2 m^3 over alphaMin in cell 2, -2e-18 m^3 of undershoot in cell 0.
        assert!((clipped - (0.2 - 2e-18)).abs() < 1e-16);
    }

    /// The blocked sum of the clipped volumes has the bits of the plain sum in cell order, over
    /// block edges, a partial last block, blocks with and without non-zero terms (clipping and
    /// round-off undershoots); an empty or all-zero field reports +0 as its largest solid
    /// fraction.
    #[test]
    fn blocked_bounding_gives_the_plain_sums_bits() {
        use crate::test_util::SplitMix64;
        let mut rng = SplitMix64::new(5);
        for n in [1, 63, 64, 65, 200, 1000, 4099] {
            let volumes: Vec<f64> = (0..n).map(|_| rng.range(0.5, 3.0)).collect();
            let field: Vec<f64> = (0..n)
                .map(|c| match c % 7 {
                    0 if c % 130 < 64 => rng.range(0.75, 4.0), // clips (alphaMin 0.3)
                    1 if c % 300 < 100 => -rng.range(0.0, 1e-15), // round-off undershoot
                    _ => rng.range(0.0, 0.69),
                })
                .collect();
            let (mut plain_volume, mut plain_cells, mut plain_max) = (0.0, 0, 0.0_f64);
            let mut plain_field = field.clone();
            for (x, &v) in plain_field.iter_mut().zip(&volumes) {
                let (a, clipped, raised) = bound_one(*x, v, 0.3);
                plain_max = plain_max.max(*x);
                plain_volume += clipped;
                plain_cells += usize::from(raised);
                *x = a;
            }
            let mut blocked = field.clone();
            let (volume, cells, max) = bound_in_place(&mut blocked, &volumes, 0.3).unwrap();
            assert_eq!(volume.to_bits(), plain_volume.to_bits(), "{n} cells");
            assert_eq!((cells, max.to_bits()), (plain_cells, plain_max.to_bits()));
            assert_eq!(blocked, plain_field);
            assert!(plain_volume != 0.0 && plain_cells > 0);
            // Some block of 64 cells holds no non-zero term (when there are two or more).
            let quiet = field
                .chunks(64)
                .any(|b| b.iter().all(|&x| (0.0..=0.7).contains(&x)));
            assert!(n < 200 || quiet);
        }
        for field in [vec![], vec![0.0, -0.0, -1e-18]] {
            let mut f = field.clone();
            let (_, _, max) = bound_in_place(&mut f, &vec![1.0; field.len()], 0.3).unwrap();
            assert_eq!(max.to_bits(), 0.0_f64.to_bits());
        }
    }

    #[test]
    fn bounding_rejects_a_non_finite_solid_fraction() {
        for bad in [f64::NAN, f64::INFINITY] {
            let mut field = [0.5, bad];
            assert!(bound_in_place(&mut field, &[1.0, 1.0], 0.3).is_err());
            assert_eq!(field[0], 0.5);
        }
    }
}
