//! Post-processing numbers of the paper (eq 21-23).
//!
//! The three formulas are here; the per-class partial sums of a coupling step are in
//! `class_statistics` and the axial profiles in `axial_profile`.

mod axial_profile;
mod class_statistics;

pub use axial_profile::{AxialBins, CELL_COLUMNS};
pub use class_statistics::{ClassStatistics, ClassSums};

use nalgebra::Vector3;

use crate::error::{check_len, check_open, CouplingError, Result};

/// Buoyant weight of a particle, (rho_p - rho_f) V g, N.
///
/// `rho_p`, `rho_f` in kg/m^3, `volume` in m^3, `g` = |g| in m/s^2. Negative for a particle
/// lighter than the fluid.
#[must_use]
pub fn buoyant_weight(rho_p: f64, rho_f: f64, volume: f64, g: f64) -> f64 {
    (rho_p - rho_f) * volume * g
}

/// Dimensionless force ratio of paper eq 21-22 over the selected particles:
///
/// sigma = mean_p |f_p| / mean_p ((rho_p - rho_f) V_p g)
///       = sum_p |f_p| / sum_p ((rho_p - rho_f) V_p g),
///
/// with f_p (N) the fluid force (sigma_pf, eq 21) or the contact force (sigma_col, eq 22) on
/// particle p, V_p (m^3), densities in kg/m^3 and g = |g| (m/s^2). The paper prints the
/// denominator without g but calls it the buoyant weight; we include g so that sigma is
/// dimensionless.
///
/// `selected[p]` picks the particles counted (e.g. one size class); all slices have one entry
/// per particle.
///
/// # Errors
/// [`CouplingError::LengthMismatch`], [`CouplingError::EmptySelection`] if nothing is selected,
/// [`CouplingError::InvalidValue`] if a selected particle has `rho_p <= rho_f`, V_p <= 0 or
/// non-finite data, [`CouplingError::OutOfRange`] for `rho_f` or `g` not positive.
pub fn sigma(
    forces: &[[f64; 3]],
    volumes: &[f64],
    rho_p: &[f64],
    rho_f: f64,
    g: f64,
    selected: &[bool],
) -> Result<f64> {
    let n = forces.len();
    check_len("volumes", n, volumes.len())?;
    check_len("rho_p", n, rho_p.len())?;
    check_len("selected", n, selected.len())?;
    check_open("rho_f", rho_f, 0.0, f64::INFINITY, "(0, inf) kg/m3")?;
    check_open("g", g, 0.0, f64::INFINITY, "(0, inf) m/s2")?;
    let mut force_sum = 0.0;
    let mut weight_sum = 0.0;
    let mut count = 0usize;
    for i in (0..n).filter(|&i| selected[i]) {
        if !(rho_p[i].is_finite() && rho_p[i] > rho_f) {
            return Err(CouplingError::InvalidValue {
                what: "rho_p",
                index: i,
                value: rho_p[i],
                valid: "(rho_f, inf) kg/m3",
            });
        }
        if !(volumes[i].is_finite() && volumes[i] > 0.0) {
            return Err(CouplingError::InvalidValue {
                what: "volumes",
                index: i,
                value: volumes[i],
                valid: "(0, inf) m3",
            });
        }
        let f = Vector3::from(forces[i]);
        if !f.iter().all(|c| c.is_finite()) {
            return Err(CouplingError::NonFinite {
                what: "forces",
                index: i,
            });
        }
        force_sum += f.norm();
        weight_sum += buoyant_weight(rho_p[i], rho_f, volumes[i], g);
        count += 1;
    }
    if count == 0 {
        return Err(CouplingError::EmptySelection { what: "sigma" });
    }
    Ok(force_sum / weight_sum)
}

/// Particle relaxation time of paper eq 23, s:
///
/// t_p = sqrt(2 s^2 d / ((s - 1) g)),  s = rho_p / rho_f,
///
/// with d the particle diameter (m) and g = |g| (m/s^2). Time is reported as t / t_p.
///
/// # Errors
/// [`CouplingError::OutOfRange`] unless `rho_p > rho_f > 0`, `d > 0`, `g > 0`, all finite.
pub fn relaxation_time(rho_p: f64, rho_f: f64, d: f64, g: f64) -> Result<f64> {
    check_open("rho_f", rho_f, 0.0, f64::INFINITY, "(0, inf) kg/m3")?;
    check_open("rho_p", rho_p, rho_f, f64::INFINITY, "(rho_f, inf) kg/m3")?;
    check_open("d", d, 0.0, f64::INFINITY, "(0, inf) m")?;
    check_open("g", g, 0.0, f64::INFINITY, "(0, inf) m/s2")?;
    let s = rho_p / rho_f;
    Ok((2.0 * s * s * d / ((s - 1.0) * g)).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::rel_close;

    #[test]
    fn relaxation_time_by_hand() {
        // s = 2, d = 5 mm: sqrt(2 * 4 * 0.005 / 9.81) = sqrt(0.004077472) = 0.0638551 s.
        let t = relaxation_time(2000.0, 1000.0, 5e-3, 9.81).unwrap();
        assert!(rel_close(t, 0.063_855_09, 1e-6), "{t}");
        assert!(relaxation_time(1000.0, 1000.0, 5e-3, 9.81).is_err());
        assert!(relaxation_time(2000.0, 1000.0, 0.0, 9.81).is_err());
        assert!(relaxation_time(2000.0, 1000.0, 5e-3, f64::NAN).is_err());
    }

    #[test]
    fn sigma_by_hand() {
        // Two selected particles: |f| = 5 and 1, buoyant weights 1000*1e-3*10 = 10 and 20.
        let forces = [[3.0, 4.0, 0.0], [0.0, 0.0, -1.0], [100.0, 0.0, 0.0]];
        let volumes = [1e-3, 2e-3, 1.0];
        let rho_p = [2000.0, 2000.0, 2000.0];
        let s = sigma(
            &forces,
            &volumes,
            &rho_p,
            1000.0,
            10.0,
            &[true, true, false],
        )
        .unwrap();
        assert!(rel_close(s, 6.0 / 30.0, 1e-15));
        assert_eq!(buoyant_weight(2000.0, 1000.0, 1e-3, 10.0), 10.0);
    }

    #[test]
    fn sigma_errors_instead_of_nan() {
        let f = [[1.0; 3]];
        assert_eq!(
            sigma(&f, &[1.0], &[2000.0], 1000.0, 9.81, &[false]),
            Err(CouplingError::EmptySelection { what: "sigma" })
        );
        assert!(matches!(
            sigma(&f, &[1.0], &[1000.0], 1000.0, 9.81, &[true]),
            Err(CouplingError::InvalidValue { what: "rho_p", .. })
        ));
        assert!(matches!(
            sigma(&f, &[1.0, 1.0], &[2000.0], 1000.0, 9.81, &[true]),
            Err(CouplingError::LengthMismatch { .. })
        ));
    }
}
