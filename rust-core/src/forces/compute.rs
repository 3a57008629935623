//! Evaluation of a list of force models for all particles.

use nalgebra::Vector3;

use super::model::check_gravity;
use super::{archimedes, drag_force, pressure_gradient, ForceModel};
use crate::drag::FluidProperties;
use crate::error::{check_len, CouplingError, Result};
use crate::particles::ParticleView;

/// Fluid quantities interpolated to the particles, one entry per particle.
#[derive(Debug, Clone, Copy)]
pub struct FluidAtParticles<'a> {
    /// Interstitial fluid velocity u, m/s.
    pub velocity: &'a [[f64; 3]],
    /// Fluid fraction alpha_f, in (0, 1].
    pub fluid_fraction: &'a [f64],
    /// Gradient of the pressure with its hydrostatic part removed, grad(p - rho_f g.x), Pa/m;
    /// may be empty if no pressure-gradient model is used.
    pub pressure_gradient: &'a [[f64; 3]],
    /// Fluid acceleration Du/Dt, m/s^2; may be empty if no virtual-mass model is used.
    pub fluid_acceleration: &'a [[f64; 3]],
}

/// Caller-provided outputs, one entry per particle. All are overwritten.
#[derive(Debug)]
pub struct ForceOutputs<'a> {
    /// Total fluid force on each particle, N.
    pub total: &'a mut [[f64; 3]],
    /// Drag part of `total`, N.
    pub drag: &'a mut [[f64; 3]],
    /// Drag coefficient k_d, kg/s (drag = k_d (u - v)), for the implicit fluid side.
    pub drag_coefficient: &'a mut [f64],
    /// Non-drag forces whose reaction goes to the fluid explicitly, N: virtual mass only
    /// (pressure gradient and Archimedes are already in the model-A fluid equation).
    pub exchange_explicit: &'a mut [[f64; 3]],
}

/// Slack allowed above alpha_f = 1 for round-off in interpolated fluid fractions.
const ALPHA_SLACK: f64 = 1e-9;

/// Zeroes `out` and adds the force of every model in `models` to every located particle
/// (`cell != -1`); particles not on this rank get zero force.
///
/// `dt` (s) is the coupling time step, used by the virtual-mass dv/dt. All inputs are checked
/// before anything is written or any model state changes.
///
/// # Errors
/// [`CouplingError::OutOfRange`] (`dt`) unless `dt > 0`; [`CouplingError::LengthMismatch`] for
/// any slice of the wrong length (`pressure_gradient` may be empty without a pressure-gradient
/// model, `fluid_acceleration` without a virtual-mass model); [`CouplingError::InvalidValue`] for a located particle's fluid fraction outside
/// (0, 1]; [`CouplingError::NonFinite`] for NaN/Inf inputs or a force that overflows.
pub fn compute_forces(
    models: &mut [ForceModel],
    fluid: &FluidProperties,
    particles: &ParticleView,
    at: &FluidAtParticles,
    dt: f64,
    out: &mut ForceOutputs,
) -> Result<()> {
    validate(models, fluid, particles, at, dt, out)?;
    out.total.fill([0.0; 3]);
    out.drag.fill([0.0; 3]);
    out.drag_coefficient.fill(0.0);
    out.exchange_explicit.fill([0.0; 3]);
    for model in models.iter_mut() {
        match model {
            ForceModel::ErgunWenYuDrag(drag) => drag_force::add(drag, fluid, particles, at, out),
            ForceModel::PressureGradient => pressure_gradient::add(particles, at, out.total),
            ForceModel::Archimedes { gravity } => {
                archimedes::add(fluid, *gravity, particles, out.total);
            }
            ForceModel::VirtualMass(vm) => {
                vm.prepare(particles.len());
                vm.add(fluid, particles, at, dt, out.total, out.exchange_explicit);
            }
        }
    }
    if let Some(index) = out.total.iter().position(|f| !finite3(f)) {
        return Err(CouplingError::NonFinite {
            what: "total force",
            index,
        });
    }
    if let Some(index) = out.drag_coefficient.iter().position(|k| !k.is_finite()) {
        return Err(CouplingError::NonFinite {
            what: "drag_coefficient",
            index,
        });
    }
    for model in models.iter_mut() {
        if let ForceModel::VirtualMass(vm) = model {
            vm.commit(particles);
        }
    }
    Ok(())
}

