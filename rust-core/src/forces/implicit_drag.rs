//! The hand-over for a DEM that evaluates the drag itself at every DEM step.
//!
//! LIGGGHTS' `fix couple/cfd/force/implicit` adds F = K (u_K - v) with the particle velocity v
//! of the current DEM step, plus the other fluid forces as a constant `dragforce`. Handing
//! the drag over as a constant force instead (forward Euler over the coupling interval) makes
//! the slip obey w^{n+1} = w^n (1 - dt/tau_d) with tau_d = m_p / k_d, which diverges for a
//! CFD step dt > 2 tau_d (docs/robustness.md, finding 1).
//!
//! Two linearisations of the fluid force in v are offered ([`ImplicitDrag`]). Both give the
//! computed total force at the velocity of the coupling instant; they differ in how the force
//! follows v until the next coupling step.

use crate::error::{check_len, CouplingError, Result};

/// How the fluid force on a particle is made to follow its velocity between coupling steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImplicitDrag {
    /// K = k_d, u_K = u: the drag of the particle alone, the fluid held fixed (CFDEM's
    /// implicit force). Stable for one particle at any CFD step; not for a dense bed moving
    /// as a whole, where continuity makes the fluid counter-flow (u = (U_m - alpha_s v) /
    /// alpha_f) and the particles chase a fluid velocity that is a step old.
    Particle,
    /// K = k_d / alpha_f^a, u_K = U_m = alpha_f u + alpha_s v^n: the force of a bed moving as a
    /// whole, where continuity makes the fluid counter-flow and, with the pressure-gradient
    /// force (a = 2; a = 1 without it), the pressure follow the drag. This stabilises that
    /// mode for any CFD step, and reduces to [`ImplicitDrag::Particle`] at alpha_f = 1.
    Mixture {
        /// true if the pressure-gradient force is among the force models (a = 2).
        with_pressure_gradient: bool,
    },
}

/// Inputs of [`split_for_implicit_drag`], one entry per particle.
#[derive(Debug, Clone, Copy)]
pub struct DragLinearisation<'a> {
    /// Drag part of the total force, N.
    pub drag: &'a [[f64; 3]],
    /// Drag coefficient k_d, kg/s (drag = k_d (u - v)).
    pub drag_coefficient: &'a [f64],
    /// Fluid fraction at the particle, (0, 1] (ignored where k_d = 0).
    pub fluid_fraction: &'a [f64],
    /// Particle velocity of the coupling instant v^n, m/s.
    pub velocity: &'a [[f64; 3]],
}

