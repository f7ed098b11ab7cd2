//! The current estimate of every variable of a problem.

use crate::error::SolverError;
use crate::variable::{AnyVariable, VarId, VarKey, Variable};

/// Values of all variables, indexed by [`VarKey`].
#[derive(Debug, Default)]
pub struct Values {
    pub(crate) vars: Vec<Box<dyn AnyVariable>>,
}

impl Clone for Values {
    fn clone(&self) -> Self {
        Self {
            vars: self.vars.iter().map(|v| v.clone_box()).collect(),
        }
    }
}

impl Values {
    /// The value of a typed variable.
    pub fn get<T: Variable>(&self, id: VarId<T>) -> Result<&T, SolverError> {
        self.vars
            .get(id.key.0)
            .and_then(|v| v.as_any().downcast_ref::<T>())
            .ok_or(SolverError::UnknownVariable(id.key.0))
    }

    /// Tangent dimension of a variable.
    pub fn dim(&self, key: VarKey) -> Result<usize, SolverError> {
        self.vars
            .get(key.0)
            .map(|v| v.dim())
            .ok_or(SolverError::UnknownVariable(key.0))
    }

    /// Number of variables.
    pub fn len(&self) -> usize {
        self.vars.len()
    }

    /// Whether there are no variables.
    pub fn is_empty(&self) -> bool {
        self.vars.is_empty()
    }

    /// A copy with one variable retracted by `delta` (used by numeric checks).
    pub fn with_retracted(&self, key: VarKey, delta: &[f64]) -> Result<Values, SolverError> {
        let mut out = self.clone();
        let v = out
            .vars
            .get_mut(key.0)
            .ok_or(SolverError::UnknownVariable(key.0))?;
        if delta.len() != v.dim() {
            return Err(SolverError::BadLinearization {
                kind: "retract",
                reason: format!(
                    "delta of length {} for a {}-D variable",
                    delta.len(),
                    v.dim()
                ),
            });
        }
        *v = v.retracted(delta);
        Ok(out)
    }

    pub(crate) fn set<T: Variable>(&mut self, id: VarId<T>, value: T) -> Result<(), SolverError> {
        let slot = self
            .vars
            .get_mut(id.key.0)
            .ok_or(SolverError::UnknownVariable(id.key.0))?;
        if slot.as_any().downcast_ref::<T>().is_none() {
            return Err(SolverError::UnknownVariable(id.key.0));
        }
        *slot = Box::new(value);
        Ok(())
    }
}
