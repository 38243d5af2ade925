//! Bad parameters: every numerics constructor checks its own inputs and says which one is wrong,
//! so the experiment plan can name the field of the file it came from.

/// A parameter outside its range (bad input, never a bug): its name as the owning struct spells
/// it, and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct ParamError {
    /// The parameter as the owning struct spells it.
    pub field: &'static str,
    /// What is wrong, with the value.
    pub message: String,
}

/// `Ok` when `ok`, else the error for `field` with the message `why()`.
pub fn require(
    ok: bool,
    field: &'static str,
    why: impl FnOnce() -> String,
) -> Result<(), ParamError> {
    if ok {
        Ok(())
    } else {
        Err(ParamError {
            field,
            message: why(),
        })
    }
}
