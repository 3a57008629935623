//! `ErgunWenYuDrag`: the Gidaspow (1994) drag law (paper eq 7-10).

use super::FluidProperties;
use crate::error::{check_open, CouplingError, Result};
use std::f64::consts::PI;

/// Reynolds number above which C_d is the constant Newton value.
const RE_NEWTON: f64 = 1000.0;

/// Gidaspow (1994) drag: Ergun (1952) for dense beds, Wen and Yu (1966) for dilute suspensions.
///
/// Returns the per-particle coefficient k_d (kg/s) with F_drag = k_d (u - v), u the interstitial
/// fluid velocity at the particle and v the particle velocity (m/s). Symbols: alpha_f fluid
/// fraction (-), alpha_s = 1 - alpha_f, d particle diameter (m), V_p = pi d^3 / 6 (m^3), rho_f
/// fluid density (kg/m^3), mu_f = rho_f nu_f dynamic viscosity (Pa s), w = |u - v| (m/s).
///
/// * alpha_f < `switchFraction` (Ergun, eq 8):
///   k_d = V_p (150 alpha_s mu_f / (alpha_f d^2) + 1.75 rho_f w / d)
/// * alpha_f >= `switchFraction` (Wen-Yu, eq 9):
///   k_d = (3/4) C_d rho_f w V_p / d alpha_f^-1.65
/// * C_d = 24 / Re (1 + 0.15 Re^0.687) for Re < 1000, `newtonDragCoefficient` above (eq 10),
///   Re = alpha_f w d / nu_f.
///
/// **Normalisation.** Gidaspow writes the momentum exchange per unit mixture volume,
/// beta = (3/4) C_d alpha_s alpha_f rho_f w / d alpha_f^-2.65 (Wen-Yu) and
/// beta = 150 alpha_s^2 mu_f / (alpha_f d^2) + 1.75 alpha_s rho_f w / d (Ergun). Dividing by the
/// particle number density n = alpha_s / V_p gives the per-particle k_d above. The paper prints
/// the Wen-Yu branch as (3/4) C_d rho_f w / d alpha_f^-2.65, missing the V_p and alpha_f factors;
/// we use the standard per-particle form. The paper prints the Schiller-Naumann exponent as 0.678
/// (we use 0.687) and the Newton value as 0.424 (we default to Gidaspow's 0.44, which also makes
/// C_d continuous at Re = 1000 to 0.4 %: 0.438 vs 0.44).
///
/// **Stokes limit (w -> 0).** C_d w = 24 nu_f / (alpha_f d) (1 + 0.15 Re^0.687), so the Wen-Yu
/// branch is evaluated as
/// k_d = (3/4) 24 nu_f rho_f V_p / (alpha_f d^2) alpha_f^-1.65 (1 + 0.15 Re^0.687)
///     = 3 pi mu_f d alpha_f^-2.65 (1 + 0.15 Re^0.687),
/// which is finite at w = 0 (k_d = 3 pi mu_f d for a single sphere) — no division by Re.
///
/// **Packed bed.** In the model-A fluid equation at rest, -alpha_f grad p - n k_d (u - v) = 0,
/// so -grad p = n k_d (u - v) / alpha_f; with the superficial velocity U_s = alpha_f (u - v) the
/// Ergun branch gives exactly the Ergun equation
/// dp / L = 150 mu_f alpha_s^2 U_s / (alpha_f^3 d^2) + 1.75 rho_f alpha_s U_s^2 / (alpha_f^3 d).
///
/// **Switch.** At the switch the two branches differ (ratio up to about 3.7 at Re = 1000). With
/// `blendWidth` = 0 this is the paper's jump; with `blendWidth` = b > 0, k_d is blended linearly in
/// alpha_f between the Ergun value at s - b/2 and the Wen-Yu value at s + b/2.
///
/// | Property | Description | Type | Required | Default |
/// |---|---|---|---|---|
/// | `switchFraction` | alpha_f where Ergun switches to Wen-Yu | scalar in (0, 1) | no | 0.8 |
/// | `newtonDragCoefficient` | C_d for Re >= 1000 | scalar > 0 | no | 0.44 |
/// | `blendWidth` | width of the linear blend in alpha_f | scalar in [0, 2 min(s, 1 - s)] | no | 0 |
///
/// Reference: D. Gidaspow, *Multiphase Flow and Fluidization*, Academic Press, 1994.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErgunWenYu {
    switch_fraction: f64,
    newton_drag_coefficient: f64,
    blend_width: f64,
}

