//! Solid-fraction profiles along the flow axis (paper Fig 6-7): bins of `binWidth` along the
//! axis, filled from the voidage field (on the axis and over the whole cross-section) and from the
//! particle volumes per size class. A rank fills its partial sums; the caller adds them over the
//! ranks and divides (the sums per bin are described at [`CELL_COLUMNS`]).

use nalgebra::Vector3;

use super::ClassStatistics;
use crate::error::{check_len, check_open, CouplingError, Result};
use crate::particles::ParticleView;

/// Bins along a line: bin b covers [start + b w, start + (b + 1) w) of x . e.
#[derive(Debug, Clone)]
pub struct AxialBins {
    axis: Vector3<f64>,
    point: Vector3<f64>,
    start: f64,
    width: f64,
    n_bins: usize,
    axis_radius: f64,
}

/// Per-bin sums of one rank; `values(b)` gives the finished fractions once summed over ranks.
/// Layout per bin: [V_cells, V_solid_cells, V_cells_on_axis, V_solid_cells_on_axis,
/// V_particles_class_0, V_particles_class_1, ...] (m^3).
pub const CELL_COLUMNS: usize = 4;

impl AxialBins {
    /// `axis`: flow direction (normalised here); `point`: a point on the axis line, m;
    /// [`start`, `end`]: the extent of the mesh along the axis, m; `width`: bin width, m;
    /// `axis_radius`: cells whose centre is within this distance of the axis line make the
    /// on-axis profile, m.
    ///
    /// # Errors
    /// [`CouplingError::OutOfRange`] for a zero axis, a non-positive width or radius, or
    /// `end <= start`.
    pub fn new(
        axis: [f64; 3],
        point: [f64; 3],
        start: f64,
        end: f64,
        width: f64,
        axis_radius: f64,
    ) -> Result<Self> {
        let e = Vector3::from(axis);
        if !(e.iter().all(|c| c.is_finite()) && e.norm() > 0.0) {
            return Err(CouplingError::OutOfRange {
                key: "axis",
                value: e.norm(),
                valid: "a finite non-zero vector",
            });
        }
        check_open("profileBinWidth", width, 0.0, f64::INFINITY, "(0, inf) m")?;
        check_open("axisRadius", axis_radius, 0.0, f64::INFINITY, "(0, inf) m")?;
        if !(start.is_finite() && end.is_finite() && end > start) {
            return Err(CouplingError::OutOfRange {
                key: "mesh extent along the axis",
                value: end - start,
                valid: "(0, inf) m",
            });
        }
        // The bin count is a float-to-integer conversion of a positive finite ratio.
        let n_bins = ((end - start) / width).ceil().max(1.0) as usize;
        Ok(Self {
            axis: e / e.norm(),
            point: Vector3::from(point),
            start,
            width,
            n_bins,
            axis_radius,
        })
    }

    /// Number of bins.
    #[must_use]
    pub fn n_bins(&self) -> usize {
        self.n_bins
    }

    /// Centre of bin `b` along the axis, m.
    #[must_use]
    pub fn centre(&self, b: usize) -> f64 {
        self.start + (b as f64 + 0.5) * self.width
    }

    fn bin_of(&self, x: &Vector3<f64>) -> Option<usize> {
        let s = x.dot(&self.axis) - self.start;
        if s < 0.0 {
            return None;
        }
        let b = (s / self.width).floor() as usize;
        (b < self.n_bins).then_some(b)
    }

    /// Number of values per bin for `n_classes` size classes.
    #[must_use]
    pub fn columns(n_classes: usize) -> usize {
        CELL_COLUMNS + n_classes
    }

