//! `implicit`: drag handed to the fluid as Ksl (Us - U), other forces as an explicit source.

use nalgebra::Vector3;

use crate::error::{check_len, CouplingError, Result};
use crate::mesh::MeshView;
use crate::particles::ParticleView;

/// Totals of one [`exchange_fields`] call on this rank.
///
/// The drag on the particles, sum k_d (u - v), needs the fluid velocity u and is therefore not
/// known here; [`fluid_momentum_source`] gives its reaction once U is known.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExchangeReport {
    /// sum_p k_d,p over the located particles, kg/s (= sum_c Ksl_c V_c).
    pub total_drag_coefficient: f64,
    /// sum_p k_d,p v_p over the located particles, N (= sum_c Ksl_c Us_c V_c).
    pub drag_weighted_velocity: [f64; 3],
    /// sum_p of the explicit (non-drag) forces on the located particles, N
    /// (= -sum_c explicit_source_c V_c).
    pub explicit_on_particles: [f64; 3],
    /// Number of particles located on this rank.
    pub located: usize,
}

/// Assembles the cell fields of the fluid momentum exchange (paper eq 1-4, F_pf):
///
/// * `ksl`_c = sum_{p in c} k_d,p / V_c, kg/(m^3 s);
/// * `us`_c = sum_{p in c} k_d,p v_p / sum_{p in c} k_d,p, m/s (0 where sum k_d = 0);
/// * `explicit_source`_c = -sum_{p in c} F_explicit,p / V_c, N/m^3.
///
/// The fluid equation then carries the source Ksl (Us - U) + explicit_source (N/m^3), with the
/// Ksl U part treated implicitly; per cell its integral is minus the drag and explicit forces on
/// the particles of the cell when the particles see the cell value of U (cell-value
/// interpolation). Particles with `cell == -1` contribute nothing.
///
/// # Errors
/// [`CouplingError::LengthMismatch`] (per-particle inputs of length n_particles, outputs of
/// length n_cells), [`CouplingError::InvalidCell`], [`CouplingError::NonFinite`] or
/// [`CouplingError::InvalidValue`] (`drag_coefficient` < 0, a cell volume <= 0: the volumes are
/// re-checked on every call). Outputs are untouched on error, except for a result that
/// overflows ([`CouplingError::NonFinite`] naming `ksl`, `us`, `explicit_source` or
/// `exchange totals`, with the first offending cell as index), after which they hold unspecified
/// values.
pub fn exchange_fields(
    particles: &ParticleView,
    mesh: &MeshView,
    drag_coefficient: &[f64],
    exchange_explicit: &[[f64; 3]],
    ksl: &mut [f64],
    us: &mut [[f64; 3]],
    explicit_source: &mut [[f64; 3]],
) -> Result<ExchangeReport> {
    particles.check_lengths()?;
    mesh.check()?;
    let n = particles.len();
    let n_cells = mesh.n_cells();
    check_len("drag_coefficient", n, drag_coefficient.len())?;
    check_len("exchange_explicit", n, exchange_explicit.len())?;
    check_len("ksl", n_cells, ksl.len())?;
    check_len("us", n_cells, us.len())?;
    check_len("explicit_source", n_cells, explicit_source.len())?;
    for i in 0..n {
        if particles.host_cell(i, n_cells)?.is_none() {
            continue;
        }
        let k = drag_coefficient[i];
        if !k.is_finite() {
            return Err(CouplingError::NonFinite {
                what: "drag_coefficient",
                index: i,
            });
        }
        if k < 0.0 {
            return Err(CouplingError::InvalidValue {
                what: "drag_coefficient",
                index: i,
                value: k,
                valid: "[0, inf) kg/s",
            });
        }
        if !exchange_explicit[i].iter().all(|c| c.is_finite()) {
            return Err(CouplingError::NonFinite {
                what: "exchange_explicit",
                index: i,
            });
        }
    }

    ksl.fill(0.0);
    us.fill([0.0; 3]);
    explicit_source.fill([0.0; 3]);
    let mut report = ExchangeReport::default();
    let mut kv_total = Vector3::zeros();
    let mut explicit_total = Vector3::zeros();
    for i in 0..n {
        let Ok(Some(c)) = particles.host_cell(i, n_cells) else {
            continue;
        };
        let k = drag_coefficient[i];
        let kv = k * Vector3::from(particles.velocities[i]);
        let fe = Vector3::from(exchange_explicit[i]);
        ksl[c] += k;
        add_to(&mut us[c], kv);
        add_to(&mut explicit_source[c], fe);
        report.total_drag_coefficient += k;
        kv_total += kv;
        explicit_total += fe;
        report.located += 1;
    }
    // Finite inputs can still overflow (k / V_c, k v, the sums): no inf reaches the fluid
    // solver. Only an occupied cell can overflow; the first bad cell of each field is kept, and
    // the fields are reported in the order ksl, us, explicit_source.
    let finite = |x: &[f64; 3]| x.iter().all(|c| c.is_finite());
    let mut first_bad: [Option<usize>; 3] = [None; 3];
    for c in 0..n_cells {
        let k_sum = ksl[c];
        if k_sum == 0.0 && explicit_source[c] == [0.0; 3] {
            // No drag and no explicit force in the cell (most cells of most scenes): the values
            // the divisions below give, without their seven divisions. The sums started at +0
            // and a sum never becomes -0, so k_sum is +0 (0 / V_c = +0) and the explicit sum is
            // +0 (-(+0) / V_c = -0). Ksl and Us already hold those +0 (each k_d v_p is 0 v_p =
            // +-0; a velocity of a view assembled without its checks that is not finite makes
            // it NaN, and the totals check below returns the error), so only the explicit
            // source is written, which spares the stores to the other two fields.
            explicit_source[c] = [-0.0; 3];
            continue;
        }
        let v_c = mesh.cell_volumes[c];
        us[c] = if k_sum > 0.0 {
            (Vector3::from(us[c]) / k_sum).into()
        } else {
            [0.0; 3]
        };
        ksl[c] = k_sum / v_c;
        explicit_source[c] = (-Vector3::from(explicit_source[c]) / v_c).into();
        let ok = [
            ksl[c].is_finite(),
            finite(&us[c]),
            finite(&explicit_source[c]),
        ];
        for (bad, ok) in first_bad.iter_mut().zip(ok) {
            if !ok && bad.is_none() {
                *bad = Some(c);
            }
        }
    }
    report.drag_weighted_velocity = kv_total.into();
    report.explicit_on_particles = explicit_total.into();
    for (what, bad) in ["ksl", "us", "explicit_source"].into_iter().zip(first_bad) {
        if let Some(index) = bad {
            return Err(CouplingError::NonFinite { what, index });
        }
    }
    if !(report.total_drag_coefficient.is_finite()
        && finite(&report.drag_weighted_velocity)
        && finite(&report.explicit_on_particles))
    {
        return Err(CouplingError::NonFinite {
            what: "exchange totals",
            index: 0,
        });
    }
    Ok(report)
}