/// Turns the total fluid force into the parts `fix couple/cfd/force/implicit` expects.
///
/// On entry `fluid_velocity` holds u at each particle (m/s). On return `ksl[i]` (kg/s) holds
/// K, `fluid_velocity[i]` u_K and `force[i]` (N) the total less K (u_K - v^n), so that
/// `force + ksl (fluid_velocity - v)` equals the total again at v = v^n. Where k_d = 0 (no
/// drag, or a particle not on this rank) K = 0 and `force`, `fluid_velocity` keep their values.
///
/// # Errors
/// [`CouplingError::LengthMismatch`] unless all slices have one entry per particle;
/// [`CouplingError::NonFinite`] for a non-finite drag coefficient;
/// [`CouplingError::InvalidValue`] for a fluid fraction outside (0, 1] where k_d > 0.
/// Nothing is written then.
pub fn split_for_implicit_drag(
    mode: ImplicitDrag,
    inputs: &DragLinearisation,
    force: &mut [[f64; 3]],
    fluid_velocity: &mut [[f64; 3]],
    ksl: &mut [f64],
) -> Result<()> {
    let n = force.len();
    check_len("drag", n, inputs.drag.len())?;
    check_len("drag_coefficient", n, inputs.drag_coefficient.len())?;
    check_len("fluid_fraction", n, inputs.fluid_fraction.len())?;
    check_len("velocity", n, inputs.velocity.len())?;
    check_len("fluid_velocity", n, fluid_velocity.len())?;
    check_len("ksl", n, ksl.len())?;
    for (index, &k) in inputs.drag_coefficient.iter().enumerate() {
        if !k.is_finite() {
            return Err(CouplingError::NonFinite {
                what: "drag_coefficient",
                index,
            });
        }
        let alpha = inputs.fluid_fraction[index];
        if k > 0.0 && !(alpha > 0.0 && alpha <= 1.0 + 1e-9) {
            return Err(CouplingError::InvalidValue {
                what: "fluid_fraction",
                index,
                value: alpha,
                valid: "(0, 1]",
            });
        }
    }
    for i in 0..n {
        let k = inputs.drag_coefficient[i];
        if k == 0.0 {
            ksl[i] = 0.0;
            continue;
        }
        match mode {
            ImplicitDrag::Particle => {
                for (f, d) in force[i].iter_mut().zip(&inputs.drag[i]) {
                    *f -= d;
                }
                ksl[i] = k;
            }
            ImplicitDrag::Mixture {
                with_pressure_gradient,
            } => {
                let alpha = inputs.fluid_fraction[i].min(1.0);
                let exponent = if with_pressure_gradient { 2 } else { 1 };
                let k_mixture = k / alpha.powi(exponent);
                let v = inputs.velocity[i];
                for c in 0..3 {
                    let mixture = alpha * fluid_velocity[i][c] + (1.0 - alpha) * v[c];
                    force[i][c] -= k_mixture * (mixture - v[c]);
                    fluid_velocity[i][c] = mixture;
                }
                ksl[i] = k_mixture;
            }
        }
    }
    Ok(())
}

