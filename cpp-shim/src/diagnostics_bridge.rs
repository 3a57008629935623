//! Bridge of the paper's diagnostics (eq 21-23): per-class statistics and axial profiles of
//! each coupling step. A separate bridge module, so its header (`diagnostics_bridge.rs.h`) is
//! only included where the diagnostics are written.

use crate::{guard, vectors};
use coupling_core::diagnostics::{AxialBins, ClassStatistics, ClassSums};
use coupling_core::error::CouplingError;
use coupling_core::particles::ParticleView;

#[cxx::bridge(namespace = "coupling")]
pub mod ffi {
    extern "Rust" {
        /// Per-class statistics (state: last velocities and fluid forces) and the axial bins.
        type Diagnostics;
        #[allow(clippy::too_many_arguments)]
        fn new_diagnostics(
            class_diameters: &[f64],
            particle_density: f64,
            fluid_density: f64,
            gravity: [f64; 3],
            axis_point: [f64; 3],
            axis_start: f64,
            axis_end: f64,
            bin_width: f64,
            axis_radius: f64,
        ) -> Result<Box<Diagnostics>>;
        fn n_classes(self: &Diagnostics) -> usize;
        fn n_bins(self: &Diagnostics) -> usize;
        fn bin_centre(self: &Diagnostics, bin: usize) -> f64;
        /// Fills `sums` with 8 values per class: count, sum |f_pf|, sum |f_c| (step average),
        /// sum buoyant weight, sum axial velocity, front, rear, sum of the DEM-sampled mean
        /// |f_c| (N; 0 when `contact_force_dem`, one value per particle, is empty). Returns
        /// whether the step-averaged contact sums are defined.
        #[allow(clippy::too_many_arguments)]
        fn accumulate_classes(
            self: &mut Diagnostics,
            positions: &[f64],
            velocities: &[f64],
            radii: &[f64],
            cells: &[i32],
            fluid_force: &[f64],
            contact_force_dem: &[f64],
            dt: f64,
            sums: &mut [f64],
        ) -> Result<bool>;
        /// Fills `sums` with (4 + classes) values per bin (see coupling_core AxialBins).
        #[allow(clippy::too_many_arguments)]
        fn accumulate_profile(
            self: &Diagnostics,
            cell_centres: &[f64],
            cell_volumes: &[f64],
            fluid_fraction: &[f64],
            positions: &[f64],
            radii: &[f64],
            cells: &[i32],
            sums: &mut [f64],
        ) -> Result<()>;
    }
}

/// Number of values per class handed over by `accumulate_classes`.
const CLASS_VALUES: usize = 8;

pub struct Diagnostics {
    classes: ClassStatistics,
    bins: AxialBins,
    sums: Vec<ClassSums>,
}

#[allow(clippy::too_many_arguments)]
fn new_diagnostics(
    class_diameters: &[f64],
    particle_density: f64,
    fluid_density: f64,
    gravity: [f64; 3],
    axis_point: [f64; 3],
    axis_start: f64,
    axis_end: f64,
    bin_width: f64,
    axis_radius: f64,
) -> Result<Box<Diagnostics>, String> {
    guard::run(|| {
        let classes =
            ClassStatistics::new(class_diameters, particle_density, fluid_density, gravity)?;
        let axis = [-gravity[0], -gravity[1], -gravity[2]];
        let bins = AxialBins::new(
            axis,
            axis_point,
            axis_start,
            axis_end,
            bin_width,
            axis_radius,
        )?;
        let sums = vec![ClassSums::default(); classes.n_classes()];
        Ok::<_, CouplingError>(Box::new(Diagnostics {
            classes,
            bins,
            sums,
        }))
    })
}

impl Diagnostics {
    fn n_classes(&self) -> usize {
        self.classes.n_classes()
    }

    fn n_bins(&self) -> usize {
        self.bins.n_bins()
    }

    fn bin_centre(&self, bin: usize) -> f64 {
        self.bins.centre(bin)
    }

    #[allow(clippy::too_many_arguments)]
    fn accumulate_classes(
        &mut self,
        positions: &[f64],
        velocities: &[f64],
        radii: &[f64],
        cells: &[i32],
        fluid_force: &[f64],
        contact_force_dem: &[f64],
        dt: f64,
        sums: &mut [f64],
    ) -> Result<bool, String> {
        guard::run(|| {
            let particles = ParticleView::new(
                vectors("positions", positions)?,
                vectors("velocities", velocities)?,
                radii,
                cells,
            )?;
            let expected = CLASS_VALUES * self.classes.n_classes();
            if sums.len() != expected {
                return Err(CouplingError::LengthMismatch {
                    what: "class sums",
                    expected,
                    found: sums.len(),
                });
            }
            self.classes.accumulate(
                &particles,
                vectors("fluid force", fluid_force)?,
                contact_force_dem,
                dt,
                &mut self.sums,
            )?;
            for (out, s) in sums.chunks_exact_mut(CLASS_VALUES).zip(&self.sums) {
                out.copy_from_slice(&[
                    s.count,
                    s.fluid_force,
                    s.contact_force,
                    s.buoyant_weight,
                    s.axial_velocity,
                    s.front,
                    s.rear,
                    s.contact_force_dem,
                ]);
            }
            Ok(self.classes.contact_defined())
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn accumulate_profile(
        &self,
        cell_centres: &[f64],
        cell_volumes: &[f64],
        fluid_fraction: &[f64],
        positions: &[f64],
        radii: &[f64],
        cells: &[i32],
        sums: &mut [f64],
    ) -> Result<(), String> {
        guard::run(|| {
            let positions = vectors("positions", positions)?;
            // The profile reads positions and sizes only.
            let particles = ParticleView::without_velocities(positions, radii, cells)?;
            self.bins.accumulate(
                vectors("cell centres", cell_centres)?,
                cell_volumes,
                fluid_fraction,
                &particles,
                &self.classes,
                sums,
            )
        })
    }
}
