//! `virtualMass`: F = C_vm rho_f V_p (Du/Dt - dv/dt) (paper eq 12, physical sign).

use nalgebra::Vector3;

use super::compute::add3;
use super::FluidAtParticles;
use crate::drag::FluidProperties;
use crate::error::{CouplingError, Result};
use crate::particles::ParticleView;

/// Added-mass force F = C_vm rho_f V_p (Du/Dt - dv/dt), N.
///
/// Du/Dt (m/s^2) is the fluid acceleration at the particle
/// ([`FluidAtParticles::fluid_acceleration`]); dv/dt is estimated by a backward difference of the
/// particle velocity between consecutive calls, (v^n - v^(n-1)) / dt. The paper's eq 12 prints
/// -(rho_f V_p / 2)(Du/Dt - Dv/Dt); the physical added-mass force, used here, has the opposite
/// sign (it accelerates a particle in a fluid that accelerates past it).
///
/// State: the previous velocity of every particle, keyed by particle index (the caller orders the
/// particles by LIGGGHTS tag, so indices are stable). The buffer is sized once and reallocated
/// only when the particle count changes, in which case every dv/dt restarts at 0. dv/dt is also 0
/// on the first call and for a slot that was empty (radius 0) at the previous call. Every rank
/// holds every particle's velocity (the coupling gathers them), so a particle that has just moved
/// to this rank keeps its dv/dt: keyed by this rank's host cells, the first step after each
/// crossing of a processor face lost the -C_vm rho_f V_p dv/dt term, and `-np N` differed from
/// serial by that term for the particles that changed rank. Each
/// [`compute_forces`](super::compute_forces) call counts as one coupling step of length dt.
///
/// The reaction -F goes to the fluid explicitly
/// ([`ForceOutputs::exchange_explicit`](super::ForceOutputs)).
///
/// | Property | Description | Type | Required | Default |
/// |---|---|---|---|---|
/// | `coefficient` | C_vm, the virtual-mass coefficient (0.5 for a sphere) | scalar >= 0 | no | 0.5 |
#[derive(Debug, Clone, PartialEq)]
pub struct VirtualMass {
    coefficient: f64,
    previous: Vec<[f64; 3]>,
    has_previous: Vec<bool>,
}

impl Default for VirtualMass {
    fn default() -> Self {
        Self {
            coefficient: Self::DEFAULT_COEFFICIENT,
            previous: Vec::new(),
            has_previous: Vec::new(),
        }
    }
}

impl VirtualMass {
    /// C_vm of a sphere.
    pub const DEFAULT_COEFFICIENT: f64 = 0.5;

    /// # Errors
    /// [`CouplingError::OutOfRange`] (`coefficient`, the keyword of `virtualMassProps`) unless finite and `>= 0`.
    pub fn new(coefficient: f64) -> Result<Self> {
        if !(coefficient.is_finite() && coefficient >= 0.0) {
            return Err(CouplingError::OutOfRange {
                key: "coefficient",
                value: coefficient,
                valid: "[0, inf)",
            });
        }
        Ok(Self {
            coefficient,
            ..Self::default()
        })
    }

    /// C_vm.
    #[must_use]
    pub fn coefficient(&self) -> f64 {
        self.coefficient
    }

    /// Forgets the stored velocities: the next call uses dv/dt = 0.
    pub fn reset(&mut self) {
        self.has_previous.fill(false);
    }

    /// Sizes the state for `n` particles (allocates only if `n` changed; then resets).
    pub(crate) fn prepare(&mut self, n: usize) {
        if self.previous.len() != n {
            self.previous.clear();
            self.previous.resize(n, [0.0; 3]);
            self.has_previous.clear();
            self.has_previous.resize(n, false);
        }
    }

    /// Adds the force to `total` and `explicit` for the located particles. Call
    /// [`VirtualMass::prepare`] first and [`VirtualMass::commit`] after the step succeeded.
    pub(crate) fn add(
        &self,
        fluid: &FluidProperties,
        particles: &ParticleView,
        at: &FluidAtParticles,
        dt: f64,
        total: &mut [[f64; 3]],
        explicit: &mut [[f64; 3]],
    ) {
        for i in 0..particles.len() {
            if particles.cells[i] < 0 {
                continue;
            }
            let v = Vector3::from(particles.velocities[i]);
            let dv_dt = if self.has_previous[i] {
                (v - Vector3::from(self.previous[i])) / dt
            } else {
                Vector3::zeros()
            };
            let du_dt = Vector3::from(at.fluid_acceleration[i]);
            let f = self.coefficient * fluid.density * particles.volume(i) * (du_dt - dv_dt);
            add3(&mut total[i], f);
            add3(&mut explicit[i], f);
        }
    }

    /// Stores this step's velocities for the next dv/dt.
    pub(crate) fn commit(&mut self, particles: &ParticleView) {
        for i in 0..particles.len() {
            self.previous[i] = particles.velocities[i];
            self.has_previous[i] = particles.radii[i] > 0.0;
        }
    }
}
