//! Voidage models behind the bridge.

use crate::ffi::VoidageSummary;
use crate::{guard, vectors};
use coupling_core::mesh::MeshView;
use coupling_core::particles::ParticleView;
use coupling_core::voidage::CentreVoidage;

/// The voidage model selected in `couplingProperties`.
pub enum Voidage {
    Centre(CentreVoidage),
}

pub fn new_centre_voidage(alpha_min: f64) -> Result<Box<Voidage>, String> {
    guard::run(|| CentreVoidage::new(alpha_min).map(|model| Box::new(Voidage::Centre(model))))
}

impl Voidage {
    #[allow(clippy::too_many_arguments)]
    pub fn compute(
        &mut self,
        positions: &[f64],
        radii: &[f64],
        cells: &[i32],
        cell_centres: &[f64],
        cell_volumes: &[f64],
        fluid_fraction: &mut [f64],
        particle_fluid_fraction: &mut [f64],
    ) -> Result<VoidageSummary, String> {
        guard::run(|| {
            let positions = vectors("positions", positions)?;
            // The voidage models read positions, radii and cells only; velocities are not needed.
            let particles = ParticleView::new(positions, positions, radii, cells)?;
            let mesh = MeshView::new(vectors("cell centres", cell_centres)?, cell_volumes)?;
            let report = match self {
                Voidage::Centre(model) => {
                    model.compute(&particles, &mesh, fluid_fraction, particle_fluid_fraction)?
                }
            };
            Ok::<_, coupling_core::error::CouplingError>(VoidageSummary {
                particle_volume: report.particle_volume,
                clipped_volume: report.clipped_volume,
                clipped_cells: report.clipped_cells,
                max_solid_fraction: report.max_solid_fraction,
                located: report.located,
            })
        })
    }
}
