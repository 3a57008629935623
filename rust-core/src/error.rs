//! Typed errors for every fallible call in the crate.
//!
//! The [`Display`](std::fmt::Display) text is written to be shown to a user as-is: the C++ bridge
//! turns it into the message of an OpenFOAM `FatalIOError`.

use std::fmt;

/// Everything that can go wrong in `coupling-core`.
///
/// Every variant names the offending input (argument or dictionary keyword) so that the message is
/// actionable without a backtrace.
#[derive(Debug, Clone, PartialEq)]
pub enum CouplingError {
    /// Two slices that must have the same length (one entry per particle, per cell or per face)
    /// do not.
    LengthMismatch {
        /// Name of the slice whose length is wrong.
        what: &'static str,
        /// Required length.
        expected: usize,
        /// Length passed in.
        found: usize,
    },
    /// A NaN or infinite value in an input slice.
    NonFinite {
        /// Name of the slice.
        what: &'static str,
        /// Index of the first offending entry.
        index: usize,
    },
    /// A scalar setting (dictionary keyword or call argument) outside its valid range.
    OutOfRange {
        /// Dictionary keyword (or argument name).
        key: &'static str,
        /// Value given.
        value: f64,
        /// Valid range in interval notation, e.g. `"(0, 1)"`.
        valid: &'static str,
    },
    /// A model name that is not one of the known models of its family.
    UnknownModel {
        /// Model family, e.g. `"force"`.
        family: &'static str,
        /// Name requested.
        name: String,
        /// Known names, sorted.
        valid: Vec<&'static str>,
    },
    /// A particle's host cell is neither `-1` (not on this rank) nor a cell of the mesh.
    InvalidCell {
        /// Particle index.
        index: usize,
        /// Host cell given.
        cell: i64,
    },
    /// One entry of a per-particle / per-cell slice is outside its valid range
    /// (e.g. a radius that is not positive).
    InvalidValue {
        /// Name of the slice.
        what: &'static str,
        /// Index of the first offending entry.
        index: usize,
        /// Value found.
        value: f64,
        /// Valid range in interval notation.
        valid: &'static str,
    },
    /// An internal face whose owner or neighbour is not a cell of the mesh, or that connects a
    /// cell to itself.
    InvalidFace {
        /// Face index.
        face: usize,
        /// Owner cell given.
        owner: i64,
        /// Neighbour cell given.
        neighbour: i64,
        /// Number of cells in the mesh.
        n_cells: usize,
    },
    /// A statistic was requested over an empty set of particles.
    EmptySelection {
        /// What was being averaged.
        what: &'static str,
    },
    /// The explicit pseudo-time integration of a diffusion model would need more sub-steps than
    /// allowed (the bandwidth is very large compared with the smallest cell it reaches).
    TooManySubsteps {
        /// Sub-steps the stability limit requires.
        needed: usize,
        /// Largest number allowed.
        limit: usize,
    },
}

impl CouplingError {
    /// Builds [`CouplingError::UnknownModel`] with the valid names sorted, as the message lists them.
    #[must_use]
    pub fn unknown_model(family: &'static str, name: &str, valid: &[&'static str]) -> Self {
        let mut valid = valid.to_vec();
        valid.sort_unstable();
        Self::UnknownModel {
            family,
            name: name.to_owned(),
            valid,
        }
    }
}

impl fmt::Display for CouplingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::LengthMismatch {
                what,
                expected,
                found,
            } => write!(
                f,
                "'{what}' has {found} entries but {expected} are required"
            ),
            Self::NonFinite { what, index } => {
                write!(
                    f,
                    "'{what}' has a non-finite value (NaN or Inf) at index {index}"
                )
            }
            Self::OutOfRange { key, value, valid } => {
                write!(
                    f,
                    "keyword '{key}' = {value} is out of range: valid {valid}"
                )
            }
            Self::UnknownModel {
                family,
                name,
                valid,
            } => write!(
                f,
                "unknown {family} model '{name}': valid {family} models are: {}",
                valid.join(", ")
            ),
            Self::InvalidCell { index, cell } => write!(
                f,
                "particle {index} has host cell {cell}, which is neither -1 (not on this rank) \
                 nor a cell of this rank's mesh"
            ),
            Self::InvalidValue {
                what,
                index,
                value,
                valid,
            } => write!(
                f,
                "'{what}'[{index}] = {value} is out of range: valid {valid}"
            ),
            Self::InvalidFace {
                face,
                owner,
                neighbour,
                n_cells,
            } => write!(
                f,
                "internal face {face} connects cells {owner} and {neighbour}: both must be \
                 distinct cells in 0..{n_cells}"
            ),
            Self::EmptySelection { what } => {
                write!(f, "cannot compute {what}: no particle is selected")
            }
            Self::TooManySubsteps { needed, limit } => write!(
                f,
                "diffusion would need {needed} explicit sub-steps (limit {limit}): reduce \
                 'bandwidth' or coarsen the smallest cells in the diffusion region"
            ),
        }
    }
}

