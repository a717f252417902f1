//! The one error type of the crate. Every message says what was expected,
//! what was given, and how to fix it.

/// Errors returned by diffik. Not converging is never an error: solvers
/// report it as a status in their result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The URDF text could not be parsed or describes something unsupported.
    #[error("URDF error: {0}")]
    Urdf(String),

    /// A link, joint or frame name that the model does not have.
    #[error("unknown {kind} '{name}'; valid names: {}", .available.join(", "))]
    UnknownName {
        /// "link", "frame", "joint", "robot", ...
        kind: &'static str,
        /// The name that was asked for.
        name: String,
        /// The names that exist.
        available: Vec<String>,
    },

    /// An input of the wrong size.
    #[error("expected {expected} {what}, got {got}")]
    SizeMismatch {
        /// What was counted, e.g. "joint values".
        what: String,
        /// The size the model needs.
        expected: usize,
        /// The size given.
        got: usize,
    },

    /// NaN or infinity in an input.
    #[error("{what} must be finite, got {value} at index {index}")]
    NonFinite {
        /// The input, e.g. "q".
        what: String,
        /// Index of the first non-finite entry.
        index: usize,
        /// The offending value.
        value: f64,
    },

    /// A parameter outside its valid range or otherwise unusable.
    #[error("invalid {name}: {reason}")]
    InvalidParameter {
        /// The parameter's name.
        name: String,
        /// Why it is invalid and what would be valid.
        reason: String,
    },

    /// A quantity is undefined at this configuration (e.g. the analytical
    /// Jacobian at gimbal lock, a closed-form inverse of a rank-deficient J).
    #[error("singular: {0}")]
    Singular(String),
}

/// Shorthand for `Result<T, diffik::Error>`.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub(crate) fn invalid(name: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidParameter { name: name.into(), reason: reason.into() }
    }
}

/// Checks that `values` has `expected` entries, all finite.
pub(crate) fn check_vector(what: &str, values: &[f64], expected: usize) -> Result<()> {
    if values.len() != expected {
        return Err(Error::SizeMismatch { what: what.to_string(), expected, got: values.len() });
    }
    check_finite(what, values)
}

/// Checks that every entry of `values` is finite.
pub(crate) fn check_finite(what: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NonFinite { what: what.to_string(), index, value: values[index] }),
        None => Ok(()),
    }
}
