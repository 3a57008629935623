//! `ErgunWenYuDrag`: F = k_d (u - v).

use nalgebra::Vector3;

use super::compute::add3;
use super::{FluidAtParticles, ForceOutputs};
use crate::drag::{ErgunWenYu, FluidProperties};
use crate::particles::ParticleView;

/// Adds F_i = k_d,i (u_i - v_i) (N) to `total` and `drag`, and k_d,i (kg/s) to
/// `drag_coefficient`, for the located particles. u is the interstitial fluid velocity at the
/// particle, v the particle velocity, k_d from [`ErgunWenYu::coefficient`] with the fluid
/// fraction at the particle.
pub(crate) fn add(
    drag: &ErgunWenYu,
    fluid: &FluidProperties,
    particles: &ParticleView,
    at: &FluidAtParticles,
    out: &mut ForceOutputs,
) {
    for i in 0..particles.len() {
        if particles.cells[i] < 0 {
            continue;
        }
        let slip = Vector3::from(at.velocity[i]) - Vector3::from(particles.velocities[i]);
        let k = drag.coefficient(
            fluid,
            at.fluid_fraction[i],
            particles.diameter(i),
            slip.norm(),
        );
        let f = k * slip;
        add3(&mut out.total[i], f);
        add3(&mut out.drag[i], f);
        out.drag_coefficient[i] += k;
    }
}
