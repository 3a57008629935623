//! Structure-of-arrays view of the DEM particles handed over by LIGGGHTS.

use std::f64::consts::PI;

use crate::error::{check_finite, check_finite3, check_len, CouplingError, Result};

/// Borrowed, validated particle data, one entry per particle in every slice.
///
/// The caller passes the particles ordered by LIGGGHTS tag, so a particle keeps its index from one
/// coupling step to the next (models with per-particle state rely on this).
///
/// Build it with [`ParticleView::new`], which checks lengths, finiteness, `radius > 0` and
/// `cell >= -1`. The fields are public for reading; a view assembled field-by-field skips those
/// checks, and the compute functions then only re-check lengths and host cells.
#[derive(Debug, Clone, Copy)]
pub struct ParticleView<'a> {
    /// Particle centres, m.
    pub positions: &'a [[f64; 3]],
    /// Particle translational velocities, m/s.
    pub velocities: &'a [[f64; 3]],
    /// Particle radii, m (> 0).
    pub radii: &'a [f64],
    /// Host cell on this MPI rank, `-1` if the particle is not on this rank.
    pub cells: &'a [i32],
}

impl<'a> ParticleView<'a> {
    /// Validates and wraps the particle slices.
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`] if the slices differ in length (reference: `positions`),
    /// [`CouplingError::NonFinite`] for NaN/Inf, [`CouplingError::InvalidValue`] for a radius
    /// `< 0` (or `0` on a located slot), [`CouplingError::InvalidCell`] for a host cell `< -1`.
    pub fn new(
        positions: &'a [[f64; 3]],
        velocities: &'a [[f64; 3]],
        radii: &'a [f64],
        cells: &'a [i32],
    ) -> Result<Self> {
        check_len("velocities", positions.len(), velocities.len())?;
        check_finite3("velocities", velocities)?;
        let mut view = Self::without_velocities(positions, radii, cells)?;
        view.velocities = velocities;
        Ok(view)
    }

    /// A view for the models that read no velocity (voidage, interpolation, diagnostics of the
    /// positions): the same checks as [`ParticleView::new`] but one pass fewer, with `velocities`
    /// set to the positions, which such a model must not read.
    ///
    /// # Errors
    /// As [`ParticleView::new`], for positions, radii and cells.
    pub fn without_velocities(
        positions: &'a [[f64; 3]],
        radii: &'a [f64],
        cells: &'a [i32],
    ) -> Result<Self> {
        let n = positions.len();
        check_len("radii", n, radii.len())?;
        check_len("cells", n, cells.len())?;
        check_finite3("positions", positions)?;
        check_finite("radii", radii)?;
        // LIGGGHTS hands over arrays indexed by tag: a slot of a deleted or not yet inserted
        // particle has radius 0 and must not be located on any rank.
        if let Some(index) = radii
            .iter()
            .zip(cells)
            .position(|(&r, &c)| r < 0.0 || (r == 0.0 && c != -1))
        {
            return Err(CouplingError::InvalidValue {
                what: "radii",
                index,
                value: radii[index],
                valid: "(0, inf) m, or 0 for an empty slot with cell -1",
            });
        }
        if let Some(index) = cells.iter().position(|&c| c < -1) {
            return Err(CouplingError::InvalidCell {
                index,
                cell: i64::from(cells[index]),
            });
        }
        Ok(Self {
            positions,
            velocities: positions,
            radii,
            cells,
        })
    }

    /// Number of particles.
    #[must_use]
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// `true` if there are no particles.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Volume of particle `i`, V_p = 4/3 pi r^3, m^3.
    ///
    /// # Panics
    /// If `i >= self.len()` (like slice indexing).
    #[must_use]
    pub fn volume(&self, i: usize) -> f64 {
        sphere_volume(self.radii[i])
    }

    /// Diameter of particle `i`, d = 2 r, m.
    ///
    /// # Panics
    /// If `i >= self.len()` (like slice indexing).
    #[must_use]
    pub fn diameter(&self, i: usize) -> f64 {
        2.0 * self.radii[i]
    }

    /// Checks that all slices have the same length (cheap; used by the compute functions).
    pub(crate) fn check_lengths(&self) -> Result<()> {
        let n = self.positions.len();
        check_len("velocities", n, self.velocities.len())?;
        check_len("radii", n, self.radii.len())?;
        check_len("cells", n, self.cells.len())
    }

    /// Host cell of particle `i` as an index into a mesh of `n_cells` cells, `None` if the
    /// particle is not on this rank.
    ///
    /// # Errors
    /// [`CouplingError::InvalidCell`] if the cell is `< -1` or `>= n_cells`.
    pub(crate) fn host_cell(&self, i: usize, n_cells: usize) -> Result<Option<usize>> {
        host_cell(self.cells, i, n_cells)
    }
}

/// Volume of a sphere of radius `r` (m), m^3.
#[must_use]
pub fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * PI * r * r * r
}

/// Host cell `cells[i]` checked against `n_cells`: `Ok(None)` for `-1`.
pub(crate) fn host_cell(cells: &[i32], i: usize, n_cells: usize) -> Result<Option<usize>> {
    let cell = cells[i];
    if cell == -1 {
        return Ok(None);
    }
    match usize::try_from(cell) {
        Ok(c) if c < n_cells => Ok(Some(c)),
        _ => Err(CouplingError::InvalidCell {
            index: i,
            cell: i64::from(cell),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn volume_and_diameter() {
        let p = [[0.0; 3]];
        let r = [0.5e-3];
        let view = ParticleView::new(&p, &p, &r, &[0]).unwrap();
        assert_eq!(view.len(), 1);
        assert!(!view.is_empty());
        // 4/3 pi (0.5e-3)^3 = 5.235987755982989e-10 m^3
        assert!((view.volume(0) - 5.235_987_755_982_989e-10).abs() < 1e-24);
        assert_eq!(view.diameter(0), 1e-3);
    }

    #[test]
    fn rejects_bad_input() {
        let p = [[0.0; 3]; 2];
        let bad = [[0.0, f64::NAN, 0.0], [0.0; 3]];
        assert!(matches!(
            ParticleView::new(&p, &p[..1], &[1.0, 1.0], &[0, 0]),
            Err(CouplingError::LengthMismatch {
                what: "velocities",
                expected: 2,
                found: 1
            })
        ));
        assert_eq!(
            ParticleView::new(&bad, &p, &[1.0, 1.0], &[0, 0]).unwrap_err(),
            CouplingError::NonFinite {
                what: "positions",
                index: 0
            }
        );
        assert!(matches!(
            ParticleView::new(&p, &p, &[1.0, 0.0], &[0, 0]),
            Err(CouplingError::InvalidValue {
                what: "radii",
                index: 1,
                ..
            })
        ));
        assert_eq!(
            ParticleView::new(&p, &p, &[1.0, 1.0], &[0, -2]).unwrap_err(),
            CouplingError::InvalidCell { index: 1, cell: -2 }
        );
    }

    #[test]
    fn host_cell_range() {
        let cells = [-1, 0, 3];
        assert_eq!(host_cell(&cells, 0, 3), Ok(None));
        assert_eq!(host_cell(&cells, 1, 3), Ok(Some(0)));
        assert_eq!(
            host_cell(&cells, 2, 3),
            Err(CouplingError::InvalidCell { index: 2, cell: 3 })
        );
    }
}
