//! Per-step statistics per particle size class: the partial sums behind sigma_pf (eq 21),
//! sigma_col (eq 22), the mean axial velocity and the front and rear of each group.
//!
//! A rank sums over the particles it holds; the caller adds the sums over the ranks
//! ([`ClassSums`] is plain data) and finishes with [`ClassSums::sigma_fluid`] and friends.

use nalgebra::Vector3;

use super::buoyant_weight;
use crate::error::{check_finite, check_len, check_open, CouplingError, Result};
use crate::particles::ParticleView;

/// Sums over the particles of one size class on one rank (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassSums {
    /// Particles counted.
    pub count: f64,
    /// sum |f_pf|, N: the fluid force less the hydrostatic buoyancy.
    pub fluid_force: f64,
    /// sum |f_c|, N: the contact force (wall and particle contacts) averaged over the last CFD step.
    pub contact_force: f64,
    /// sum over the particles of mean_DEM |f_c|, N: each particle's contact force magnitude
    /// sampled at every DEM step of the last CFD step and averaged (LIGGGHTS fix
    /// contactForceDem). At least the step average's magnitude up to the drag treatment; 0 when
    /// the DEM does not export it.
    pub contact_force_dem: f64,
    /// sum (rho_p - rho_f) V_p |g|, N.
    pub buoyant_weight: f64,
    /// sum v . e, m/s, with e the unit flow axis (against gravity).
    pub axial_velocity: f64,
    /// max x . e over the class, m (the front); -inf when empty.
    pub front: f64,
    /// min x . e over the class, m (the rear); +inf when empty.
    pub rear: f64,
}

impl Default for ClassSums {
    fn default() -> Self {
        Self {
            count: 0.0,
            fluid_force: 0.0,
            contact_force: 0.0,
            contact_force_dem: 0.0,
            buoyant_weight: 0.0,
            axial_velocity: 0.0,
            front: f64::NEG_INFINITY,
            rear: f64::INFINITY,
        }
    }
}

impl ClassSums {
    /// sigma_pf = mean |f_pf| / mean buoyant weight (eq 21); 0 for an empty class.
    #[must_use]
    pub fn sigma_fluid(&self) -> f64 {
        ratio(self.fluid_force, self.buoyant_weight)
    }

    /// sigma_col = mean |f_c| / mean buoyant weight (eq 22); 0 for an empty class.
    #[must_use]
    pub fn sigma_contact(&self) -> f64 {
        ratio(self.contact_force, self.buoyant_weight)
    }

    /// sigma_col (eq 22) with |f_c| sampled at every DEM step: mean over the particles of
    /// mean_DEM |f_c| / mean buoyant weight; 0 for an empty class or without the DEM values.
    #[must_use]
    pub fn sigma_contact_dem(&self) -> f64 {
        ratio(self.contact_force_dem, self.buoyant_weight)
    }

    /// Mean axial particle velocity, m/s; 0 for an empty class.
    #[must_use]
    pub fn mean_axial_velocity(&self) -> f64 {
        ratio(self.axial_velocity, self.count)
    }
}

fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 {
        a / b
    } else {
        0.0
    }
}

/// Size classes and the state (last particle velocities) needed for the contact force.
///
/// The contact force on particle i over the last CFD step of length dt is what its momentum
/// change leaves after gravity and the fluid force that acted during that step:
/// f_c = m (v_new - v_old) / dt - m g - F_fluid,old. This is LIGGGHTS' contact force averaged over
/// the `couplingInterval` DEM steps, obtained without a per-contact compute.
///
/// Keys (`diagnostics` in `couplingProperties`): `classDiameters` (m; each particle belongs to
/// the class of nearest diameter), `particleDensity` (kg/m^3).
#[derive(Debug, Clone)]
pub struct ClassStatistics {
    class_diameters: Vec<f64>,
    particle_density: f64,
    fluid_density: f64,
    gravity: Vector3<f64>,
    previous_velocity: Vec<[f64; 3]>,
    previous_force: Vec<[f64; 3]>,
    have_previous: bool,
}