/// Total momentum source of the particles on the fluid, N:
/// sum_c V_c (Ksl_c (Us_c - U_c) + explicit_source_c), with U the interstitial fluid velocity
/// (m/s) per cell. With cell-value interpolation it equals minus the sum of the drag and explicit
/// forces on the particles (Newton's third law; checked in the tests).
///
/// # Errors
/// [`CouplingError::LengthMismatch`] unless every slice has n_cells entries,
/// [`CouplingError::NonFinite`] for a non-finite result, [`CouplingError::NonFinite`] /
/// [`CouplingError::InvalidValue`] for a cell volume that is not finite and `> 0` (re-checked on
/// every call).
pub fn fluid_momentum_source(
    mesh: &MeshView,
    ksl: &[f64],
    us: &[[f64; 3]],
    fluid_velocity: &[[f64; 3]],
    explicit_source: &[[f64; 3]],
) -> Result<[f64; 3]> {
    mesh.check()?;
    let n_cells = mesh.n_cells();
    check_len("ksl", n_cells, ksl.len())?;
    check_len("us", n_cells, us.len())?;
    check_len("fluid_velocity", n_cells, fluid_velocity.len())?;
    check_len("explicit_source", n_cells, explicit_source.len())?;
    let mut total = Vector3::zeros();
    for c in 0..n_cells {
        let slip = Vector3::from(us[c]) - Vector3::from(fluid_velocity[c]);
        total += mesh.cell_volumes[c] * (ksl[c] * slip + Vector3::from(explicit_source[c]));
    }
    if total.iter().all(|x| x.is_finite()) {
        Ok(total.into())
    } else {
        Err(CouplingError::NonFinite {
            what: "fluid momentum source",
            index: 0,
        })
    }
}

