//! Pieces shared by the voidage models: PCM accumulation and bounding by `alphaMin`.

use crate::error::{check_len, first_non_finite, CouplingError, Result};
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
    // Cells without a particle hold +0, and +0 / V_c is +0 (the volumes are positive): blocks
    // of such cells (most of a sparse scene) are passed after one branch-free test instead of
    // being divided.
    const BLOCK: usize = 64;
    for (cells, volumes) in solid.chunks_mut(BLOCK).zip(cell_volumes.chunks(BLOCK)) {
        if cells.iter().fold(false, |any, &s| any | (s != 0.0)) {
            for (s, v) in cells.iter_mut().zip(volumes) {
                *s /= v;
            }
        }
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
    let Some(max_solid) = largest_if_finite(field) else {
        return Err(CouplingError::NonFinite {
            what: SOLID_FRACTION,
            index: first_non_finite(field).unwrap_or(0),
        });
    };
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

/// The largest value, at least +0 (a zero result is +0 whatever the signs of the zeros met), if
/// every value is finite; `None` if one is NaN or infinite. One pass: the finiteness flag is
/// AND-ed in the max's lanes, so the field is read once for both.
fn largest_if_finite(values: &[f64]) -> Option<f64> {
    let mut lanes = [0.0; FOLD_LANES];
    let mut finite = true;
    let mut chunks = values.chunks_exact(FOLD_LANES);
    for chunk in &mut chunks {
        for (lane, &x) in lanes.iter_mut().zip(chunk) {
            // NaN fails the comparison; the max of a field that fails is not used.
            finite &= x.abs() <= f64::MAX;
            *lane = larger(*lane, x);
        }
    }
    for &x in chunks.remainder() {
        finite &= x.abs() <= f64::MAX;
    }
    if !finite {
        return None;
    }
    let rest = chunks.remainder().iter().fold(0.0, |m, &x| larger(m, x));
    let max = lanes.iter().fold(rest, |m, &x| larger(m, x));
    Some(if max == 0.0 { 0.0 } else { max })
}

/// The last stage every voidage model shares: bounds `field` (the cell solid fraction on entry,
/// the fluid fraction alpha_f in `[alpha_min, 1]` on exit, see [`bound_in_place`]), gives each
/// particle its host cell's alpha_f (1 off this rank) and reports the call, with the located
/// volume (m^3) and count of the deposit.
///
/// # Errors
/// As [`bound_in_place`] and [`particle_fluid_fractions`].
pub(crate) fn bound_and_report(
    particles: &ParticleView,
    cell_volumes: &[f64],
    alpha_min: f64,
    (particle_volume, located): (f64, usize),
    field: &mut [f64],
    particle_fluid_fraction: &mut [f64],
) -> Result<VoidageReport> {
    let (clipped_volume, clipped_cells, max_solid_fraction) =
        bound_in_place(field, cell_volumes, alpha_min)?;
    particle_fluid_fractions(particles, field, particle_fluid_fraction)?;
    Ok(VoidageReport {
        particle_volume,
        clipped_volume,
        clipped_cells,
        max_solid_fraction,
        located,
    })
}

/// The larger of two values without NaN: one `maxpd`, where `f64::max` adds a NaN test and a
/// blend to each lane's chain of dependent operations.
#[inline]
pub(crate) fn larger(m: f64, x: f64) -> f64 {
    if x > m {
        x
    } else {
        m
    }
}

/// The smaller of two values without NaN (see [`larger`]).
#[inline]
pub(crate) fn smaller(m: f64, x: f64) -> f64 {
    if x < m {
        x
    } else {
        m
    }
}

/// Independent running results of [`fold_in_lanes`]: four AVX2 registers, enough to cover the
/// latency of a maximum or minimum (a single register's chain made the bounding's max pass
/// cost about 2 cycles per cell).
const FOLD_LANES: usize = 16;

/// `values` folded by `op` from `start` in [`FOLD_LANES`] independent lanes, then the lanes and
/// the remainder folded together: for an operation exact in any order (a minimum or maximum of
/// values without NaN) the result of a sequential scan, up to the sign of a zero result.
pub(crate) fn fold_in_lanes(values: &[f64], start: f64, op: fn(f64, f64) -> f64) -> f64 {
    let mut lanes = [start; FOLD_LANES];
    let mut chunks = values.chunks_exact(FOLD_LANES);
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

    /// The one-pass maximum with its finiteness flag: a sequential scan's value (at least +0)
    /// over lane edges and remainders, and the first non-finite entry named, wherever it lies
    /// (in a full group of lanes or in the remainder), with nothing written.
    #[test]
    fn one_pass_maximum_matches_a_sequential_scan_and_names_the_first_non_finite_entry() {
        use crate::test_util::SplitMix64;
        let mut rng = SplitMix64::new(11);
        for n in [0_usize, 1, 15, 16, 17, 31, 33, 100, 1027] {
            let field: Vec<f64> = (0..n).map(|_| rng.range(-0.2, 0.9)).collect();
            let sequential = field.iter().fold(0.0_f64, |m, &x| m.max(x));
            assert_eq!(largest_if_finite(&field), Some(sequential), "{n} cells");
            for at in [0, n / 2, n.saturating_sub(1)]
                .into_iter()
                .filter(|&at| at < n)
            {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut field = field.clone();
                    field[at] = bad;
                    if at + 2 < n {
                        field[at + 2] = f64::NAN; // a later bad entry is not the one named
                    }
                    let before = field.clone();
                    assert_eq!(largest_if_finite(&field), None);
                    let volumes = vec![1.0; n];
                    match bound_in_place(&mut field, &volumes, 0.3) {
                        Err(CouplingError::NonFinite { what, index }) => {
                            assert_eq!((what, index), (SOLID_FRACTION, at), "{n} cells, {bad}");
                        }
                        other => panic!("{n} cells, {bad} at {at}: {other:?}"),
                    }
                    let same = field
                        .iter()
                        .zip(&before)
                        .all(|(a, b)| a.to_bits() == b.to_bits());
                    assert!(same, "nothing is written before the check");
                }
            }
        }
        // Only signed zeros and negative round-off: the largest is +0.
        let zeros = [-0.0, 0.0, -1e-300, -0.0];
        assert_eq!(
            largest_if_finite(&zeros).map(f64::to_bits),
            Some(0.0_f64.to_bits())
        );
    }

    /// The PCM division done only in blocks holding a particle gives the bits of dividing every
    /// cell: sparse and dense scenes, blocks of 64 cells with and without particles, a partial
    /// last block.
    #[test]
    fn blocked_pcm_division_gives_the_plain_divisions_bits() {
        use crate::test_util::SplitMix64;
        let mut rng = SplitMix64::new(3);
        for (n_cells, n_particles) in [(1, 1), (63, 2), (65, 1), (1000, 5), (4099, 40), (300, 900)]
        {
            let volumes: Vec<f64> = (0..n_cells).map(|_| rng.range(1e-9, 3e-9)).collect();
            let positions = vec![[0.0; 3]; n_particles];
            let radii: Vec<f64> = (0..n_particles).map(|_| rng.range(1e-4, 6e-4)).collect();
            let cells: Vec<i32> = (0..n_particles)
                .map(|i| {
                    if i % 9 == 8 {
                        -1
                    } else {
                        (rng.next_u64() % n_cells as u64) as i32
                    }
                })
                .collect();
            let view = ParticleView::new(&positions, &positions, &radii, &cells).unwrap();
            let mut plain = vec![0.0; n_cells];
            for i in 0..n_particles {
                if cells[i] >= 0 {
                    plain[cells[i] as usize] += view.volume(i);
                }
            }
            for (s, v) in plain.iter_mut().zip(&volumes) {
                *s /= v;
            }
            let mut blocked = vec![f64::NAN; n_cells];
            pcm_solid_fraction(&view, &volumes, &mut blocked).unwrap();
            let same = blocked
                .iter()
                .zip(&plain)
                .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "{n_cells} cells, {n_particles} particles");
            let empty_blocks = blocked.chunks(64).filter(|b| b.iter().all(|&s| s == 0.0));
            assert!(n_cells < 1000 || empty_blocks.count() > 0);
        }
    }
}