impl ClassStatistics {
    /// # Errors
    /// [`CouplingError::OutOfRange`] for a non-positive diameter, densities not positive or
    /// `particleDensity <= rho_f`, or zero / non-finite gravity.
    pub fn new(
        class_diameters: &[f64],
        particle_density: f64,
        fluid_density: f64,
        gravity: [f64; 3],
    ) -> Result<Self> {
        if class_diameters.is_empty() {
            return Err(CouplingError::OutOfRange {
                key: "classDiameters",
                value: 0.0,
                valid: "at least one diameter > 0 m",
            });
        }
        for &d in class_diameters {
            check_open("classDiameters", d, 0.0, f64::INFINITY, "(0, inf) m")?;
        }
        check_open("rho", fluid_density, 0.0, f64::INFINITY, "(0, inf) kg/m3")?;
        check_open(
            "particleDensity",
            particle_density,
            fluid_density,
            f64::INFINITY,
            "(rho_f, inf) kg/m3",
        )?;
        let g = Vector3::from(gravity);
        if !(g.iter().all(|c| c.is_finite()) && g.norm() > 0.0) {
            return Err(CouplingError::OutOfRange {
                key: "g",
                value: g.norm(),
                valid: "finite and non-zero m/s2",
            });
        }
        Ok(Self {
            class_diameters: class_diameters.to_vec(),
            particle_density,
            fluid_density,
            gravity: g,
            previous_velocity: Vec::new(),
            previous_force: Vec::new(),
            have_previous: false,
        })
    }

    /// Number of size classes.
    #[must_use]
    pub fn n_classes(&self) -> usize {
        self.class_diameters.len()
    }

    /// Class of a particle of diameter `d`: the nearest class diameter (ties: the smaller).
    #[must_use]
    pub fn class_of(&self, d: f64) -> usize {
        let mut best = 0;
        for (k, &dk) in self.class_diameters.iter().enumerate() {
            if (d - dk).abs() < (d - self.class_diameters[best]).abs() {
                best = k;
            }
        }
        best
    }

    /// Whether the contact sums of the last [`ClassStatistics::accumulate`] were defined (they
    /// need the velocities of a previous step with the same particle slots).
    #[must_use]
    pub fn contact_defined(&self) -> bool {
        self.have_previous
    }

