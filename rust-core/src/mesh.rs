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
    // One branch-free pass (vectorised) for the common case, finite and positive (NaN fails
    // both comparisons); the searches, which name the first bad entry, only when it fails.
    if values
        .iter()
        .fold(true, |good, &v| good & (v > 0.0) & (v <= f64::MAX))
    {
        return Ok(());
    }
    check_finite(what, values)?;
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

    /// The fused finite-and-positive pass lets every positive finite value through and names
    /// the first bad entry as the separate checks do: a non-finite entry anywhere first (it is
    /// the worse fault), else the first entry <= 0.
    #[test]
    fn positivity_check_names_the_first_bad_entry() {
        let mut values = vec![1.0; 100];
        values[7] = f64::MIN_POSITIVE;
        values[8] = f64::MAX;
        values[9] = 5e-324;
        assert!(check_positive("v", &values).is_ok());
        for (edits, expected) in [
            (vec![(3, 0.0)], (false, 3)),
            (vec![(3, -0.0)], (false, 3)),
            (vec![(99, -f64::MAX)], (false, 99)),
            (vec![(5, f64::NAN)], (true, 5)),
            (vec![(5, f64::INFINITY)], (true, 5)),
            (vec![(5, f64::NEG_INFINITY)], (true, 5)),
            (vec![(2, 0.0), (60, f64::NAN)], (true, 60)),
            (vec![(40, -1.0), (90, -2.0)], (false, 40)),
        ] {
            let mut v = values.clone();
            for &(at, x) in &edits {
                v[at] = x;
            }
            match (check_positive("v", &v), expected) {
                (Err(CouplingError::NonFinite { what, index }), (true, at))
                | (Err(CouplingError::InvalidValue { what, index, .. }), (false, at)) => {
                    assert_eq!((what, index), ("v", at), "{edits:?}");
                }
                (other, _) => panic!("{edits:?}: {other:?}"),
            }
        }
    }
}
