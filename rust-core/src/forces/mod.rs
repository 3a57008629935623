//! Fluid forces on the particles and their split for the fluid side.
//!
//! | dictionary name | variant | force on a particle, N |
//! |---|---|---|
//! | `ErgunWenYuDrag` | [`ForceModel::ErgunWenYuDrag`] | k_d (u - v) (paper eq 7-10) |
//! | `pressureGradient` | [`ForceModel::PressureGradient`] | -V_p grad p (eq 11) |
//! | `Archimedes` | [`ForceModel::Archimedes`] | -rho_f V_p g |
//! | `virtualMass` | [`ForceModel::VirtualMass`] | C_vm rho_f V_p (Du/Dt - dv/dt) (eq 12, physical sign) |
//!
//! [`compute_forces`] evaluates a list of models for all particles at once;
//! [`split_for_implicit_drag`] splits its result for a DEM that evaluates the drag itself.

pub mod archimedes;
pub mod compute;
pub mod drag_force;
pub mod implicit_drag;
pub mod model;
pub mod pressure_gradient;
pub mod virtual_mass;

pub use compute::{compute_forces, FluidAtParticles, ForceOutputs};
pub use implicit_drag::{
    split_for_implicit_drag, total_of_implicit_split, DragLinearisation, ImplicitDrag,
};
pub use model::{ForceModel, ForceModelSettings, VALID_NAMES};
pub use virtual_mass::VirtualMass;
