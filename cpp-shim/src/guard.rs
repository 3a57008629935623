//! Panic guard for every bridge call: a panic that crossed into C++ would abort the process, so it
//! is caught here and handed over as an error message like any other.

use std::fmt::Display;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Runs `body`, turning its error or a panic into the message the C++ side raises.
pub(crate) fn run<T, E: Display>(body: impl FnOnce() -> Result<T, E>) -> Result<T, String> {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(error)) => Err(error.to_string()),
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(format!("internal error in the Rust coupling layer: {what}"))
        }
    }
}
