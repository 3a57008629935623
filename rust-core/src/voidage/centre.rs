//! `centre`: the particle-centroid method (PCM).

use super::bounding::{bound_and_report, pcm_solid_fraction};
use super::VoidageReport;
use crate::error::{check_len, check_open, Result};
use crate::mesh::MeshView;
use crate::particles::ParticleView;

/// Particle-centroid voidage (CFDEMcoupling name `centre`).
///
/// Each located particle puts its whole volume V_p = 4/3 pi r^3 into its host cell:
///
/// alpha_f,c = max(alpha_min, 1 - sum_{p in c} V_p / V_c)
///
/// with V_c the cell volume (m^3). Valid while d / dx < ~0.2; for one sphere in a cubic cell
/// alpha_f = 1 - 0.5236 (d/dx)^3, which is negative above d/dx = 1.24 (see
/// [`DiffusionVoidage`](super::DiffusionVoidage) for coarse particles). The solid volume that does
/// not fit under `alphaMin` is reported in [`VoidageReport::clipped_volume`].
///
/// | Property | Description | Type | Required | Default |
/// |---|---|---|---|---|
/// | `alphaMin` | lower bound of alpha_f | scalar in (0, 1) | yes | - |
///
/// ```
/// use coupling_core::{CentreVoidage, MeshView, ParticleView};
/// // One 1 cm cubic cell holding a 5 mm sphere: alpha_f = 1 - pi/6 * 0.5^3.
/// let mesh = MeshView::new(&[[0.0; 3]], &[1e-6])?;
/// let x = [[0.0; 3]];
/// let particles = ParticleView::new(&x, &x, &[2.5e-3], &[0])?;
/// let (mut alpha, mut alpha_p) = ([0.0], [0.0]);
/// let report = CentreVoidage::new(0.3)?.compute(&particles, &mesh, &mut alpha, &mut alpha_p)?;
/// assert!((alpha[0] - (1.0 - std::f64::consts::FRAC_PI_6 / 8.0)).abs() < 1e-12);
/// assert_eq!(report.clipped_cells, 0);
/// # Ok::<(), coupling_core::CouplingError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CentreVoidage {
    alpha_min: f64,
}

impl CentreVoidage {
    /// # Errors
    /// [`CouplingError::OutOfRange`](crate::CouplingError::OutOfRange) (`alphaMin`) unless
    /// `0 < alpha_min < 1`.
    pub fn new(alpha_min: f64) -> Result<Self> {
        Ok(Self {
            alpha_min: check_open("alphaMin", alpha_min, 0.0, 1.0, "(0, 1)")?,
        })
    }

    /// Lower bound of the fluid fraction.
    #[must_use]
    pub fn alpha_min(&self) -> f64 {
        self.alpha_min
    }

