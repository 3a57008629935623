//! CFD-DEM coupling physics for the OpenFOAM/LIGGGHTS solver of Zhang et al. (2023), "The mixing
//! and segregation of binary particles transportation in vertical pipe" (equation numbers refer
//! to that paper; see `PAPER.md`).
//!
//! The crate is pure computation on caller-owned slices: particle data come in as a
//! [`ParticleView`] (structure of arrays), cell data as a [`MeshView`], and every per-step function
//! writes into `&mut` slices provided by the caller. Models with state or scratch memory are
//! structs created once and reused. Every fallible call returns [`Result`] with a
//! [`CouplingError`] whose message is meant for the user.
//!
//! Families (one folder each, one model per file):
//! [`voidage`], [`interpolation`], [`drag`], [`forces`], [`exchange`], [`diagnostics`].
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod diagnostics;
pub mod drag;
pub mod error;
pub mod exchange;
pub mod fields;
pub mod forces;
pub mod interpolation;
pub mod mesh;
pub mod particles;
pub mod voidage;

#[cfg(test)]
mod test_util;

pub use drag::{ErgunWenYu, FluidProperties};
pub use error::{CouplingError, Result};
pub use exchange::{exchange_fields, fluid_momentum_source, ExchangeReport};
pub use forces::{
    compute_forces, FluidAtParticles, ForceModel, ForceModelSettings, ForceOutputs, VirtualMass,
};
pub use interpolation::{cell_value_scalar, cell_value_vector, CellCentreIndex, SizeWeighted};
pub use mesh::MeshView;
pub use particles::ParticleView;
pub use voidage::{
    CentreVoidage, DiffusionForm, DiffusionMesh, DiffusionScratch, DiffusionVoidage,
    DividedVoidage, Halo, MeshTopology, ProcessorFaces, SerialHalo, VoidageReport,
};
