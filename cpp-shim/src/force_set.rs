//! The list of fluid force models behind the bridge, with the per-particle scratch memory that
//! survives between coupling steps (sized when the particle count changes, reused otherwise).

use crate::ffi::{ForceNeeds, ForceSummary};
use crate::{guard, vectors, vectors_mut};
use coupling_core::drag::{ErgunWenYu, FluidProperties};
use coupling_core::error::CouplingError;
use coupling_core::forces::{
    compute_forces, split_for_implicit_drag, DragLinearisation, FluidAtParticles, ForceModel,
    ForceOutputs, ImplicitDrag, VirtualMass,
};
use coupling_core::mesh::MeshView;
use coupling_core::particles::ParticleView;

pub struct ForceSet {
    fluid: FluidProperties,
    models: Vec<ForceModel>,
    /// grad p in Pa/m (the C++ side hands over the kinematic gradient).
    pressure_gradient: Vec<[f64; 3]>,
    drag: Vec<[f64; 3]>,
    drag_coefficient: Vec<f64>,
    exchange_explicit: Vec<[f64; 3]>,
}

pub fn new_force_set(density: f64, kinematic_viscosity: f64) -> Result<Box<ForceSet>, String> {
    guard::run(|| {
        Ok::<_, CouplingError>(Box::new(ForceSet {
            fluid: FluidProperties::new(density, kinematic_viscosity)?,
            models: Vec::new(),
            pressure_gradient: Vec::new(),
            drag: Vec::new(),
            drag_coefficient: Vec::new(),
            exchange_explicit: Vec::new(),
        }))
    })
}

fn sum(vectors: &[[f64; 3]]) -> [f64; 3] {
    vectors.iter().fold([0.0; 3], |acc, v| {
        [acc[0] + v[0], acc[1] + v[1], acc[2] + v[2]]
    })
}

impl ForceSet {
    pub fn add_ergun_wen_yu_drag(
        &mut self,
        switch_fraction: f64,
        newton_drag_coefficient: f64,
        blend_width: f64,
    ) -> Result<(), String> {
        guard::run(|| {
            let drag = ErgunWenYu::new(switch_fraction, newton_drag_coefficient, blend_width)?;
            self.models.push(ForceModel::ErgunWenYuDrag(drag));
            Ok::<_, CouplingError>(())
        })
    }

    pub fn add_pressure_gradient(&mut self) {
        self.models.push(ForceModel::PressureGradient);
    }

    pub fn add_archimedes(&mut self, gravity: [f64; 3]) -> Result<(), String> {
        guard::run(|| {
            if let Some(index) = gravity.iter().position(|g| !g.is_finite()) {
                return Err(CouplingError::NonFinite {
                    what: "gravity",
                    index,
                });
            }
            self.models.push(ForceModel::Archimedes { gravity });
            Ok(())
        })
    }

    pub fn add_virtual_mass(&mut self, coefficient: f64) -> Result<(), String> {
        guard::run(|| {
            self.models
                .push(ForceModel::VirtualMass(VirtualMass::new(coefficient)?));
            Ok::<_, CouplingError>(())
        })
    }

    pub fn needs(&self) -> ForceNeeds {
        ForceNeeds {
            pressure_gradient: self
                .models
                .iter()
                .any(|m| matches!(m, ForceModel::PressureGradient)),
            fluid_acceleration: self
                .models
                .iter()
                .any(|m| matches!(m, ForceModel::VirtualMass(_))),
        }
    }

    fn resize(&mut self, n: usize) {
        if self.drag.len() != n {
            self.pressure_gradient.resize(n, [0.0; 3]);
            self.drag.resize(n, [0.0; 3]);
            self.drag_coefficient.resize(n, 0.0);
            self.exchange_explicit.resize(n, [0.0; 3]);
        }
    }