    /// Writes alpha_f of every cell into `fluid_fraction` (length n_cells) and the host-cell fluid
    /// fraction of every particle into `particle_fluid_fraction` (length n_particles; 1 for
    /// particles not on this rank).
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`](crate::CouplingError::LengthMismatch) for wrong output
    /// lengths, [`CouplingError::InvalidCell`](crate::CouplingError::InvalidCell) for a host
    /// cell `>= n_cells`, [`CouplingError::NonFinite`](crate::CouplingError::NonFinite) /
    /// [`CouplingError::InvalidValue`](crate::CouplingError::InvalidValue) for a cell volume
    /// that is not finite and `> 0` (a `MeshView` built field by field; `cell_volumes` is
    /// re-checked on every call). Outputs are untouched on error, except for
    /// [`CouplingError::NonFinite`](crate::CouplingError::NonFinite) naming `cell solid
    /// fraction` (the particle volumes of a cell overflow), after which `fluid_fraction` holds
    /// unspecified values.
    pub fn compute(
        &self,
        particles: &ParticleView,
        mesh: &MeshView,
        fluid_fraction: &mut [f64],
        particle_fluid_fraction: &mut [f64],
    ) -> Result<VoidageReport> {
        mesh.check()?;
        check_len(
            "particle_fluid_fraction",
            particles.len(),
            particle_fluid_fraction.len(),
        )?;
        let (particle_volume, located) =
            pcm_solid_fraction(particles, mesh.cell_volumes, fluid_fraction)?;
        bound_and_report(
            particles,
            mesh.cell_volumes,
            self.alpha_min,
            (particle_volume, located),
            fluid_fraction,
            particle_fluid_fraction,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::CouplingError;
    use crate::test_util::SplitMix64;
    use std::f64::consts::PI;

    #[test]
    fn rejects_alpha_min_outside_unit_interval() {
        for bad in [0.0, 1.0, -0.1, f64::NAN] {
            assert!(matches!(
                CentreVoidage::new(bad),
                Err(CouplingError::OutOfRange {
                    key: "alphaMin",
                    ..
                })
            ));
        }
    }

    #[test]
    fn one_sphere_in_cubic_cell_matches_closed_form() {
        // d/dx = 0.5: alpha_f = 1 - pi/6 * 0.125 = 0.934_550_...
        let dx = 0.01;
        let centres = [[0.0; 3], [dx, 0.0, 0.0]];
        let volumes = [dx * dx * dx; 2];
        let mesh = MeshView::new(&centres, &volumes).unwrap();
        let pos = [[0.0; 3], [5.0, 0.0, 0.0]];
        let r = [0.25 * dx, 0.25 * dx];
        let particles = ParticleView::new(&pos, &pos, &r, &[0, -1]).unwrap();
        let mut alpha = [0.0; 2];
        let mut pa = [0.0; 2];
        let rep = CentreVoidage::new(0.3)
            .unwrap()
            .compute(&particles, &mesh, &mut alpha, &mut pa)
            .unwrap();
        let expected = 1.0 - PI / 6.0 * 0.125;
        assert!((alpha[0] - expected).abs() < 1e-14);
        assert_eq!(alpha[1], 1.0);
        assert_eq!(pa, [alpha[0], 1.0]);
        assert_eq!(rep.located, 1);
        assert_eq!(rep.clipped_cells, 0);
        assert_eq!(rep.clipped_volume, 0.0);
    }

    #[test]
    fn overfull_cell_is_clipped_and_reported() {
        // d/dx = 1.5: solid fraction pi/6 * 3.375 = 1.767 > 1.
        let centres = [[0.0; 3]];
        let volumes = [1.0];
        let mesh = MeshView::new(&centres, &volumes).unwrap();
        let pos = [[0.0; 3]];
        let particles = ParticleView::new(&pos, &pos, &[0.75], &[0]).unwrap();
        let mut alpha = [0.0];
        let mut pa = [0.0];
        let rep = CentreVoidage::new(0.4)
            .unwrap()
            .compute(&particles, &mesh, &mut alpha, &mut pa)
            .unwrap();
        let vp = 4.0 / 3.0 * PI * 0.75_f64.powi(3);
        assert_eq!(alpha[0], 0.4);
        assert_eq!(rep.clipped_cells, 1);
        assert!((rep.max_solid_fraction - vp).abs() < 1e-14);
        assert!((rep.clipped_volume - (vp - 0.6)).abs() < 1e-14);
    }

    #[test]
    fn volume_is_conserved_exactly_with_clipping() {
        let mut rng = SplitMix64::new(7);
        let n_cells = 50;
        let centres = vec![[0.0; 3]; n_cells];
        let volumes: Vec<f64> = (0..n_cells).map(|_| rng.range(0.5e-6, 2e-6)).collect();
        let mesh = MeshView::new(&centres, &volumes).unwrap();
        let n = 400;
        let pos = vec![[0.0; 3]; n];
        let radii: Vec<f64> = (0..n).map(|_| rng.range(0.5e-3, 3e-3)).collect();
        let cells: Vec<i32> = (0..n)
            .map(|_| rng.below(n_cells as u64 + 5) as i32 - 5)
            .map(|c| c.max(-1))
            .collect();
        let particles = ParticleView::new(&pos, &pos, &radii, &cells).unwrap();
        let mut alpha = vec![0.0; n_cells];
        let mut pa = vec![0.0; n];
        let rep = CentreVoidage::new(0.35)
            .unwrap()
            .compute(&particles, &mesh, &mut alpha, &mut pa)
            .unwrap();
        assert!(rep.clipped_cells > 0, "test should exercise clipping");
        let in_cells: f64 = alpha.iter().zip(&volumes).map(|(a, v)| (1.0 - a) * v).sum();
        let rel = (in_cells + rep.clipped_volume - rep.particle_volume).abs() / rep.particle_volume;
        assert!(rel < 1e-12, "relative volume error {rel}");
        let expect: f64 = (0..n)
            .filter(|&i| cells[i] >= 0)
            .map(|i| particles.volume(i))
            .sum();
        assert!((rep.particle_volume - expect).abs() <= 1e-15 * expect);
        assert!(alpha.iter().all(|&a| (0.35..=1.0).contains(&a)));
    }

    #[test]
    fn invalid_cell_leaves_outputs_untouched() {
        let centres = [[0.0; 3]];
        let mesh = MeshView::new(&centres, &[1.0]).unwrap();
        let pos = [[0.0; 3]; 2];
        let particles = ParticleView::new(&pos, &pos, &[0.1, 0.1], &[0, 1]).unwrap();
        let mut alpha = [7.0];
        let mut pa = [7.0; 2];
        let e = CentreVoidage::new(0.3)
            .unwrap()
            .compute(&particles, &mesh, &mut alpha, &mut pa)
            .unwrap_err();
        assert_eq!(e, CouplingError::InvalidCell { index: 1, cell: 1 });
        assert_eq!(alpha, [7.0]);
        assert!(matches!(
            CentreVoidage::new(0.3)
                .unwrap()
                .compute(&particles, &mesh, &mut alpha, &mut pa[..1]),
            Err(CouplingError::LengthMismatch { .. })
        ));
    }
}
