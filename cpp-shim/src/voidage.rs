//! Voidage models behind the bridge.

use std::pin::Pin;

use crate::ffi::{HaloExchange, VoidageSummary};
use crate::{guard, vectors, vectors_mut};
use coupling_core::error::CouplingError;
use coupling_core::mesh::MeshView;
use coupling_core::particles::ParticleView;
use coupling_core::voidage::divided::satellite_offsets;
use coupling_core::voidage::{
    CentreVoidage, DiffusionForm, DiffusionMesh, DiffusionVoidage, DividedVoidage, Halo,
    MeshTopology, ProcessorFaces, SerialHalo, VoidageReport,
};

/// Diffusion model with the mesh it was built for.
pub struct Diffusion {
    model: DiffusionVoidage,
    mesh: DiffusionMesh,
}

impl Diffusion {
    /// The step's summary with the sub-steps the diffusion took.
    fn summary(&self, report: VoidageReport) -> VoidageSummary {
        VoidageSummary {
            substeps: self.model.last_substeps(),
            ..summary(report)
        }
    }
}

/// The voidage model selected in `couplingProperties`.
pub enum Voidage {
    Centre(CentreVoidage),
    Diffusion(Box<Diffusion>),
    Divided(Box<DividedVoidage>),
}

/// The C++ halo exchange seen as the core's [`Halo`].
struct CppHalo<'a>(Pin<&'a mut HaloExchange>);

impl Halo for CppHalo<'_> {
    fn exchange(&mut self, local: &[f64], remote: &mut [f64]) {
        self.0.as_mut().exchange(local, remote);
    }
    fn reduce_max(&mut self, x: f64) -> f64 {
        self.0.as_mut().reduce_max(x)
    }
    fn reduce_min(&mut self, x: f64) -> f64 {
        self.0.as_mut().reduce_min(x)
    }
    fn reduce_max_in_place(&mut self, values: &mut [f64]) {
        self.0.as_mut().reduce_max_in_place(values);
    }
}

fn summary(report: VoidageReport) -> VoidageSummary {
    VoidageSummary {
        particle_volume: report.particle_volume,
        clipped_volume: report.clipped_volume,
        clipped_cells: report.clipped_cells,
        max_solid_fraction: report.max_solid_fraction,
        located: report.located,
        substeps: 0,
    }
}

pub fn new_centre_voidage(alpha_min: f64) -> Result<Box<Voidage>, String> {
    guard::run(|| CentreVoidage::new(alpha_min).map(|model| Box::new(Voidage::Centre(model))))
}

#[allow(clippy::too_many_arguments)]
pub fn new_diffusion_voidage(
    alpha_min: f64,
    bandwidth: f64,
    size_ratio_threshold: f64,
    diffusion_steps: i64,
    form: &str,
    owner: &[i32],
    neighbour: &[i32],
    face_coefficient: &[f64],
    cell_volumes: &[f64],
    cell_size: &[f64],
    processor_cells: &[i32],
    processor_coefficient: &[f64],
) -> Result<Box<Voidage>, String> {
    guard::run(|| {
        let steps = usize::try_from(diffusion_steps).map_err(|_| CouplingError::OutOfRange {
            key: "diffusionSteps",
            value: diffusion_steps as f64,
            valid: "[1, 10000]",
        })?;
        let form = DiffusionForm::from_name(form)?;
        let model = DiffusionVoidage::new(alpha_min, bandwidth, size_ratio_threshold, steps, form)?;
        let topology =
            MeshTopology::new(owner, neighbour, face_coefficient, cell_volumes, cell_size)?;
        let processor = ProcessorFaces {
            cells: processor_cells,
            coefficient: processor_coefficient,
        };
        let mesh = DiffusionMesh::new(&topology, &processor)?;
        Ok::<_, CouplingError>(Box::new(Voidage::Diffusion(Box::new(Diffusion {
            model,
            mesh,
        }))))
    })
}

pub fn new_divided_voidage(alpha_min: f64) -> Result<Box<Voidage>, String> {
    guard::run(|| {
        DividedVoidage::new(alpha_min).map(|model| Box::new(Voidage::Divided(Box::new(model))))
    })
}

