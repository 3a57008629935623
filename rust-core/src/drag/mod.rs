//! Drag correlations: the coefficient k_d (kg/s) in F_drag = k_d (u - v).
//!
//! | dictionary name | type | correlation |
//! |---|---|---|
//! | `ErgunWenYuDrag` | [`ErgunWenYu`] | Gidaspow (1994): Ergun below the switch fraction, Wen-Yu above (paper eq 7-10) |

pub mod ergun_wen_yu;
pub mod fluid_properties;

pub use ergun_wen_yu::ErgunWenYu;
pub use fluid_properties::FluidProperties;
