//! Voidage (fluid volume fraction) models: map the DEM particles onto the CFD cells.
//!
//! | dictionary name | type | method |
//! |---|---|---|
//! | `centre` | [`CentreVoidage`] | particle-centroid method (PCM) |
//! | `diffusion` | [`DiffusionVoidage`] | PCM smoothed by a pseudo-time diffusion (paper eq 13-15) |

mod bounding;
pub mod centre;
pub mod diffusion;
mod smoothing;

pub use bounding::VoidageReport;
pub use centre::CentreVoidage;
pub use diffusion::{
    smooth_field, DiffusionForm, DiffusionScratch, DiffusionVoidage, MeshTopology,
};

/// Dictionary names of the voidage models, sorted.
pub const VALID_NAMES: &[&str] = &["centre", "diffusion"];