    /// Adds this rank's cells and particles into `sums` (length `n_bins * columns`), which is
    /// zeroed first.
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`] on slice lengths.
    pub fn accumulate(
        &self,
        cell_centres: &[[f64; 3]],
        cell_volumes: &[f64],
        fluid_fraction: &[f64],
        particles: &ParticleView,
        classes: &ClassStatistics,
        sums: &mut [f64],
    ) -> Result<()> {
        let columns = Self::columns(classes.n_classes());
        check_len("cell_volumes", cell_centres.len(), cell_volumes.len())?;
        check_len("fluid_fraction", cell_centres.len(), fluid_fraction.len())?;
        check_len("profile sums", self.n_bins * columns, sums.len())?;
        sums.iter_mut().for_each(|s| *s = 0.0);
        for ((c, &v), &alpha) in cell_centres.iter().zip(cell_volumes).zip(fluid_fraction) {
            let x = Vector3::from(*c);
            if let Some(b) = self.bin_of(&x) {
                let row = &mut sums[b * columns..(b + 1) * columns];
                let solid = (1.0 - alpha) * v;
                row[0] += v;
                row[1] += solid;
                let r = x - self.point;
                let off_axis = (r - r.dot(&self.axis) * self.axis).norm();
                if off_axis <= self.axis_radius {
                    row[2] += v;
                    row[3] += solid;
                }
            }
        }
        for i in (0..particles.len()).filter(|&i| particles.cells[i] >= 0) {
            if let Some(b) = self.bin_of(&Vector3::from(particles.positions[i])) {
                let k = classes.class_of(particles.diameter(i));
                sums[b * columns + CELL_COLUMNS + k] += particles.volume(i);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_and_particles_land_in_their_bins() {
        let bins = AxialBins::new([0.0, 0.0, 2.0], [0.0; 3], 0.0, 1.0, 0.25, 0.1).unwrap();
        assert_eq!(bins.n_bins(), 4);
        assert!((bins.centre(1) - 0.375).abs() < 1e-15);
        // Two cells in bin 1: one on the axis, one off it.
        let centres = [[0.0, 0.0, 0.3], [0.5, 0.0, 0.3]];
        let volumes = [1e-3, 2e-3];
        let alpha = [0.6, 0.9];
        let classes =
            ClassStatistics::new(&[0.002, 0.01], 2000.0, 1000.0, [0.0, 0.0, -9.81]).unwrap();
        let x = [[0.0, 0.0, 0.9], [0.0, 0.0, 1.5]];
        let v = [[0.0; 3]; 2];
        let radii = [0.005, 0.001];
        let cells = [0, 1];
        let particles = ParticleView::new(&x, &v, &radii, &cells).unwrap();
        let columns = AxialBins::columns(2);
        let mut sums = vec![0.0; bins.n_bins() * columns];
        bins.accumulate(&centres, &volumes, &alpha, &particles, &classes, &mut sums)
            .unwrap();
        let row = &sums[columns..2 * columns];
        assert_eq!(row[0], 3e-3);
        assert!((row[1] - (0.4e-3 + 0.1 * 2e-3)).abs() < 1e-18);
        assert_eq!(row[2], 1e-3);
        assert!((row[3] - 0.4e-3).abs() < 1e-18);
        // The coarse particle at z = 0.9 is in bin 3; the fine one at 1.5 is past the end.
        let coarse = &sums[3 * columns..4 * columns];
        assert!((coarse[CELL_COLUMNS + 1] - particles.volume(0)).abs() < 1e-20);
        assert_eq!(
            sums.iter().skip(CELL_COLUMNS).step_by(columns).sum::<f64>(),
            0.0
        );
    }

    #[test]
    fn bad_settings_are_refused() {
        assert!(AxialBins::new([0.0; 3], [0.0; 3], 0.0, 1.0, 0.1, 0.1).is_err());
        assert!(AxialBins::new([0.0, 0.0, 1.0], [0.0; 3], 0.0, 1.0, 0.0, 0.1).is_err());
        assert!(AxialBins::new([0.0, 0.0, 1.0], [0.0; 3], 1.0, 1.0, 0.1, 0.1).is_err());
        assert!(AxialBins::new([0.0, 0.0, 1.0], [0.0; 3], 0.0, 1.0, 0.1, -1.0).is_err());
    }
}
