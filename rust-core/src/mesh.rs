//! View of the CFD cells on this MPI rank.

use crate::error::{check_finite, check_finite3, check_len, CouplingError, Result};

/// Borrowed, validated cell data, one entry per cell of this rank's mesh.
///
/// A particle host cell `>= n_cells` is reported as [`CouplingError::InvalidCell`] by the function
/// that uses it.
///
/// `cell_centres` may be empty ("not provided") for callers that only need volumes (voidage,
/// exchange); otherwise it must have one entry per cell. No model in this crate reads the centres
/// through `MeshView` ([`CellCentreIndex`](crate::CellCentreIndex) is built from them directly).
#[derive(Debug, Clone, Copy)]
pub struct MeshView<'a> {
    /// Cell centres, m (empty if not provided).
    pub cell_centres: &'a [[f64; 3]],
    /// Cell volumes, m^3 (> 0).
    pub cell_volumes: &'a [f64],
}

impl<'a> MeshView<'a> {
    /// Validates and wraps the cell slices.
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`], [`CouplingError::NonFinite`], or
    /// [`CouplingError::InvalidValue`] for a volume `<= 0`.
    pub fn new(cell_centres: &'a [[f64; 3]], cell_volumes: &'a [f64]) -> Result<Self> {
        if !cell_centres.is_empty() {
            check_len("cell_centres", cell_volumes.len(), cell_centres.len())?;
        }
        check_finite3("cell_centres", cell_centres)?;
        check_positive("cell_volumes", cell_volumes)?;
        Ok(Self {
            cell_centres,
            cell_volumes,
        })
    }

    /// Number of cells.
    #[must_use]
    pub fn n_cells(&self) -> usize {
        self.cell_volumes.len()
    }

    /// `true` if cell centres were provided.
    #[must_use]
    pub fn has_centres(&self) -> bool {
        !self.cell_centres.is_empty()
    }

    /// Check run by every compute function (O(n_cells), allocation-free), since the fields are
    /// public and a view built field-by-field skips [`MeshView::new`]: the lengths, and the
    /// volumes the compute functions divide by (finite and `> 0`). The centres are not read
    /// through `MeshView`, so they are not re-checked.
    pub(crate) fn check(&self) -> Result<()> {
        if self.has_centres() {
            check_len(
                "cell_centres",
                self.cell_volumes.len(),
                self.cell_centres.len(),
            )?;
        }
        check_positive("cell_volumes", self.cell_volumes)
    }
}

/// Checks every entry is finite and `> 0`.
pub(crate) fn check_positive(what: &'static str, values: &[f64]) -> Result<()> {
    check_finite(what, values)?;
    // A branch-free pass (vectorised) for the common case; the search only when it fails.
    if !values.iter().fold(false, |bad, &v| bad | (v <= 0.0)) {
        return Ok(());
    }
    match values.iter().position(|&v| v <= 0.0) {
        None => Ok(()),
        Some(index) => Err(CouplingError::InvalidValue {
            what,
            index,
            value: values[index],
            valid: "(0, inf)",
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validates() {
        let c = [[0.0; 3]; 2];
        assert_eq!(MeshView::new(&c, &[1.0, 2.0]).unwrap().n_cells(), 2);
        let volumes_only = MeshView::new(&[], &[1.0, 2.0]).unwrap();
        assert!(!volumes_only.has_centres());
        assert!(matches!(
            MeshView::new(&c, &[1.0]),
            Err(CouplingError::LengthMismatch {
                what: "cell_centres",
                expected: 1,
                found: 2
            })
        ));
        assert!(matches!(
            MeshView::new(&c, &[1.0, 0.0]),
            Err(CouplingError::InvalidValue { index: 1, .. })
        ));
        assert!(matches!(
            MeshView::new(&c, &[1.0, f64::NAN]),
            Err(CouplingError::NonFinite { index: 1, .. })
        ));
    }
}
