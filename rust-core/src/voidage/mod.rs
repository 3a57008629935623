//! Voidage (fluid volume fraction) models: map the DEM particles onto the CFD cells.
//!
//! | dictionary name | type | method |
//! |---|---|---|
//! | `centre` | [`CentreVoidage`] | particle-centroid method (PCM) |
//! | `diffusion` | [`DiffusionVoidage`] | PCM smoothed by a pseudo-time diffusion (paper eq 13-15) |
//! | `divided` | [`DividedVoidage`] | particle volume split over satellite points (CFDEM-style) |

mod bounding;
pub mod centre;
pub mod diffusion;
pub mod divided;
pub mod halo;
mod responses;
mod smoothing;
mod tensor_grid;

pub use bounding::VoidageReport;
pub use centre::CentreVoidage;
pub use diffusion::{
    smooth_field, DiffusionForm, DiffusionScratch, DiffusionVoidage, MeshTopology,
};
pub use divided::{DividedVoidage, SATELLITES};
pub use halo::{DiffusionMesh, Halo, ProcessorFaces, SerialHalo};

/// Dictionary names of the voidage models, sorted.
pub const VALID_NAMES: &[&str] = &["centre", "diffusion", "divided"];