impl Default for ErgunWenYu {
    /// switchFraction 0.8, newtonDragCoefficient 0.44, blendWidth 0 (the paper's jump).
    fn default() -> Self {
        Self {
            switch_fraction: 0.8,
            newton_drag_coefficient: 0.44,
            blend_width: 0.0,
        }
    }
}

impl ErgunWenYu {
    /// # Errors
    /// [`CouplingError::OutOfRange`] naming `switchFraction`, `newtonDragCoefficient` or
    /// `blendWidth` (the blend must stay inside (0, 1]).
    pub fn new(
        switch_fraction: f64,
        newton_drag_coefficient: f64,
        blend_width: f64,
    ) -> Result<Self> {
        let s = check_open("switchFraction", switch_fraction, 0.0, 1.0, "(0, 1)")?;
        let cd = check_open(
            "newtonDragCoefficient",
            newton_drag_coefficient,
            0.0,
            f64::INFINITY,
            "(0, inf)",
        )?;
        let half = 0.5 * blend_width;
        if !(blend_width.is_finite() && blend_width >= 0.0 && half < s && s + half <= 1.0) {
            return Err(CouplingError::OutOfRange {
                key: "blendWidth",
                value: blend_width,
                valid: "[0, 2 min(switchFraction, 1 - switchFraction)]",
            });
        }
        Ok(Self {
            switch_fraction: s,
            newton_drag_coefficient: cd,
            blend_width,
        })
    }

    /// Fluid fraction at which Ergun switches to Wen-Yu.
    #[must_use]
    pub fn switch_fraction(&self) -> f64 {
        self.switch_fraction
    }

    /// C_d used above Re = 1000.
    #[must_use]
    pub fn newton_drag_coefficient(&self) -> f64 {
        self.newton_drag_coefficient
    }

    /// Width of the linear blend in alpha_f (0 = jump).
    #[must_use]
    pub fn blend_width(&self) -> f64 {
        self.blend_width
    }

    /// k_d in kg/s (see the type documentation).
    ///
    /// Inputs are taken as validated: `0 < fluid_fraction <= 1`, `diameter > 0`, all finite (as
    /// guaranteed by [`ParticleView`](crate::ParticleView) and the voidage models;
    /// [`compute_forces`](crate::forces::compute_forces) checks them). `fluid_fraction` above 1
    /// is treated as 1 and the sign of `slip_speed` is ignored. For unchecked inputs use
    /// [`ErgunWenYu::try_coefficient`].
    #[must_use]
    pub fn coefficient(
        &self,
        fluid: &FluidProperties,
        fluid_fraction: f64,
        diameter: f64,
        slip_speed: f64,
    ) -> f64 {
        let alpha = fluid_fraction.min(1.0);
        let w = slip_speed.abs();
        let half = 0.5 * self.blend_width;
        let lo = self.switch_fraction - half;
        let hi = self.switch_fraction + half;
        if alpha < lo {
            ergun(fluid, alpha, diameter, w)
        } else if alpha >= hi {
            self.wen_yu(fluid, alpha, diameter, w)
        } else {
            let phi = (alpha - lo) / self.blend_width;
            (1.0 - phi) * ergun(fluid, alpha, diameter, w)
                + phi * self.wen_yu(fluid, alpha, diameter, w)
        }
    }

    /// [`ErgunWenYu::coefficient`] with its inputs checked.
    ///
    /// # Errors
    /// [`CouplingError::OutOfRange`] for `fluid_fraction` outside (0, 1], `diameter <= 0` or a
    /// non-finite `slip_speed`, or invalid `fluid` properties.
    pub fn try_coefficient(
        &self,
        fluid: &FluidProperties,
        fluid_fraction: f64,
        diameter: f64,
        slip_speed: f64,
    ) -> Result<f64> {
        fluid.validate()?;
        if !(fluid_fraction > 0.0 && fluid_fraction <= 1.0) {
            return Err(CouplingError::OutOfRange {
                key: "fluid_fraction",
                value: fluid_fraction,
                valid: "(0, 1]",
            });
        }
        check_open("diameter", diameter, 0.0, f64::INFINITY, "(0, inf) m")?;
        if !slip_speed.is_finite() {
            return Err(CouplingError::OutOfRange {
                key: "slip_speed",
                value: slip_speed,
                valid: "finite",
            });
        }
        Ok(self.coefficient(fluid, fluid_fraction, diameter, slip_speed))
    }

