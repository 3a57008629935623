//! `Archimedes`: F = -rho_f V_p g.

use nalgebra::Vector3;

use super::compute::add3;
use crate::drag::FluidProperties;
use crate::particles::ParticleView;

/// Adds F_i = -rho_f V_p,i g (N) to `total` for the located particles; g in m/s^2.
///
/// This is the buoyancy of the hydrostatic pressure rho_f g.x that is removed from the pressure
/// whose gradient [`ForceModel::PressureGradient`](super::ForceModel) uses. With g = (0, 0, -9.81)
/// the force points up.
pub(crate) fn add(
    fluid: &FluidProperties,
    gravity: [f64; 3],
    particles: &ParticleView,
    total: &mut [[f64; 3]],
) {
    let g = Vector3::from(gravity);
    for (i, t) in total.iter_mut().enumerate() {
        if particles.cells[i] < 0 {
            continue;
        }
        add3(t, -fluid.density * particles.volume(i) * g);
    }
}
