//! Euler-side field operations that the force models read (computed on the cells, then
//! interpolated to the particles).
//!
//! | field | function | read by |
//! |---|---|---|
//! | Du/Dt = du/dt + (u . grad) u | [`ConvectiveAcceleration`] | `virtualMass` (Du/Dt) |

pub mod convective_acceleration;

pub use convective_acceleration::{
    CellAndBoundary, ConvectiveAcceleration, FaceInterpolation, TimeDerivative,
};