/// The inverse of [`split_for_implicit_drag`]: the total fluid force F = f + K (u_K - v) that
/// `fix couple/cfd/force/implicit` applies at the particle velocity `velocity` (m/s), from its
/// arrays `force` (f, N), `ksl` (K, kg/s) and `fluid_velocity` (u_K, m/s), into `total` (N).
/// A continued run reads these arrays from the DEM restart and so recovers the force of the
/// coupling step the uninterrupted run had computed there.
///
/// # Errors
/// [`CouplingError::LengthMismatch`] unless all slices have one entry per particle;
/// [`CouplingError::NonFinite`] if a result is not finite. `total` is written only on success.
pub fn total_of_implicit_split(
    force: &[[f64; 3]],
    ksl: &[f64],
    fluid_velocity: &[[f64; 3]],
    velocity: &[[f64; 3]],
    total: &mut [[f64; 3]],
) -> Result<()> {
    let n = total.len();
    check_len("force", n, force.len())?;
    check_len("ksl", n, ksl.len())?;
    check_len("fluid_velocity", n, fluid_velocity.len())?;
    check_len("velocity", n, velocity.len())?;
    let at = |i: usize, d: usize| force[i][d] + ksl[i] * (fluid_velocity[i][d] - velocity[i][d]);
    if let Some(index) = (0..n).find(|&i| (0..3).any(|d| !at(i, d).is_finite())) {
        return Err(CouplingError::NonFinite {
            what: "total of the implicit split",
            index,
        });
    }
    for (i, t) in total.iter_mut().enumerate() {
        *t = [at(i, 0), at(i, 1), at(i, 2)];
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const U: [[f64; 3]; 3] = [[0.1, -0.2, 0.5], [0.0, 0.0, 1.0], [0.3, 0.3, 0.3]];
    const V: [[f64; 3]; 3] = [[0.0, 0.1, -0.3], [0.2, 0.0, 0.4], [0.0, 0.0, 0.0]];
    const KD: [f64; 3] = [2.5e-3, 7.0e-4, 0.0];
    const ALPHA: [f64; 3] = [0.45, 1.0, 0.6];
    const OTHER: [[f64; 3]; 3] = [[0.0, 0.0, 3.0e-4], [1.0e-5, -2.0e-5, 0.0], [0.0, 0.0, 1e-4]];

    fn drag() -> Vec<[f64; 3]> {
        (0..3)
            .map(|i| std::array::from_fn(|c| KD[i] * (U[i][c] - V[i][c])))
            .collect()
    }

    /// Total, force, fluid velocity and K after a split of the test particles.
    type Split = (Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<[f64; 3]>, [f64; 3]);

    fn split(mode: ImplicitDrag) -> Split {
        let drag = drag();
        let total: Vec<[f64; 3]> = (0..3)
            .map(|i| std::array::from_fn(|c| drag[i][c] + OTHER[i][c]))
            .collect();
        let mut force = total.clone();
        let mut fluid_velocity = U.to_vec();
        let mut ksl = [9.0; 3];
        let inputs = DragLinearisation {
            drag: &drag,
            drag_coefficient: &KD,
            fluid_fraction: &ALPHA,
            velocity: &V,
        };
        split_for_implicit_drag(mode, &inputs, &mut force, &mut fluid_velocity, &mut ksl).unwrap();
        (total, force, fluid_velocity, ksl)
    }

    fn assert_total_recovered(
        total: &[[f64; 3]],
        force: &[[f64; 3]],
        fluid_velocity: &[[f64; 3]],
        ksl: &[f64; 3],
    ) {
        for i in 0..3 {
            for c in 0..3 {
                let again = force[i][c] + ksl[i] * (fluid_velocity[i][c] - V[i][c]);
                assert!((again - total[i][c]).abs() <= 1e-15, "{i} {c}");
            }
        }
    }

    #[test]
    fn particle_mode_hands_over_k_d_and_the_force_less_the_drag() {
        let (total, force, fluid_velocity, ksl) = split(ImplicitDrag::Particle);
        assert_eq!(ksl, KD);
        assert_eq!(fluid_velocity, U.to_vec());
        for i in 0..3 {
            for c in 0..3 {
                assert!((force[i][c] - OTHER[i][c]).abs() <= 1e-15);
            }
        }
        assert_total_recovered(&total, &force, &fluid_velocity, &ksl);
    }

    #[test]
    fn mixture_mode_recovers_the_total_at_the_coupling_velocity() {
        for with_pressure_gradient in [false, true] {
            let mode = ImplicitDrag::Mixture {
                with_pressure_gradient,
            };
            let (total, force, fluid_velocity, ksl) = split(mode);
            let a = if with_pressure_gradient { 2 } else { 1 };
            assert!((ksl[0] - KD[0] / 0.45f64.powi(a)).abs() <= 1e-18);
            // alpha_f = 1: the particle's own drag and fluid velocity.
            assert_eq!(ksl[1], KD[1]);
            assert_eq!(fluid_velocity[1], U[1]);
            // No drag: nothing changes.
            assert_eq!((ksl[2], fluid_velocity[2], force[2]), (0.0, U[2], total[2]));
            let mixture_z = 0.45 * U[0][2] + 0.55 * V[0][2];
            assert!((fluid_velocity[0][2] - mixture_z).abs() <= 1e-15);
            assert_total_recovered(&total, &force, &fluid_velocity, &ksl);
        }
    }

    /// The collective mode of a dense bed (alpha_f 0.4) after a CFD step much longer than the
    /// response time: the particles relax fully to the linearised force's equilibrium, and
    /// continuity sets the fluid's counter-flow. Particle mode amplifies the perturbation by
    /// (alpha_s / alpha_f)(1 + 1 / alpha_f) = 5.25 per step; mixture mode removes it.
    #[test]
    fn mixture_mode_damps_the_collective_mode_of_a_dense_bed() {
        let alpha = 0.4;
        let alpha_s = 1.0 - alpha;
        let k = 1.0;
        let step = |mode: ImplicitDrag, v: f64| {
            // Continuity at zero mixture flux: u = -(alpha_s / alpha_f) v; model-A pressure
            // force on the particle (alpha_s / alpha_f) k (u - v).
            let u = -alpha_s / alpha * v;
            let drag = k * (u - v);
            let total = drag + alpha_s / alpha * drag;
            let mut force = [[0.0, 0.0, total]];
            let mut fluid_velocity = [[0.0, 0.0, u]];
            let mut ksl = [0.0];
            let inputs = DragLinearisation {
                drag: &[[0.0, 0.0, drag]],
                drag_coefficient: &[k],
                fluid_fraction: &[alpha],
                velocity: &[[0.0, 0.0, v]],
            };
            split_for_implicit_drag(mode, &inputs, &mut force, &mut fluid_velocity, &mut ksl)
                .unwrap();
            // Full relaxation: force[0] + ksl (uK - v_new) = 0.
            fluid_velocity[0][2] + force[0][2] / ksl[0]
        };
        let particle = step(ImplicitDrag::Particle, 1.0);
        assert!((particle.abs() - alpha_s / alpha * (1.0 + 1.0 / alpha)).abs() < 1e-12);
        let mixture = step(
            ImplicitDrag::Mixture {
                with_pressure_gradient: true,
            },
            1.0,
        );
        assert!(mixture.abs() < 1e-12, "{mixture}");
    }

    #[test]
    fn bad_input_leaves_everything_untouched() {
        let mut force = [[1.0, 2.0, 3.0]];
        let mut fluid_velocity = [[4.0, 5.0, 6.0]];
        let mut ksl = [9.0];
        let mut run = |drag: &[[f64; 3]], kd: &[f64], alpha: &[f64]| {
            let inputs = DragLinearisation {
                drag,
                drag_coefficient: kd,
                fluid_fraction: alpha,
                velocity: &[[0.0; 3]],
            };
            let mode = ImplicitDrag::Mixture {
                with_pressure_gradient: true,
            };
            split_for_implicit_drag(mode, &inputs, &mut force, &mut fluid_velocity, &mut ksl)
        };
        assert!(matches!(
            run(&[], &[1.0], &[0.5]),
            Err(CouplingError::LengthMismatch { .. })
        ));
        assert!(matches!(
            run(&[[1.0; 3]], &[f64::NAN], &[0.5]),
            Err(CouplingError::NonFinite { .. })
        ));
        assert!(matches!(
            run(&[[1.0; 3]], &[1.0], &[0.0]),
            Err(CouplingError::InvalidValue { .. })
        ));
        assert_eq!(force, [[1.0, 2.0, 3.0]]);
        assert_eq!(fluid_velocity, [[4.0, 5.0, 6.0]]);
        assert_eq!(ksl, [9.0]);
    }

    #[test]
    fn the_total_of_the_split_is_the_force_it_was_split_from() {
        // Split a force with both linearisations, then recover it at v^n. The drag part is
        // k_d (u - v) of the fluid velocity below; the second particle has no drag.
        let (k, u) = (2e-3, [0.1, 0.0, 0.4]);
        let velocity = [[0.01, 0.02, -0.3], [0.0, 0.0, 0.1]];
        let drag = [
            [
                k * (u[0] - velocity[0][0]),
                k * (u[1] - velocity[0][1]),
                k * (u[2] - velocity[0][2]),
            ],
            [0.0; 3],
        ];
        let total_in = [[0.5, -0.1, 2.0], [0.0, 0.0, -0.4]];
        for mode in [
            ImplicitDrag::Particle,
            ImplicitDrag::Mixture {
                with_pressure_gradient: true,
            },
        ] {
            let mut force = total_in;
            let mut fluid_velocity = [u, [0.0; 3]];
            let mut ksl = [0.0; 2];
            split_for_implicit_drag(
                mode,
                &DragLinearisation {
                    drag: &drag,
                    drag_coefficient: &[k, 0.0],
                    fluid_fraction: &[0.6, 1.0],
                    velocity: &velocity,
                },
                &mut force,
                &mut fluid_velocity,
                &mut ksl,
            )
            .unwrap();
            let mut total = [[f64::NAN; 3]; 2];
            total_of_implicit_split(&force, &ksl, &fluid_velocity, &velocity, &mut total).unwrap();
            for (got, want) in total.iter().zip(&total_in) {
                for d in 0..3 {
                    assert!((got[d] - want[d]).abs() < 1e-15, "{mode:?}: {total:?}");
                }
            }
        }
    }
}