fn validate(
    models: &[ForceModel],
    fluid: &FluidProperties,
    particles: &ParticleView,
    at: &FluidAtParticles,
    dt: f64,
    out: &ForceOutputs,
) -> Result<()> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(CouplingError::OutOfRange {
            key: "dt",
            value: dt,
            valid: "(0, inf) s",
        });
    }
    fluid.validate()?;
    particles.check_lengths()?;
    let n = particles.len();
    check_len("velocity", n, at.velocity.len())?;
    check_len("fluid_fraction", n, at.fluid_fraction.len())?;
    let needs_pressure_gradient = models
        .iter()
        .any(|m| matches!(m, ForceModel::PressureGradient));
    if needs_pressure_gradient || !at.pressure_gradient.is_empty() {
        check_len("pressure_gradient", n, at.pressure_gradient.len())?;
    }
    let needs_acceleration = models
        .iter()
        .any(|m| matches!(m, ForceModel::VirtualMass(_)));
    if needs_acceleration || !at.fluid_acceleration.is_empty() {
        check_len("fluid_acceleration", n, at.fluid_acceleration.len())?;
    }
    check_len("total", n, out.total.len())?;
    check_len("drag", n, out.drag.len())?;
    check_len("drag_coefficient", n, out.drag_coefficient.len())?;
    check_len("exchange_explicit", n, out.exchange_explicit.len())?;
    for model in models {
        if let ForceModel::Archimedes { gravity } = model {
            check_gravity(*gravity)?;
        }
    }
    for i in 0..n {
        if particles.cells[i] < 0 {
            continue;
        }
        let alpha = at.fluid_fraction[i];
        if !alpha.is_finite() {
            return Err(CouplingError::NonFinite {
                what: "fluid_fraction",
                index: i,
            });
        }
        if !(alpha > 0.0 && alpha <= 1.0 + ALPHA_SLACK) {
            return Err(CouplingError::InvalidValue {
                what: "fluid_fraction",
                index: i,
                value: alpha,
                valid: "(0, 1]",
            });
        }
        if !finite3(&at.velocity[i]) {
            return Err(CouplingError::NonFinite {
                what: "velocity",
                index: i,
            });
        }
        if needs_pressure_gradient && !finite3(&at.pressure_gradient[i]) {
            return Err(CouplingError::NonFinite {
                what: "pressure_gradient",
                index: i,
            });
        }
        if needs_acceleration && !finite3(&at.fluid_acceleration[i]) {
            return Err(CouplingError::NonFinite {
                what: "fluid_acceleration",
                index: i,
            });
        }
        if !finite3(&particles.velocities[i])
            || particles.radii[i].is_nan()
            || particles.radii[i] <= 0.0
        {
            // Only reachable for a view assembled field-by-field, bypassing ParticleView::new.
            return Err(CouplingError::InvalidValue {
                what: "radii",
                index: i,
                value: particles.radii[i],
                valid: "(0, inf) m with finite velocity",
            });
        }
    }
    Ok(())
}

fn finite3(v: &[f64; 3]) -> bool {
    v.iter().all(|c| c.is_finite())
}

