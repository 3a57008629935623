//! The closed family of force models and its selector.

use super::VirtualMass;
use crate::drag::ErgunWenYu;
use crate::error::{CouplingError, Result};

/// Dictionary names of the force models, in the order of [`ForceModel`]'s variants.
pub const VALID_NAMES: &[&str] = &[
    "ErgunWenYuDrag",
    "pressureGradient",
    "Archimedes",
    "virtualMass",
];

/// One fluid force acting on the particles. Symbols: V_p particle volume (m^3), rho_f fluid
/// density (kg/m^3), u interstitial fluid velocity and v particle velocity (m/s).
#[derive(Debug, Clone, PartialEq)]
pub enum ForceModel {
    /// `ErgunWenYuDrag`: F = k_d (u - v) with k_d from [`ErgunWenYu`] (paper eq 7-10); k_d is also
    /// written to [`ForceOutputs::drag_coefficient`](super::ForceOutputs) for the implicit fluid
    /// side.
    ErgunWenYuDrag(ErgunWenYu),
    /// `pressureGradient`: F = -V_p grad p (eq 11), with p the pressure less its hydrostatic part.
    PressureGradient,
    /// `Archimedes`: F = -rho_f V_p g, the buoyancy of the hydrostatic part removed from p.
    Archimedes {
        /// Gravitational acceleration g, m/s^2.
        gravity: [f64; 3],
    },
    /// `virtualMass`: F = C_vm rho_f V_p (Du/Dt - dv/dt) (eq 12 with the physical sign).
    VirtualMass(VirtualMass),
}

/// Settings used by [`ForceModel::from_name`].
///
/// | Property | Description | Type | Required | Default |
/// |---|---|---|---|---|
/// | `g` | gravity, m/s^2 (from `constant/g`) | vector | yes | - |
/// | `ErgunWenYuDragProps` | drag settings | [`ErgunWenYu`] | no | [`ErgunWenYu::default`] |
/// | `coefficient` | C_vm, the virtual-mass coefficient | scalar >= 0 | no | 0.5 |
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceModelSettings {
    /// Gravity g, m/s^2.
    pub gravity: [f64; 3],
    /// Drag settings.
    pub drag: ErgunWenYu,
    /// Virtual-mass coefficient C_vm (-).
    pub virtual_mass_coefficient: f64,
}

impl ForceModelSettings {
    /// Default model settings with the given gravity (m/s^2).
    #[must_use]
    pub fn new(gravity: [f64; 3]) -> Self {
        Self {
            gravity,
            drag: ErgunWenYu::default(),
            virtual_mass_coefficient: VirtualMass::DEFAULT_COEFFICIENT,
        }
    }
}

impl ForceModel {
    /// Dictionary names, as [`VALID_NAMES`].
    pub const VALID_NAMES: &'static [&'static str] = VALID_NAMES;

    /// Builds the model called `name` in the dictionary.
    ///
    /// # Errors
    /// [`CouplingError::UnknownModel`] (family `force`) with the sorted valid names,
    /// [`CouplingError::NonFinite`] for a non-finite gravity, or the virtual-mass constructor's
    /// error.
    pub fn from_name(name: &str, settings: &ForceModelSettings) -> Result<Self> {
        match name {
            "ErgunWenYuDrag" => Ok(Self::ErgunWenYuDrag(settings.drag)),
            "pressureGradient" => Ok(Self::PressureGradient),
            "Archimedes" => {
                check_gravity(settings.gravity)?;
                Ok(Self::Archimedes {
                    gravity: settings.gravity,
                })
            }
            "virtualMass" => Ok(Self::VirtualMass(VirtualMass::new(
                settings.virtual_mass_coefficient,
            )?)),
            _ => Err(CouplingError::unknown_model("force", name, VALID_NAMES)),
        }
    }

    /// Dictionary name of this model.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::ErgunWenYuDrag(_) => VALID_NAMES[0],
            Self::PressureGradient => VALID_NAMES[1],
            Self::Archimedes { .. } => VALID_NAMES[2],
            Self::VirtualMass(_) => VALID_NAMES[3],
        }
    }
}

/// Gravity must be finite.
pub(crate) fn check_gravity(g: [f64; 3]) -> Result<()> {
    match g.iter().position(|c| !c.is_finite()) {
        None => Ok(()),
        Some(index) => Err(CouplingError::NonFinite {
            what: "gravity",
            index,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builds_every_valid_name_and_round_trips() {
        let settings = ForceModelSettings::new([0.0, 0.0, -9.81]);
        for &name in VALID_NAMES {
            let model = ForceModel::from_name(name, &settings).unwrap();
            assert_eq!(model.name(), name);
        }
    }

    #[test]
    fn unknown_name_lists_valid_names() {
        let settings = ForceModelSettings::new([0.0, 0.0, -9.81]);
        let e = ForceModel::from_name("Stokes", &settings).unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown force model 'Stokes': valid force models are: Archimedes, \
             ErgunWenYuDrag, pressureGradient, virtualMass"
        );
    }

    #[test]
    fn rejects_bad_settings() {
        let mut settings = ForceModelSettings::new([0.0, f64::NAN, -9.81]);
        assert!(ForceModel::from_name("Archimedes", &settings).is_err());
        settings.virtual_mass_coefficient = -0.5;
        // The error names the keyword of virtualMassProps that the user wrote.
        assert!(matches!(
            ForceModel::from_name("virtualMass", &settings),
            Err(CouplingError::OutOfRange {
                key: "coefficient",
                ..
            })
        ));
    }
}
