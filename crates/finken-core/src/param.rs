//! Validation of configuration values.

use core::fmt;

/// A configuration value that cannot be used, with the name of its field and the reason.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParamError {
    /// The field, as it is named in the configuration struct and in scenario files.
    pub field: &'static str,
    /// Why the value was refused.
    pub reason: &'static str,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "`{}`: {}", self.field, self.reason)
    }
}

impl core::error::Error for ParamError {}

/// Checks that `value` is finite and strictly positive.
pub fn positive(field: &'static str, value: f32) -> Result<f32, ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ParamError {
            field,
            reason: "must be a finite number greater than 0",
        })
    }
}

/// Checks that `value` is finite and not negative.
pub fn non_negative(field: &'static str, value: f32) -> Result<f32, ParamError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(ParamError {
            field,
            reason: "must be a finite number of at least 0",
        })
    }
}

/// Checks that `value` is finite.
pub fn finite(field: &'static str, value: f32) -> Result<f32, ParamError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ParamError {
            field,
            reason: "must be a finite number",
        })
    }
}