/// `a += b`.
pub(crate) fn add3(a: &mut [f64; 3], b: Vector3<f64>) {
    a[0] += b.x;
    a[1] += b.y;
    a[2] += b.z;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drag::ErgunWenYu;
    use crate::forces::VirtualMass;
    use crate::test_util::rel_close;
    use std::f64::consts::PI;

    struct Case {
        pos: Vec<[f64; 3]>,
        vel: Vec<[f64; 3]>,
        radii: Vec<f64>,
        cells: Vec<i32>,
        u: Vec<[f64; 3]>,
        alpha: Vec<f64>,
        grad_p: Vec<[f64; 3]>,
        dudt: Vec<[f64; 3]>,
    }

    fn case() -> Case {
        Case {
            pos: vec![[0.0; 3]; 2],
            vel: vec![[0.0, 0.0, 0.1], [0.0; 3]],
            radii: vec![1e-3, 1e-3],
            cells: vec![0, -1],
            u: vec![[0.0, 0.0, 0.3], [0.0, 0.0, 0.3]],
            alpha: vec![0.9, 0.9],
            grad_p: vec![[0.0, 0.0, -100.0]; 2],
            dudt: vec![[0.0, 0.0, 2.0]; 2],
        }
    }

    struct Out {
        total: Vec<[f64; 3]>,
        drag: Vec<[f64; 3]>,
        k: Vec<f64>,
        expl: Vec<[f64; 3]>,
    }

    impl Out {
        fn new(n: usize) -> Self {
            Self {
                total: vec![[7.0; 3]; n],
                drag: vec![[7.0; 3]; n],
                k: vec![7.0; n],
                expl: vec![[7.0; 3]; n],
            }
        }
        fn view(&mut self) -> ForceOutputs<'_> {
            ForceOutputs {
                total: &mut self.total,
                drag: &mut self.drag,
                drag_coefficient: &mut self.k,
                exchange_explicit: &mut self.expl,
            }
        }
    }

    fn run(models: &mut [ForceModel], c: &Case, out: &mut Out, dt: f64) -> Result<()> {
        let fluid = FluidProperties::new(1000.0, 1e-6).unwrap();
        let p = ParticleView::new(&c.pos, &c.vel, &c.radii, &c.cells).unwrap();
        let at = FluidAtParticles {
            velocity: &c.u,
            fluid_fraction: &c.alpha,
            pressure_gradient: &c.grad_p,
            fluid_acceleration: &c.dudt,
        };
        compute_forces(models, &fluid, &p, &at, dt, &mut out.view())
    }

    #[test]
    fn sums_models_and_splits_outputs() {
        let c = case();
        let mut out = Out::new(2);
        let g = [0.0, 0.0, -9.81];
        let mut models = [
            ForceModel::ErgunWenYuDrag(ErgunWenYu::default()),
            ForceModel::PressureGradient,
            ForceModel::Archimedes { gravity: g },
        ];
        run(&mut models, &c, &mut out, 1e-4).unwrap();
        let fluid = FluidProperties::new(1000.0, 1e-6).unwrap();
        let vp = 4.0 / 3.0 * PI * 1e-9;
        let k = ErgunWenYu::default().coefficient(&fluid, 0.9, 2e-3, 0.2);
        assert!(rel_close(out.k[0], k, 1e-15));
        assert!(rel_close(out.drag[0][2], k * 0.2, 1e-15));
        // -V_p grad p = +100 V_p; Archimedes = +1000 * 9.81 V_p.
        let expect = k * 0.2 + 100.0 * vp + 9810.0 * vp;
        assert!(rel_close(out.total[0][2], expect, 1e-14));
        assert_eq!(out.total[0][0], 0.0);
        assert_eq!(out.expl[0], [0.0; 3]);
        // Off-rank particle: zero everything.
        assert_eq!(out.total[1], [0.0; 3]);
        assert_eq!(out.drag[1], [0.0; 3]);
        assert_eq!(out.k[1], 0.0);
    }

    #[test]
    fn virtual_mass_uses_previous_velocity() {
        let mut c = case();
        let mut out = Out::new(2);
        let mut models = [ForceModel::VirtualMass(VirtualMass::default())];
        let dt = 1e-3;
        let vp = 4.0 / 3.0 * PI * 1e-9;
        // First call: dv/dt = 0, F = 0.5 rho V_p Du/Dt.
        run(&mut models, &c, &mut out, dt).unwrap();
        assert!(rel_close(out.total[0][2], 0.5 * 1000.0 * vp * 2.0, 1e-14));
        assert_eq!(out.expl[0], out.total[0]);
        assert_eq!(out.drag[0], [0.0; 3]);
        // Second call: v rose by 0.001 m/s in 1 ms, dv/dt = 1 m/s2.
        c.vel[0][2] += 1e-3;
        run(&mut models, &c, &mut out, dt).unwrap();
        assert!(rel_close(
            out.total[0][2],
            0.5 * 1000.0 * vp * (2.0 - 1.0),
            1e-9
        ));
        // Particle count change resets the state (dv/dt = 0 again).
        let mut c3 = case();
        c3.pos.push([0.0; 3]);
        c3.vel.push([0.0; 3]);
        c3.radii.push(1e-3);
        c3.cells.push(0);
        c3.u.push([0.0; 3]);
        c3.alpha.push(1.0);
        c3.grad_p.push([0.0; 3]);
        c3.dudt.push([0.0; 3]);
        let mut out3 = Out::new(3);
        run(&mut models, &c3, &mut out3, dt).unwrap();
        assert!(rel_close(out3.total[0][2], 0.5 * 1000.0 * vp * 2.0, 1e-14));
    }

    /// Particle 1 is on another rank at the first call and moves to this one: its velocity was
    /// known here all along (every rank holds every particle's), so its dv/dt is that of serial.
    /// An empty slot (radius 0) filled at the second call starts from dv/dt = 0.
    #[test]
    fn a_particle_that_moves_to_this_rank_keeps_its_dv_dt() {
        let mut c = case();
        c.radii.push(0.0);
        for v in [&mut c.pos, &mut c.vel, &mut c.u, &mut c.grad_p] {
            v.push([0.0; 3]);
        }
        c.cells.push(-1);
        c.alpha.push(1.0);
        c.dudt.push([0.0, 0.0, 2.0]);
        let mut out = Out::new(3);
        let mut models = [ForceModel::VirtualMass(VirtualMass::default())];
        let dt = 1e-3;
        let vp = 4.0 / 3.0 * PI * 1e-9;
        run(&mut models, &c, &mut out, dt).unwrap();
        c.cells[1] = 0;
        c.vel[1][2] += 1e-3; // dv/dt = 1 m/s2
        c.cells[2] = 0;
        c.radii[2] = 1e-3;
        c.vel[2][2] = 0.5; // from an empty slot: no dv/dt
        run(&mut models, &c, &mut out, dt).unwrap();
        assert!(rel_close(
            out.total[1][2],
            0.5 * 1000.0 * vp * (2.0 - 1.0),
            1e-9
        ));
        assert!(rel_close(out.total[2][2], 0.5 * 1000.0 * vp * 2.0, 1e-14));
    }

    #[test]
    fn rejects_bad_inputs_without_touching_state() {
        let mut c = case();
        let mut out = Out::new(2);
        let mut models = [ForceModel::VirtualMass(VirtualMass::default())];
        assert!(matches!(
            run(&mut models, &c, &mut out, 0.0),
            Err(CouplingError::OutOfRange { key: "dt", .. })
        ));
        c.dudt.clear();
        assert!(matches!(
            run(&mut models, &c, &mut out, 1e-3),
            Err(CouplingError::LengthMismatch {
                what: "fluid_acceleration",
                ..
            })
        ));
        let mut c = case();
        c.alpha[0] = 0.0;
        assert!(matches!(
            run(&mut models, &c, &mut out, 1e-3),
            Err(CouplingError::InvalidValue {
                what: "fluid_fraction",
                index: 0,
                ..
            })
        ));
        // Off-rank particles are not checked.
        let mut c = case();
        c.alpha[1] = f64::NAN;
        c.u[0][1] = f64::INFINITY;
        assert!(matches!(
            run(&mut models, &c, &mut out, 1e-3),
            Err(CouplingError::NonFinite {
                what: "velocity",
                index: 0
            })
        ));
        assert_eq!(out.total[0], [7.0; 3], "outputs untouched on error");
        assert_eq!(
            models[0],
            ForceModel::VirtualMass(VirtualMass::default()),
            "state untouched on error"
        );
        // Without virtual mass the acceleration may be empty, without pressureGradient the
        // pressure gradient.
        let mut c = case();
        c.dudt.clear();
        let mut grad_only = [ForceModel::PressureGradient];
        assert!(run(&mut grad_only, &c, &mut out, 1e-3).is_ok());
        c.grad_p.clear();
        assert!(matches!(
            run(&mut grad_only, &c, &mut out, 1e-3),
            Err(CouplingError::LengthMismatch {
                what: "pressure_gradient",
                ..
            })
        ));
        let mut drag_only = [ForceModel::ErgunWenYuDrag(ErgunWenYu::default())];
        assert!(run(&mut drag_only, &c, &mut out, 1e-3).is_ok());
    }
}
