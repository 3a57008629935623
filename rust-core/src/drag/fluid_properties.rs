//! Constant fluid properties.

use crate::error::{check_open, Result};

/// Incompressible Newtonian fluid.
///
/// | Property | Description | Type | Required | Default |
/// |---|---|---|---|---|
/// | `rho` | density rho_f, kg/m^3 | scalar > 0 | yes | - |
/// | `nu` | kinematic viscosity nu_f, m^2/s | scalar > 0 | yes | - |
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FluidProperties {
    /// Density rho_f, kg/m^3.
    pub density: f64,
    /// Kinematic viscosity nu_f, m^2/s.
    pub kinematic_viscosity: f64,
}

impl FluidProperties {
    /// # Errors
    /// [`CouplingError::OutOfRange`](crate::CouplingError::OutOfRange) (`rho` or `nu`) unless
    /// finite and positive.
    pub fn new(density: f64, kinematic_viscosity: f64) -> Result<Self> {
        Ok(Self {
            density: check_open("rho", density, 0.0, f64::INFINITY, "(0, inf) kg/m3")?,
            kinematic_viscosity: check_open(
                "nu",
                kinematic_viscosity,
                0.0,
                f64::INFINITY,
                "(0, inf) m2/s",
            )?,
        })
    }

    /// Dynamic viscosity mu_f = rho_f nu_f, Pa s.
    #[must_use]
    pub fn dynamic_viscosity(&self) -> f64 {
        self.density * self.kinematic_viscosity
    }

    /// Re-checks a value built field-by-field.
    pub(crate) fn validate(&self) -> Result<()> {
        Self::new(self.density, self.kinematic_viscosity).map(|_| ())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::CouplingError;

    #[test]
    fn water() {
        let w = FluidProperties::new(1000.0, 1e-6).unwrap();
        assert!((w.dynamic_viscosity() - 1e-3).abs() < 1e-18);
        assert!(matches!(
            FluidProperties::new(0.0, 1e-6),
            Err(CouplingError::OutOfRange { key: "rho", .. })
        ));
        assert!(matches!(
            FluidProperties::new(1000.0, f64::NAN),
            Err(CouplingError::OutOfRange { key: "nu", .. })
        ));
    }
}