    #[allow(clippy::too_many_arguments)]
    pub fn compute(
        &mut self,
        positions: &[f64],
        velocities: &[f64],
        radii: &[f64],
        cells: &[i32],
        fluid_velocity: &[f64],
        fluid_fraction: &[f64],
        kinematic_pressure_gradient: &[f64],
        fluid_acceleration: &[f64],
        dt: f64,
        force: &mut [f64],
    ) -> Result<ForceSummary, String> {
        guard::run(|| {
            let particles = ParticleView::new(
                vectors("positions", positions)?,
                vectors("velocities", velocities)?,
                radii,
                cells,
            )?;
            self.resize(particles.len());
            let kinematic = vectors("pressure gradient", kinematic_pressure_gradient)?;
            if !kinematic.is_empty() {
                if kinematic.len() != particles.len() {
                    return Err(CouplingError::LengthMismatch {
                        what: "pressure gradient",
                        expected: particles.len(),
                        found: kinematic.len(),
                    });
                }
                let rho = self.fluid.density;
                for (pa, k) in self.pressure_gradient.iter_mut().zip(kinematic) {
                    *pa = [rho * k[0], rho * k[1], rho * k[2]];
                }
            }
            let at = FluidAtParticles {
                velocity: vectors("fluid velocity", fluid_velocity)?,
                fluid_fraction,
                pressure_gradient: if kinematic.is_empty() {
                    &[]
                } else {
                    &self.pressure_gradient
                },
                fluid_acceleration: vectors("fluid acceleration", fluid_acceleration)?,
            };
            let total = vectors_mut("force", force)?;
            let mut out = ForceOutputs {
                total,
                drag: &mut self.drag,
                drag_coefficient: &mut self.drag_coefficient,
                exchange_explicit: &mut self.exchange_explicit,
            };
            compute_forces(&mut self.models, &self.fluid, &particles, &at, dt, &mut out)?;
            let total = sum(out.total);
            let drag = sum(&self.drag);
            let explicit = sum(&self.exchange_explicit);
            Ok(ForceSummary {
                drag,
                total,
                exchanged: [
                    drag[0] + explicit[0],
                    drag[1] + explicit[1],
                    drag[2] + explicit[2],
                ],
            })
        })
    }

    #[allow(clippy::too_many_arguments)]
    pub fn split_for_implicit_drag(
        &self,
        mixture: bool,
        fluid_fraction: &[f64],
        velocities: &[f64],
        force: &mut [f64],
        fluid_velocity: &mut [f64],
        ksl: &mut [f64],
    ) -> Result<(), String> {
        guard::run(|| {
            let mode = if mixture {
                ImplicitDrag::Mixture {
                    with_pressure_gradient: self.needs().pressure_gradient,
                }
            } else {
                ImplicitDrag::Particle
            };
            let inputs = DragLinearisation {
                drag: &self.drag,
                drag_coefficient: &self.drag_coefficient,
                fluid_fraction,
                velocity: vectors("velocities", velocities)?,
            };
            split_for_implicit_drag(
                mode,
                &inputs,
                vectors_mut("force", force)?,
                vectors_mut("fluid velocity", fluid_velocity)?,
                ksl,
            )
        })
    }

    #[allow(clippy::too_many_arguments)]
    pub fn exchange_fields(
        &self,
        velocities: &[f64],
        radii: &[f64],
        cells: &[i32],
        cell_volumes: &[f64],
        ksl: &mut [f64],
        us: &mut [f64],
        explicit_source: &mut [f64],
    ) -> Result<(), String> {
        guard::run(|| {
            let velocities = vectors("velocities", velocities)?;
            let particles = ParticleView::new(velocities, velocities, radii, cells)?;
            let no_centres: &[[f64; 3]] = &[];
            let mesh = MeshView::new(no_centres, cell_volumes)?;
            coupling_core::exchange::exchange_fields(
                &particles,
                &mesh,
                &self.drag_coefficient,
                &self.exchange_explicit,
                ksl,
                vectors_mut("Us", us)?,
                vectors_mut("explicit source", explicit_source)?,
            )
            .map(|_| ())
        })
    }
}