pub fn divided_satellite_offsets() -> Vec<f64> {
    satellite_offsets().iter().flatten().copied().collect()
}

fn wrong_model(call: &'static str) -> CouplingError {
    CouplingError::unknown_model("voidage call", call, &[])
}

impl Voidage {
    /// Serial step of any model but `divided` (which needs the satellite cells).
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
            let particles = ParticleView::without_velocities(positions, radii, cells)?;
            let mesh = MeshView::new(vectors("cell centres", cell_centres)?, cell_volumes)?;
            let report = match self {
                Voidage::Centre(model) => {
                    model.compute(&particles, &mesh, fluid_fraction, particle_fluid_fraction)?
                }
                Voidage::Diffusion(d) => {
                    let report = d.model.compute_on(
                        &particles,
                        &d.mesh,
                        &mut SerialHalo,
                        fluid_fraction,
                        particle_fluid_fraction,
                    )?;
                    return Ok(d.summary(report));
                }
                Voidage::Divided(_) => {
                    return Err(wrong_model("compute (divided: use compute_divided)"))
                }
            };
            Ok::<_, CouplingError>(summary(report))
        })
    }

    pub fn compute_on_mesh(
        &mut self,
        positions: &[f64],
        radii: &[f64],
        cells: &[i32],
        halo: Pin<&mut HaloExchange>,
        fluid_fraction: &mut [f64],
        particle_fluid_fraction: &mut [f64],
    ) -> Result<VoidageSummary, String> {
        guard::run(|| {
            let positions = vectors("positions", positions)?;
            let particles = ParticleView::without_velocities(positions, radii, cells)?;
            let Voidage::Diffusion(d) = self else {
                return Err(wrong_model("compute_on_mesh (diffusion only)"));
            };
            let report = d.model.compute_on(
                &particles,
                &d.mesh,
                &mut CppHalo(halo),
                fluid_fraction,
                particle_fluid_fraction,
            )?;
            Ok(d.summary(report))
        })
    }

    pub fn smooth_exchange(
        &mut self,
        halo: Pin<&mut HaloExchange>,
        ksl: &mut [f64],
        us: &mut [f64],
    ) -> Result<usize, String> {
        guard::run(|| {
            let Voidage::Diffusion(d) = self else {
                return Err(wrong_model("smooth_exchange (diffusion only)"));
            };
            d.model
                .smooth_exchange_on(&d.mesh, &mut CppHalo(halo), ksl, vectors_mut("Us", us)?)
        })
    }

    /// How the diffusion's whole-mesh sweeps go on this rank's mesh, for the solver log
    /// (empty for the other models).
    pub fn diffusion_sweeps(&self) -> String {
        let Voidage::Diffusion(d) = self else {
            return String::new();
        };
        match (d.mesh.grid_extents(), d.mesh.processor().is_empty()) {
            (Some([nx, ny, nz]), true) => {
                format!("gathered by axis on the {nx} x {ny} x {nz} grid of cells")
            }
            (Some([nx, ny, nz]), false) => format!(
                "gathered by axis on this rank's {nx} x {ny} x {nz} grid of cells, the processor \
                 faces added after"
            ),
            (None, _) => "face by face (the cells do not form one (i, j, k) grid)".to_owned(),
        }
    }

    #[allow(clippy::too_many_arguments)]
    pub fn compute_divided(
        &mut self,
        positions: &[f64],
        radii: &[f64],
        cells: &[i32],
        cell_volumes: &[f64],
        satellite_cells: &[i32],
        found: &[i32],
        fluid_fraction: &mut [f64],
        particle_fluid_fraction: &mut [f64],
    ) -> Result<VoidageSummary, String> {
        guard::run(|| {
            let positions = vectors("positions", positions)?;
            let particles = ParticleView::without_velocities(positions, radii, cells)?;
            let Voidage::Divided(model) = self else {
                return Err(wrong_model("compute_divided (divided only)"));
            };
            let report = model.compute(
                &particles,
                cell_volumes,
                satellite_cells,
                found,
                fluid_fraction,
                particle_fluid_fraction,
            )?;
            Ok(summary(report))
        })
    }
}
