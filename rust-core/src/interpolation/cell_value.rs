//! `cellValue`: each particle sees the value of its host cell.

use crate::error::{check_len, CouplingError, Result};
use crate::particles::host_cell;

/// u(x_p) = u_c with c the host cell of particle p; zero for particles not on this rank
/// (`cell == -1`).
///
/// `cells` has one entry per particle, `field` one per cell, `out` one per particle. Units are
/// those of `field`.
///
/// # Errors
/// [`CouplingError::LengthMismatch`] if `out.len() != cells.len()`,
/// [`CouplingError::InvalidCell`] for a cell outside `-1..field.len()`,
/// [`CouplingError::NonFinite`] if a gathered value is NaN/Inf. `out` is untouched on error.
pub fn cell_value_vector(cells: &[i32], field: &[[f64; 3]], out: &mut [[f64; 3]]) -> Result<()> {
    check_len("out", cells.len(), out.len())?;
    check_gather(cells, field.len(), |c| {
        field[c].iter().all(|x| x.is_finite())
    })?;
    for (i, o) in out.iter_mut().enumerate() {
        *o = match host_cell(cells, i, field.len())? {
            Some(c) => field[c],
            None => [0.0; 3],
        };
    }
    Ok(())
}

/// Scalar version of [`cell_value_vector`].
///
/// # Errors
/// As [`cell_value_vector`].
pub fn cell_value_scalar(cells: &[i32], field: &[f64], out: &mut [f64]) -> Result<()> {
    check_len("out", cells.len(), out.len())?;
    check_gather(cells, field.len(), |c| field[c].is_finite())?;
    for (i, o) in out.iter_mut().enumerate() {
        *o = match host_cell(cells, i, field.len())? {
            Some(c) => field[c],
            None => 0.0,
        };
    }
    Ok(())
}

/// Checks every host cell and the finiteness of the value it would gather.
fn check_gather(cells: &[i32], n_cells: usize, finite: impl Fn(usize) -> bool) -> Result<()> {
    for i in 0..cells.len() {
        if let Some(c) = host_cell(cells, i, n_cells)? {
            if !finite(c) {
                return Err(CouplingError::NonFinite {
                    what: "field",
                    index: c,
                });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gathers_host_values_and_zeros_off_rank() {
        let field = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]];
        let mut out = [[9.0; 3]; 3];
        cell_value_vector(&[1, -1, 0], &field, &mut out).unwrap();
        assert_eq!(out, [[4.0, 5.0, 6.0], [0.0; 3], [1.0, 2.0, 3.0]]);
        let mut s = [9.0; 3];
        cell_value_scalar(&[1, -1, 0], &[0.5, 0.7], &mut s).unwrap();
        assert_eq!(s, [0.7, 0.0, 0.5]);
    }

    #[test]
    fn rejects_bad_cells_lengths_and_nan() {
        let mut out = [[9.0; 3]; 2];
        assert_eq!(
            cell_value_vector(&[0, 2], &[[0.0; 3]; 2], &mut out),
            Err(CouplingError::InvalidCell { index: 1, cell: 2 })
        );
        assert_eq!(out, [[9.0; 3]; 2]);
        assert!(matches!(
            cell_value_scalar(&[0, 1], &[0.0; 2], &mut [0.0; 3]),
            Err(CouplingError::LengthMismatch { .. })
        ));
        assert_eq!(
            cell_value_scalar(&[-1, 1], &[0.0, f64::NAN], &mut [0.0; 2]),
            Err(CouplingError::NonFinite {
                what: "field",
                index: 1
            })
        );
    }
}
