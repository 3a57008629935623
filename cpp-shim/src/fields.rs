//! Bridge side of the Euler field operations (`coupling_core::fields`).

use crate::{guard, vectors, vectors_mut};
use coupling_core::fields::{self, CellAndBoundary, FaceInterpolation, TimeDerivative};

/// The Du/Dt operator of one rank's mesh, built once (static mesh).
pub struct ConvectiveAcceleration(fields::ConvectiveAcceleration);

pub fn new_convective_acceleration(
    owner: &[i32],
    neighbour: &[i32],
    weights: &[f64],
    boundary_cells: &[i32],
    boundary_weights: &[f64],
    cell_volumes: &[f64],
) -> Result<Box<ConvectiveAcceleration>, String> {
    guard::run(|| {
        fields::ConvectiveAcceleration::new(&FaceInterpolation {
            owner,
            neighbour,
            weights,
            boundary_cells,
            boundary_weights,
            cell_volumes,
        })
        .map(|model| Box::new(ConvectiveAcceleration(model)))
    })
}

impl ConvectiveAcceleration {
    #[allow(clippy::too_many_arguments)]
    pub fn compute(
        &self,
        phi: &[f64],
        boundary_phi: &[f64],
        alpha: &[f64],
        boundary_alpha: &[f64],
        u: &[f64],
        boundary_u: &[f64],
        old_u: &[f64],
        inverse_time_step: f64,
        acceleration: &mut [f64],
    ) -> Result<(), String> {
        guard::run(|| {
            let time_derivative = if old_u.is_empty() {
                TimeDerivative::Given
            } else {
                TimeDerivative::Euler {
                    old_velocity: vectors("old U", old_u)?,
                    inverse_time_step,
                }
            };
            self.0.compute(
                CellAndBoundary {
                    cells: phi,
                    boundary: boundary_phi,
                },
                CellAndBoundary {
                    cells: alpha,
                    boundary: boundary_alpha,
                },
                CellAndBoundary {
                    cells: vectors("U", u)?,
                    boundary: vectors("U boundary", boundary_u)?,
                },
                time_derivative,
                vectors_mut("DUDt", acceleration)?,
            )
        })
    }
}