fn add_to(a: &mut [f64; 3], b: Vector3<f64>) {
    a[0] += b.x;
    a[1] += b.y;
    a[2] += b.z;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drag::{ErgunWenYu, FluidProperties};
    use crate::forces::{compute_forces, FluidAtParticles, ForceModel, ForceOutputs, VirtualMass};
    use crate::interpolation::{cell_value_scalar, cell_value_vector};
    use crate::test_util::SplitMix64;

    #[test]
    fn single_cell_fields_by_hand() {
        let centres = [[0.0; 3], [1.0, 0.0, 0.0]];
        let volumes = [2.0, 1.0];
        let mesh = MeshView::new(&centres, &volumes).unwrap();
        let pos = [[0.0; 3]; 3];
        let vel = [[1.0, 0.0, 0.0], [0.0, 3.0, 0.0], [9.0; 3]];
        let p = ParticleView::new(&pos, &vel, &[0.1; 3], &[0, 0, -1]).unwrap();
        let k = [1.0, 3.0, 5.0];
        let fe = [[0.0, 0.0, 2.0], [0.0, 0.0, 4.0], [1.0; 3]];
        let mut ksl = [9.0; 2];
        let mut us = [[9.0; 3]; 2];
        let mut ex = [[9.0; 3]; 2];
        let rep = exchange_fields(&p, &mesh, &k, &fe, &mut ksl, &mut us, &mut ex).unwrap();
        assert_eq!(ksl, [2.0, 0.0]); // (1 + 3) / 2
        assert_eq!(us, [[0.25, 2.25, 0.0], [0.0; 3]]); // (1*1, 3*3, 0) / 4
        assert_eq!(ex, [[0.0, 0.0, -3.0], [0.0; 3]]); // -(2 + 4) / 2
        assert_eq!(rep.located, 2);
        assert_eq!(rep.total_drag_coefficient, 4.0);
        assert_eq!(rep.drag_weighted_velocity, [1.0, 9.0, 0.0]);
        assert_eq!(rep.explicit_on_particles, [0.0, 0.0, 6.0]);
    }

    /// The cells without drag or explicit force skip the divisions and get their results to
    /// the bit (signed zeros included), next to cells whose particles have zero drag, -0 forces
    /// or forces that cancel.
    #[test]
    fn empty_cells_get_the_bits_of_the_divisions() {
        let mut rng = SplitMix64::new(11);
        let n_cells = 300;
        let centres = vec![[0.0; 3]; n_cells];
        let volumes: Vec<f64> = (0..n_cells).map(|_| rng.range(0.5, 2.0)).collect();
        let mesh = MeshView::new(&centres, &volumes).unwrap();
        let n = 200;
        let pos = vec![[0.0; 3]; n];
        let vel: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                [
                    rng.range(-1.0, 1.0),
                    -0.0,
                    if i % 3 == 0 { -1.0 } else { 0.5 },
                ]
            })
            .collect();
        let cells: Vec<i32> = (0..n)
            .map(|_| rng.below(n_cells as u64 / 3) as i32)
            .collect();
        let k: Vec<f64> = (0..n)
            .map(|i| match i % 4 {
                0 => 0.0,
                1 => -0.0,
                _ => rng.range(0.0, 2.0),
            })
            .collect();
        let fe: Vec<[f64; 3]> = (0..n)
            .map(|i| match i % 5 {
                0 => [-0.0, 0.0, -0.0],
                1 => [1.0, -2.0, 0.5],
                2 => [-1.0, 2.0, -0.5], // cancels case 1 where both meet
                _ => [0.0; 3],
            })
            .collect();
        let radii = vec![0.1; n];
        let p = ParticleView::new(&pos, &vel, &radii, &cells).unwrap();
        let (mut ksl, mut us, mut ex) = (
            vec![9.0; n_cells],
            vec![[9.0; 3]; n_cells],
            vec![[9.0; 3]; n_cells],
        );
        exchange_fields(&p, &mesh, &k, &fe, &mut ksl, &mut us, &mut ex).unwrap();
        // The fields by their definition, every cell divided.
        let (mut k_sum, mut kv, mut f) = (
            vec![0.0; n_cells],
            vec![[0.0; 3]; n_cells],
            vec![[0.0; 3]; n_cells],
        );
        for i in 0..n {
            let c = cells[i] as usize;
            k_sum[c] += k[i];
            for a in 0..3 {
                kv[c][a] += k[i] * vel[i][a];
                f[c][a] += fe[i][a];
            }
        }
        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let ksl_ref: Vec<f64> = (0..n_cells).map(|c| k_sum[c] / volumes[c]).collect();
        let us_ref: Vec<[f64; 3]> = (0..n_cells)
            .map(|c| {
                if k_sum[c] > 0.0 {
                    kv[c].map(|x| x / k_sum[c])
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        let ex_ref: Vec<[f64; 3]> = (0..n_cells)
            .map(|c| f[c].map(|x| -x / volumes[c]))
            .collect();
        assert_eq!(bits(&ksl), bits(&ksl_ref));
        assert_eq!(bits(us.as_flattened()), bits(us_ref.as_flattened()));
        assert_eq!(bits(ex.as_flattened()), bits(ex_ref.as_flattened()));
        // Every kind of cell is there: empty, occupied without drag, occupied with drag.
        let empty = (0..n_cells)
            .filter(|&c| !cells.contains(&(c as i32)))
            .count();
        let no_drag = (0..n_cells)
            .filter(|&c| cells.contains(&(c as i32)) && k_sum[c] == 0.0)
            .count();
        assert!(empty > 150 && no_drag > 0, "{empty} {no_drag}");
    }

    /// A view assembled without its checks may carry an infinite velocity: with zero drag its
    /// k_d v_p is NaN in a cell that skips the divisions, and the call fails instead of
    /// leaving that NaN for the fluid solver.
    #[test]
    fn an_infinite_velocity_without_drag_is_an_error() {
        let centres = [[0.0; 3]; 2];
        let mesh = MeshView::new(&centres, &[1.0, 1.0]).unwrap();
        let vel = [[f64::INFINITY, 0.0, 0.0], [1.0; 3]];
        let p = ParticleView {
            positions: &[[0.0; 3]; 2],
            velocities: &vel,
            radii: &[0.1; 2],
            cells: &[0, 1],
        };
        let (mut ksl, mut us, mut ex) = ([9.0; 2], [[9.0; 3]; 2], [[9.0; 3]; 2]);
        let (k, fe) = ([0.0, 2.0], [[0.0; 3]; 2]);
        let result = exchange_fields(&p, &mesh, &k, &fe, &mut ksl, &mut us, &mut ex);
        assert!(
            matches!(
                result,
                Err(CouplingError::NonFinite {
                    what: "exchange totals",
                    ..
                })
            ),
            "{result:?}"
        );
    }

    /// An overflow names the first bad cell of the first bad field, in the order ksl, us,
    /// explicit_source, whatever order the cells come in.
    #[test]
    fn an_overflow_names_the_first_field_then_its_first_cell() {
        let centres = [[0.0; 3]; 4];
        let volumes = [1.0, 1e-300, 1.0, 1e-300];
        let mesh = MeshView::new(&centres, &volumes).unwrap();
        let x = [[0.0; 3]; 2];
        let v = [[1.0; 3]; 2];
        let run = |k: [f64; 2], fe: [[f64; 3]; 2], cells: [i32; 2]| {
            let p = ParticleView::new(&x, &v, &[1e-3; 2], &cells).unwrap();
            let (mut ksl, mut us, mut ex) = ([0.0; 4], [[0.0; 3]; 4], [[0.0; 3]; 4]);
            match exchange_fields(&p, &mesh, &k, &fe, &mut ksl, &mut us, &mut ex) {
                Err(CouplingError::NonFinite { what, index }) => (what, index),
                other => panic!("{other:?}"),
            }
        };
        // Cell 1: explicit_source overflows; cell 3: ksl overflows. ksl is named first.
        assert_eq!(
            run([0.0, 1e10], [[1e10, 0.0, 0.0], [0.0; 3]], [1, 3]),
            ("ksl", 3)
        );
        assert_eq!(
            run([0.0, 0.0], [[0.0; 3], [1e10, 0.0, 0.0]], [1, 3]),
            ("explicit_source", 3)
        );
    }

    #[test]
    fn rejects_negative_drag_coefficient() {
        let centres = [[0.0; 3]];
        let mesh = MeshView::new(&centres, &[1.0]).unwrap();
        let pos = [[0.0; 3]];
        let p = ParticleView::new(&pos, &pos, &[0.1], &[0]).unwrap();
        let r = exchange_fields(
            &p,
            &mesh,
            &[-1.0],
            &[[0.0; 3]],
            &mut [0.0],
            &mut [[0.0; 3]],
            &mut [[0.0; 3]],
        );
        assert!(matches!(r, Err(CouplingError::InvalidValue { .. })));
        assert!(
            fluid_momentum_source(&mesh, &[0.0; 2], &[[0.0; 3]], &[[0.0; 3]], &[[0.0; 3]]).is_err()
        );
    }

    /// Newton's third law: fluid source == -(sum of drag + explicit forces on particles).
    #[test]
    fn fluid_source_balances_particle_forces() {
        let mut rng = SplitMix64::new(2023);
        for _trial in 0..20 {
            let n_cells = 1 + rng.below(40) as usize;
            let centres: Vec<[f64; 3]> = (0..n_cells).map(|_| rng.vec3(0.0, 1.0)).collect();
            let volumes: Vec<f64> = (0..n_cells).map(|_| rng.range(1e-6, 1e-5)).collect();
            let mesh = MeshView::new(&centres, &volumes).unwrap();
            let u_cell: Vec<[f64; 3]> = (0..n_cells).map(|_| rng.vec3(-1.0, 1.0)).collect();
            let alpha_cell: Vec<f64> = (0..n_cells).map(|_| rng.range(0.4, 1.0)).collect();
            let dudt_cell: Vec<[f64; 3]> = (0..n_cells).map(|_| rng.vec3(-5.0, 5.0)).collect();
            let n = rng.below(200) as usize;
            let pos: Vec<[f64; 3]> = (0..n).map(|_| rng.vec3(0.0, 1.0)).collect();
            let vel: Vec<[f64; 3]> = (0..n).map(|_| rng.vec3(-1.0, 1.0)).collect();
            let radii: Vec<f64> = (0..n).map(|_| rng.range(0.5e-3, 5e-3)).collect();
            let cells: Vec<i32> = (0..n)
                .map(|_| rng.below(n_cells as u64 + 1) as i32 - 1)
                .collect();
            let p = ParticleView::new(&pos, &vel, &radii, &cells).unwrap();

            let mut u = vec![[0.0; 3]; n];
            let mut alpha = vec![0.0; n];
            let mut dudt = vec![[0.0; 3]; n];
            cell_value_vector(&cells, &u_cell, &mut u).unwrap();
            cell_value_scalar(&cells, &alpha_cell, &mut alpha).unwrap();
            cell_value_vector(&cells, &dudt_cell, &mut dudt).unwrap();
            for (i, a) in alpha.iter_mut().enumerate() {
                if cells[i] < 0 {
                    *a = 1.0;
                }
            }
            let grad_p = vec![[0.0; 3]; n];
            let at = FluidAtParticles {
                velocity: &u,
                fluid_fraction: &alpha,
                pressure_gradient: &grad_p,
                fluid_acceleration: &dudt,
            };
            let fluid = FluidProperties::new(1000.0, 1e-6).unwrap();
            let mut models = [
                ForceModel::ErgunWenYuDrag(ErgunWenYu::default()),
                ForceModel::VirtualMass(VirtualMass::default()),
            ];
            let (mut total, mut drag, mut k, mut fe) = (
                vec![[0.0; 3]; n],
                vec![[0.0; 3]; n],
                vec![0.0; n],
                vec![[0.0; 3]; n],
            );
            let mut out = ForceOutputs {
                total: &mut total,
                drag: &mut drag,
                drag_coefficient: &mut k,
                exchange_explicit: &mut fe,
            };
            compute_forces(&mut models, &fluid, &p, &at, 1e-4, &mut out).unwrap();

            let mut ksl = vec![0.0; n_cells];
            let mut us = vec![[0.0; 3]; n_cells];
            let mut ex = vec![[0.0; 3]; n_cells];
            exchange_fields(&p, &mesh, &k, &fe, &mut ksl, &mut us, &mut ex).unwrap();
            let source = fluid_momentum_source(&mesh, &ksl, &us, &u_cell, &ex).unwrap();

            let mut on_particles = Vector3::zeros();
            let mut scale = 0.0_f64;
            for i in 0..n {
                let f = Vector3::from(drag[i]) + Vector3::from(fe[i]);
                on_particles += f;
                scale += f.norm();
            }
            let err = (Vector3::from(source) + on_particles).norm();
            assert!(
                err <= 1e-10 * scale.max(f64::MIN_POSITIVE),
                "error {err} vs scale {scale}"
            );
        }
    }
}
