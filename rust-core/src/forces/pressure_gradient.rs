//! `pressureGradient`: F = -V_p grad p (paper eq 11).

use nalgebra::Vector3;

use super::compute::add3;
use super::FluidAtParticles;
use crate::particles::ParticleView;

/// Adds F_i = -V_p,i (grad p)_i (N) to `total` for the located particles.
///
/// grad p (Pa/m) is the gradient of the pressure with its hydrostatic part removed,
/// p - rho_f g.x; the buoyancy of that part is [`ForceModel::Archimedes`](super::ForceModel).
/// Its reaction is already in the model-A fluid equation (-alpha_f grad p), so nothing goes to
/// the explicit exchange.
pub(crate) fn add(particles: &ParticleView, at: &FluidAtParticles, total: &mut [[f64; 3]]) {
    for (i, t) in total.iter_mut().enumerate() {
        if particles.cells[i] < 0 {
            continue;
        }
        let grad_p = Vector3::from(at.pressure_gradient[i]);
        add3(t, -particles.volume(i) * grad_p);
    }
}
