//! Euler -> Lagrange interpolation: fluid fields at the particle positions.
//!
//! | dictionary name | function / type | method |
//! |---|---|---|
//! | `cellValue` | [`cell_value_vector`], [`cell_value_scalar`] | host-cell value |
//! | `sizeWeighted` | [`SizeWeighted`] with [`CellCentreIndex`] (and [`SizeWeightedStencil`], the search kept for several fields; [`CandidateLists`], each particle's candidates kept between steps) | inverse-distance over cell centres inside the particle (paper eq 16-17) |

pub mod candidates;
pub mod cell_value;
pub mod size_weighted;
pub mod stencil;

pub use candidates::CandidateLists;
pub use cell_value::{cell_value_scalar, cell_value_vector};
pub use size_weighted::{CellCentreIndex, SizeWeighted, PARTIAL_WIDTH};
pub use stencil::SizeWeightedStencil;

/// Dictionary names of the interpolation models, sorted.
pub const VALID_NAMES: &[&str] = &["cellValue", "sizeWeighted"];
