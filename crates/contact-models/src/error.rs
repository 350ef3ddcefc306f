//! Typed parameter errors.

use thiserror::Error;

/// A model coefficient that is non-finite, negative or inconsistent.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{name} = {value}: {reason}")]
pub struct ParamError {
    /// Parameter name as in the configuration (`section.key`).
    pub name: &'static str,
    /// Offending value.
    pub value: f64,
    /// Why it is rejected.
    pub reason: String,
}