impl std::error::Error for CouplingError {}

/// Result type of every fallible call in the crate.
pub type Result<T> = std::result::Result<T, CouplingError>;

/// Checks that `found == expected`, naming the slice in the error.
pub(crate) fn check_len(what: &'static str, expected: usize, found: usize) -> Result<()> {
    if expected == found {
        Ok(())
    } else {
        Err(CouplingError::LengthMismatch {
            what,
            expected,
            found,
        })
    }
}

/// Checks that every entry of a scalar slice is finite.
pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<()> {
    match first_non_finite(values) {
        None => Ok(()),
        Some(index) => Err(CouplingError::NonFinite { what, index }),
    }
}

/// Checks that every component of a vector slice is finite.
pub(crate) fn check_finite3(what: &'static str, values: &[[f64; 3]]) -> Result<()> {
    match first_non_finite(values.as_flattened()) {
        None => Ok(()),
        Some(index) => Err(CouplingError::NonFinite {
            what,
            index: index / 3,
        }),
    }
}

/// Index of the first NaN or infinity. The fields of every coupling step pass through here, so
/// the common case, all finite, is tested a block at a time: a flag OR-ed over the block's
/// exponent tests has no early exit and is vectorised, where a search stops at each value.
pub(crate) fn first_non_finite(values: &[f64]) -> Option<usize> {
    const EXPONENT: u64 = 0x7ff0_0000_0000_0000; // all set: infinity or NaN
    const BLOCK: usize = 64;
    let mut blocks = values.chunks_exact(BLOCK);
    let mut start = 0;
    for block in &mut blocks {
        if block
            .iter()
            .fold(false, |bad, v| bad | (v.to_bits() & EXPONENT == EXPONENT))
        {
            break;
        }
        start += BLOCK;
    }
    values[start..]
        .iter()
        .position(|v| !v.is_finite())
        .map(|i| start + i)
}

/// Checks a scalar setting lies in the open interval `(lo, hi)`.
pub(crate) fn check_open(
    key: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    valid: &'static str,
) -> Result<f64> {
    if value.is_finite() && value > lo && value < hi {
        Ok(value)
    } else {
        Err(CouplingError::OutOfRange { key, value, valid })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn out_of_range_message_names_key_value_and_range() {
        let e = CouplingError::OutOfRange {
            key: "alphaMin",
            value: -0.1,
            valid: "(0, 1)",
        };
        assert_eq!(
            e.to_string(),
            "keyword 'alphaMin' = -0.1 is out of range: valid (0, 1)"
        );
    }

    #[test]
    fn unknown_model_lists_sorted_names() {
        let e = CouplingError::unknown_model("force", "drag", &["b", "a", "C"]);
        assert_eq!(
            e.to_string(),
            "unknown force model 'drag': valid force models are: C, a, b"
        );
    }

    #[test]
    fn helpers_report_first_bad_index() {
        assert_eq!(
            check_finite("x", &[1.0, f64::NAN, f64::INFINITY]),
            Err(CouplingError::NonFinite {
                what: "x",
                index: 1
            })
        );
        assert_eq!(
            check_finite3("v", &[[0.0; 3], [0.0, 0.0, f64::NEG_INFINITY]]),
            Err(CouplingError::NonFinite {
                what: "v",
                index: 1
            })
        );
        // Beyond the first blocks, in the last full block and in the remainder.
        for (len, bad) in [(200, 130), (200, 127), (200, 199), (64, 0), (129, 128)] {
            for value in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut v = vec![1.5; len];
                v[bad] = value;
                v[(bad + 1) % len] = -2.0; // finite values of either sign around it
                assert_eq!(
                    check_finite("x", &v),
                    Err(CouplingError::NonFinite {
                        what: "x",
                        index: bad
                    }),
                    "{len} values, {value} at {bad}"
                );
            }
            assert_eq!(check_finite("x", &vec![f64::MAX; len]), Ok(()));
        }
        let mut v = vec![[0.0; 3]; 70];
        v[44][2] = f64::NAN;
        v[60][0] = f64::NAN;
        assert_eq!(
            check_finite3("v", &v),
            Err(CouplingError::NonFinite {
                what: "v",
                index: 44
            })
        );
        assert!(check_len("a", 2, 2).is_ok());
        assert!(check_open("k", 1.0, 0.0, 1.0, "(0, 1)").is_err());
        assert!(check_open("k", f64::NAN, 0.0, 1.0, "(0, 1)").is_err());
    }
}
