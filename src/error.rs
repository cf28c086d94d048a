//! The crate's typed error.

use thiserror::Error;

/// Everything that can go wrong in the algorithms of this crate.
///
/// Every variant names what was wrong, so that a shell around the library
/// (CLI, FMU) can report it without guessing.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum Error {
    /// A configuration parameter is out of its allowed range or not finite.
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// The parameter's name, as the user writes it.
        name: String,
        /// The offending value, formatted.
        value: String,
        /// What the allowed range is.
        reason: String,
    },
    /// A numerical computation failed or would produce non-finite numbers.
    #[error("numerical failure in {context}: {reason}")]
    Numerical {
        /// Where it happened.
        context: &'static str,
        /// What went wrong.
        reason: String,
    },
    /// A shell's record sink (a trace writer) failed; the run stopped.
    #[error("writing the run's records: {0}")]
    Sink(String),
    /// An input sample (control or measurement) is not finite.
    #[error("non-finite input `{name}` = {value}")]
    NonFiniteInput {
        /// The input's name.
        name: &'static str,
        /// The value received.
        value: f64,
    },
}

/// Result alias for this crate.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Shorthand for [`Error::InvalidParameter`].
    pub fn invalid(
        name: impl Into<String>,
        value: impl std::fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        Error::InvalidParameter {
            name: name.into(),
            value: compact(value.to_string()),
            reason: reason.into(),
        }
    }
}

/// A number that `Display` writes out in more than 21 digits (1e300 as 301
/// of them) in scientific notation instead; anything else as it is.
pub fn compact(text: String) -> String {
    match text.parse::<f64>() {
        Ok(v) if text.len() > 21 && v.is_finite() => format!("{v:e}"),
        _ => text,
    }
}

/// Checks that `value` is finite, naming `name` in the error.
pub(crate) fn finite(name: &str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::invalid(name, value, "must be finite"))
    }
}

/// Checks that a sample's output `y` and input `u` are finite, naming the
/// first that is not ([`Error::NonFiniteInput`]).
pub(crate) fn finite_sample(y: f64, u: f64) -> Result<()> {
    for (name, value) in [("y", y), ("u", u)] {
        if !value.is_finite() {
            return Err(Error::NonFiniteInput { name, value });
        }
    }
    Ok(())
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(name: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::invalid(name, value, "must be finite and > 0"))
    }
}

/// Checks that `value` is finite and not negative.
pub(crate) fn non_negative(name: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::invalid(name, value, "must be finite and >= 0"))
    }
}
