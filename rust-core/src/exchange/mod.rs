//! Lagrange -> Euler: the particles' momentum exchange as cell fields for the fluid equation.
//!
//! | dictionary name | function | split |
//! |---|---|---|
//! | `implicit` | [`exchange_fields`] | drag implicit as Ksl (Us - U), the rest explicit |

pub mod implicit;

pub use implicit::{exchange_fields, fluid_momentum_source, ExchangeReport};