    /// Wen-Yu branch, written through C_d w so that w = 0 is regular.
    fn wen_yu(&self, fluid: &FluidProperties, alpha: f64, d: f64, w: f64) -> f64 {
        let nu = fluid.kinematic_viscosity;
        let re = alpha * w * d / nu;
        let cd_w = if re < RE_NEWTON {
            24.0 * nu / (alpha * d) * (1.0 + 0.15 * re.powf(0.687))
        } else {
            self.newton_drag_coefficient * w
        };
        0.75 * cd_w * fluid.density * particle_volume(d) / d * alpha.powf(-1.65)
    }
}

/// Ergun branch.
fn ergun(fluid: &FluidProperties, alpha: f64, d: f64, w: f64) -> f64 {
    let mu = fluid.dynamic_viscosity();
    particle_volume(d)
        * (150.0 * (1.0 - alpha) * mu / (alpha * d * d) + 1.75 * fluid.density * w / d)
}

/// V_p = pi d^3 / 6, m^3.
fn particle_volume(d: f64) -> f64 {
    PI * d * d * d / 6.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::rel_close;

    fn water() -> FluidProperties {
        FluidProperties::new(1000.0, 1e-6).unwrap()
    }

    #[test]
    fn validates_settings() {
        assert!(ErgunWenYu::new(0.8, 0.44, 0.0).is_ok());
        assert!(ErgunWenYu::new(0.8, 0.44, 0.4).is_ok());
        for (s, cd, b, key) in [
            (1.0, 0.44, 0.0, "switchFraction"),
            (0.8, 0.0, 0.0, "newtonDragCoefficient"),
            (0.8, 0.44, 0.41, "blendWidth"),
            (0.8, 0.44, -0.1, "blendWidth"),
        ] {
            match ErgunWenYu::new(s, cd, b) {
                Err(CouplingError::OutOfRange { key: k, .. }) => assert_eq!(k, key),
                other => panic!("expected OutOfRange for {key}, got {other:?}"),
            }
        }
    }

    #[test]
    fn ergun_branch_reproduces_ergun_equation_in_packed_bed() {
        let fluid = water();
        let mu = fluid.dynamic_viscosity();
        let rho = fluid.density;
        let drag = ErgunWenYu::default();
        for &(e, d, us) in &[(0.4, 2e-3, 0.01), (0.45, 1e-3, 0.003), (0.6, 4e-3, 0.05)] {
            let slip = us / e; // u - v = U_s / alpha_f
            let k = drag.coefficient(&fluid, e, d, slip);
            let vp = PI * d * d * d / 6.0;
            let n = (1.0 - e) / vp;
            let dp_dl = n * k * slip / e; // -grad p from -alpha_f grad p = n k_d (u - v)
            let ergun = 150.0 * mu * (1.0 - e) * (1.0 - e) * us / (e * e * e * d * d)
                + 1.75 * rho * (1.0 - e) * us * us / (e * e * e * d);
            assert!(rel_close(dp_dl, ergun, 1e-12), "{dp_dl} vs {ergun}");
        }
    }

    #[test]
    fn stokes_limit_is_finite_and_exact_at_zero_slip() {
        let fluid = water();
        let mu = fluid.dynamic_viscosity();
        let drag = ErgunWenYu::default();
        let d = 2e-3;
        let k0 = drag.coefficient(&fluid, 1.0, d, 0.0);
        assert!(rel_close(k0, 3.0 * PI * mu * d, 1e-14));
        // Hindered Stokes: 3 pi mu d alpha_f^-2.65.
        let k09 = drag.coefficient(&fluid, 0.9, d, 0.0);
        assert!(rel_close(
            k09,
            3.0 * PI * mu * d * 0.9_f64.powf(-2.65),
            1e-14
        ));
        // Re = 2e-9: correction 0.15 Re^0.687 ~ 1.7e-7.
        let k = drag.coefficient(&fluid, 1.0, d, 1e-12);
        assert!(rel_close(k, 3.0 * PI * mu * d, 1e-6));
        // F = 3 pi mu d (u - v) at small Re.
        let slip = 1e-9;
        assert!(rel_close(k * slip, 3.0 * PI * mu * d * slip, 1e-6));
    }

    #[test]
    fn newton_regime_uses_constant_cd() {
        let fluid = water();
        let drag = ErgunWenYu::default();
        let (d, w) = (10e-3, 1.0); // Re = 10^4
        let vp = PI * d * d * d / 6.0;
        let k = drag.coefficient(&fluid, 1.0, d, w);
        assert!(rel_close(k, 0.75 * 0.44 * 1000.0 * w * vp / d, 1e-14));
        // C_d is continuous at Re = 1000 to 0.4 % (0.4383 vs 0.44).
        let nu = fluid.kinematic_viscosity;
        let w1000 = 1000.0 * nu / d;
        let below = drag.coefficient(&fluid, 1.0, d, w1000 * (1.0 - 1e-12));
        let above = drag.coefficient(&fluid, 1.0, d, w1000);
        assert!(rel_close(below, above, 5e-3));
    }

    #[test]
    fn switch_is_a_jump_and_blend_is_linear() {
        let fluid = water();
        let (d, w) = (5e-3, 0.2);
        let jump = ErgunWenYu::default();
        let below = jump.coefficient(&fluid, 0.8 - 1e-12, d, w);
        let at = jump.coefficient(&fluid, 0.8, d, w);
        assert!((below / at - 1.0).abs() > 0.1, "paper's switch is a jump");
        let blend = ErgunWenYu::new(0.8, 0.44, 0.1).unwrap();
        let lo = blend.coefficient(&fluid, 0.75, d, w);
        let hi = blend.coefficient(&fluid, 0.85, d, w);
        assert!(rel_close(lo, ergun(&fluid, 0.75, d, w), 1e-14));
        assert!(rel_close(hi, blend.wen_yu(&fluid, 0.85, d, w), 1e-14));
        let mid = blend.coefficient(&fluid, 0.8, d, w);
        let expect = 0.5 * (ergun(&fluid, 0.8, d, w) + blend.wen_yu(&fluid, 0.8, d, w));
        assert!(rel_close(mid, expect, 1e-14));
    }

    #[test]
    fn schiller_naumann_terminal_velocity() {
        let fluid = water();
        let drag = ErgunWenYu::default();
        let (d, rho_p, g) = (2e-3, 2000.0, 9.81);
        let vp = PI * d * d * d / 6.0;
        let weight = (rho_p - fluid.density) * vp * g;
        let u_model = bisect(
            |u| drag.coefficient(&fluid, 1.0, d, u) * u - weight,
            1e-6,
            10.0,
        );
        // Independent balance: C_d (pi d^2 / 4) (rho U^2 / 2) = (rho_p - rho) V_p g.
        let u_sn = bisect(
            |u| {
                let re = u * d / fluid.kinematic_viscosity;
                let cd = 24.0 / re * (1.0 + 0.15 * re.powf(0.687));
                cd * PI * d * d / 4.0 * 0.5 * fluid.density * u * u - weight
            },
            1e-6,
            10.0,
        );
        assert!(rel_close(u_model, u_sn, 1e-10), "{u_model} vs {u_sn}");
        assert!((u_model - 0.208).abs() < 1.5e-3, "U_t = {u_model}");
    }

    #[test]
    fn try_coefficient_rejects_bad_input() {
        let fluid = water();
        let drag = ErgunWenYu::default();
        assert!(drag.try_coefficient(&fluid, 0.0, 1e-3, 0.1).is_err());
        assert!(drag.try_coefficient(&fluid, 1.1, 1e-3, 0.1).is_err());
        assert!(drag.try_coefficient(&fluid, 0.5, 0.0, 0.1).is_err());
        assert!(drag.try_coefficient(&fluid, 0.5, 1e-3, f64::NAN).is_err());
        let k = drag.try_coefficient(&fluid, 0.5, 1e-3, -0.1).unwrap();
        assert_eq!(k, drag.coefficient(&fluid, 0.5, 1e-3, 0.1));
    }

    /// Root of an increasing function on [lo, hi].
    fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
        assert!(f(lo) < 0.0 && f(hi) > 0.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if f(mid) < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}