    /// Fills `sums[k]` for each class k (`sums.len()` = classes) from the particles located on
    /// this rank. `fluid_force` is the force just computed (N, 3 per particle), which the DEM
    /// applies during the next step; the one of the previous call, kept here, is the force that
    /// acted during the step that just ended. `contact_force_dem` is, per particle, the mean
    /// over the DEM steps of the step that just ended of |f_c| (N), or empty when the DEM does
    /// not export it (then [`ClassSums::contact_force_dem`] stays 0). `dt` is the CFD step, s.
    /// A particle that changed rank during the step has no old force here: its step-averaged
    /// contact force is off by that force for one step.
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`] on slice lengths; [`CouplingError::OutOfRange`] for `dt`;
    /// [`CouplingError::NonFinite`] for a non-finite `contact_force_dem`.
    pub fn accumulate(
        &mut self,
        particles: &ParticleView,
        fluid_force: &[[f64; 3]],
        contact_force_dem: &[f64],
        dt: f64,
        sums: &mut [ClassSums],
    ) -> Result<()> {
        let n = particles.len();
        check_len("fluid_force", n, fluid_force.len())?;
        if !contact_force_dem.is_empty() {
            check_len("contact_force_dem", n, contact_force_dem.len())?;
            // Only the particles of this rank are summed, but a NaN anywhere means a broken
            // export: refuse it rather than write it.
            check_finite("contact_force_dem", contact_force_dem)?;
        }
        check_len("class sums", self.n_classes(), sums.len())?;
        check_open("deltaT", dt, 0.0, f64::INFINITY, "(0, inf) s")?;
        if self.previous_velocity.len() != n {
            // A changed slot count (insertion): the old velocities belong to other slots.
            self.previous_velocity.clear();
            self.previous_velocity.resize(n, [0.0; 3]);
            self.previous_force.clear();
            self.previous_force.resize(n, [0.0; 3]);
            self.have_previous = false;
        }
        sums.iter_mut().for_each(|s| *s = ClassSums::default());
        let g = self.gravity.norm();
        let axis = -self.gravity / g;
        for i in 0..n {
            if particles.cells[i] < 0 {
                continue;
            }
            let volume = particles.volume(i);
            let mass = self.particle_density * volume;
            let v = Vector3::from(particles.velocities[i]);
            // The hydrostatic buoyancy (Archimedes) is not part of f_pf: a particle suspended
            // at its terminal velocity has sigma_pf = 1.
            let f_pf = Vector3::from(fluid_force[i]) + self.fluid_density * volume * self.gravity;
            let s = &mut sums[self.class_of(particles.diameter(i))];
            s.count += 1.0;
            s.fluid_force += f_pf.norm();
            if self.have_previous {
                let dv = v - Vector3::from(self.previous_velocity[i]);
                let f_old = Vector3::from(self.previous_force[i]);
                let f_c = mass * dv / dt - mass * self.gravity - f_old;
                s.contact_force += f_c.norm();
            }
            if let Some(&f) = contact_force_dem.get(i) {
                s.contact_force_dem += f;
            }
            s.buoyant_weight +=
                buoyant_weight(self.particle_density, self.fluid_density, volume, g);
            s.axial_velocity += v.dot(&axis);
            let z = Vector3::from(particles.positions[i]).dot(&axis);
            s.front = s.front.max(z);
            s.rear = s.rear.min(z);
        }
        self.previous_velocity.copy_from_slice(particles.velocities);
        self.previous_force.copy_from_slice(fluid_force);
        let defined = self.have_previous;
        self.have_previous = true;
        if !defined {
            sums.iter_mut().for_each(|s| s.contact_force = 0.0);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: [f64; 3] = [0.0, 0.0, -9.81];

    #[test]
    fn a_particle_in_free_fall_has_no_contact_force_and_one_suspended_has_sigma_pf_one() {
        let mut stats = ClassStatistics::new(&[0.002, 0.01], 2000.0, 1000.0, G).unwrap();
        let r = 0.001;
        let volume = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        let dt = 1e-3;
        // Suspended: fluid force = weight, so no acceleration and no contact force.
        let f = [0.0, 0.0, 2000.0 * volume * 9.81];
        let radii = [r];
        let cells = [0];
        let mut sums = [ClassSums::default(); 2];
        for step in 0..3 {
            let v = [[0.0, 0.0, 0.1]];
            let x = [[0.0, 0.0, 0.5 + 0.1 * dt * f64::from(step)]];
            let p = ParticleView::new(&x, &v, &radii, &cells).unwrap();
            stats.accumulate(&p, &[f], &[], dt, &mut sums).unwrap();
        }
        assert!(stats.contact_defined());
        let fine = sums[0];
        assert_eq!(fine.count, 1.0);
        assert_eq!(sums[1].count, 0.0);
        assert!(fine.sigma_contact() < 1e-9, "{}", fine.sigma_contact());
        // f_pf = weight - hydrostatic buoyancy = buoyant weight.
        assert!((fine.sigma_fluid() - 1.0).abs() < 1e-12);
        assert!((fine.mean_axial_velocity() - 0.1).abs() < 1e-15);
        assert!((fine.front - (0.5 + 0.2 * dt)).abs() < 1e-15 && fine.front == fine.rear);
    }

    #[test]
    fn a_particle_resting_on_the_floor_carries_its_weight_by_contact() {
        let mut stats = ClassStatistics::new(&[0.002], 2000.0, 1000.0, G).unwrap();
        let r = 0.001;
        let volume = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        // Fluid at rest: only the hydrostatic buoyancy acts, the floor carries the buoyant weight.
        let f = [0.0, 0.0, 1000.0 * volume * 9.81];
        let (x, v, radii, cells) = ([[0.0; 3]], [[0.0; 3]], [r], [0]);
        let p = ParticleView::new(&x, &v, &radii, &cells).unwrap();
        let mut sums = [ClassSums::default()];
        stats.accumulate(&p, &[f], &[], 1e-4, &mut sums).unwrap();
        assert_eq!(sums[0].contact_force, 0.0, "undefined at the first step");
        stats.accumulate(&p, &[f], &[], 1e-4, &mut sums).unwrap();
        assert!((sums[0].sigma_contact() - 1.0).abs() < 1e-12);
        assert!(sums[0].sigma_fluid().abs() < 1e-12);
    }

    #[test]
    fn the_dem_sampled_contact_force_is_summed_per_class_over_the_buoyant_weight() {
        // Two fine particles (d 2 mm) and one coarse (d 10 mm) whose DEM reports a mean
        // |f_c| of 1e-4, 3e-4 and 2e-2 N. Buoyant weight of one sphere of diameter d:
        // (2000 - 1000) kg/m3 * pi d^3 / 6 * 9.81 m/s2.
        let mut stats = ClassStatistics::new(&[0.002, 0.01], 2000.0, 1000.0, G).unwrap();
        let x = [
            [0.0, 0.0, 0.1],
            [0.0, 0.0, 0.2],
            [0.0, 0.0, 0.3],
            [0.0, 0.0, 0.4],
        ];
        let v = [[0.0; 3]; 4];
        // The fourth slot is on another rank (cell -1): its value must not count here.
        let (radii, cells) = ([0.001, 0.001, 0.005, 0.001], [0, 1, 2, -1]);
        let p = ParticleView::new(&x, &v, &radii, &cells).unwrap();
        let fc = [1e-4, 3e-4, 2e-2, 5.0];
        let mut sums = [ClassSums::default(); 2];
        stats
            .accumulate(&p, &[[0.0; 3]; 4], &fc, 5e-4, &mut sums)
            .unwrap();
        let weight = |d: f64| 1000.0 * std::f64::consts::PI * d * d * d / 6.0 * 9.81;
        let fine = (1e-4 + 3e-4) / (2.0 * weight(0.002));
        let coarse = 2e-2 / weight(0.01);
        assert!((sums[0].sigma_contact_dem() - fine).abs() < 1e-12 * fine);
        assert!((sums[1].sigma_contact_dem() - coarse).abs() < 1e-12 * coarse);
        // The DEM values are there from the first step; the step average is not.
        assert_eq!(sums[0].contact_force, 0.0);
        // Without the export the sums stay 0; a short or non-finite export is refused.
        stats
            .accumulate(&p, &[[0.0; 3]; 4], &[], 5e-4, &mut sums)
            .unwrap();
        assert_eq!(sums[0].contact_force_dem, 0.0);
        let short = stats.accumulate(&p, &[[0.0; 3]; 4], &fc[..3], 5e-4, &mut sums);
        assert!(matches!(short, Err(CouplingError::LengthMismatch { .. })));
        let nan = [1e-4, f64::NAN, 2e-2, 0.0];
        let bad = stats.accumulate(&p, &[[0.0; 3]; 4], &nan, 5e-4, &mut sums);
        assert!(matches!(bad, Err(CouplingError::NonFinite { .. })));
    }

    #[test]
    fn classes_are_the_nearest_diameter_and_bad_settings_are_refused() {
        let stats = ClassStatistics::new(&[0.005, 0.010], 2000.0, 1000.0, G).unwrap();
        assert_eq!(stats.class_of(0.004), 0);
        assert_eq!(stats.class_of(0.0074), 0);
        assert_eq!(stats.class_of(0.0076), 1);
        assert!(ClassStatistics::new(&[], 2000.0, 1000.0, G).is_err());
        assert!(ClassStatistics::new(&[0.005], 900.0, 1000.0, G).is_err());
        assert!(ClassStatistics::new(&[-0.005], 2000.0, 1000.0, G).is_err());
        assert!(ClassStatistics::new(&[0.005], 2000.0, 1000.0, [0.0; 3]).is_err());
    }
}
