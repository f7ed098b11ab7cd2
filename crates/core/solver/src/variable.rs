//! Variables on manifolds and their typed handles.
//!
//! SE(3) and SO(3) retract by RIGHT perturbation (`x * exp(δ)`, `δ = [rho; phi]`
//! for SE(3)); vectors and scalars additively.

use f2e_geom::{Se3, So3, Vec3, Vec6};
use nalgebra::SVector;
use std::marker::PhantomData;

/// A value the solver can estimate: a manifold with a `DIM`-dimensional tangent.
pub trait Variable: Clone + Send + Sync + std::fmt::Debug + 'static {
    /// Tangent dimension.
    const DIM: usize;
    /// `self ⊞ delta`; `delta.len() == DIM`.
    fn retract(&self, delta: &[f64]) -> Self;
    /// Whether every component is finite.
    fn is_finite(&self) -> bool;
}

impl Variable for Se3 {
    const DIM: usize = 6;
    fn retract(&self, delta: &[f64]) -> Self {
        *self * Se3::exp(&Vec6::from_column_slice(delta))
    }
    fn is_finite(&self) -> bool {
        Se3::is_finite(self)
    }
}

impl Variable for So3 {
    const DIM: usize = 3;
    fn retract(&self, delta: &[f64]) -> Self {
        *self * So3::exp(&Vec3::from_column_slice(delta))
    }
    fn is_finite(&self) -> bool {
        self.to_xyzw().iter().all(|x| x.is_finite())
    }
}

impl<const N: usize> Variable for SVector<f64, N> {
    const DIM: usize = N;
    fn retract(&self, delta: &[f64]) -> Self {
        self + SVector::<f64, N>::from_column_slice(delta)
    }
    fn is_finite(&self) -> bool {
        self.iter().all(|x| x.is_finite())
    }
}

impl Variable for f64 {
    const DIM: usize = 1;
    fn retract(&self, delta: &[f64]) -> Self {
        self + delta[0]
    }
    fn is_finite(&self) -> bool {
        f64::is_finite(*self)
    }
}

/// An untyped variable handle (index into a [`crate::Problem`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VarKey(pub(crate) usize);

impl VarKey {
    /// The index of the variable in its problem.
    pub fn index(self) -> usize {
        self.0
    }
}

/// A typed handle to a variable of type `T`; a type mix-up is a compile error.
#[derive(Debug)]
pub struct VarId<T> {
    pub(crate) key: VarKey,
    _type: PhantomData<fn() -> T>,
}

impl<T> VarId<T> {
    pub(crate) fn new(index: usize) -> Self {
        Self {
            key: VarKey(index),
            _type: PhantomData,
        }
    }
    /// The untyped key.
    pub fn key(self) -> VarKey {
        self.key
    }
}

impl<T> Clone for VarId<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for VarId<T> {}
impl<T> PartialEq for VarId<T> {
    fn eq(&self, other: &Self) -> bool {
        self.key == other.key
    }
}
impl<T> Eq for VarId<T> {}

impl<T> From<VarId<T>> for VarKey {
    fn from(id: VarId<T>) -> VarKey {
        id.key
    }
}

/// Type-erased storage of one variable.
pub(crate) trait AnyVariable: Send + Sync + std::fmt::Debug {
    fn dim(&self) -> usize;
    fn retracted(&self, delta: &[f64]) -> Box<dyn AnyVariable>;
    fn finite(&self) -> bool;
    fn as_any(&self) -> &dyn std::any::Any;
    fn clone_box(&self) -> Box<dyn AnyVariable>;
}

impl<T: Variable> AnyVariable for T {
    fn dim(&self) -> usize {
        T::DIM
    }
    fn retracted(&self, delta: &[f64]) -> Box<dyn AnyVariable> {
        Box::new(self.retract(delta))
    }
    fn finite(&self) -> bool {
        self.is_finite()
    }
    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
    fn clone_box(&self) -> Box<dyn AnyVariable> {
        Box::new(self.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn se3_retract_is_right_perturbation() {
        let x = Se3::exp(&Vec6::new(0.3, -0.1, 0.2, 0.1, 0.5, -0.3));
        let d = [0.01, 0.02, -0.03, 0.04, -0.01, 0.02];
        let expected = x * Se3::exp(&Vec6::from_column_slice(&d));
        assert_relative_eq!(x.retract(&d).matrix(), expected.matrix(), epsilon = 1e-14);
        // Not the left perturbation.
        let left = Se3::exp(&Vec6::from_column_slice(&d)) * x;
        assert!((x.retract(&d).matrix() - left.matrix()).norm() > 1e-4);
    }

    #[test]
    fn vectors_retract_additively() {
        let v = Vec3::new(1.0, 2.0, 3.0);
        assert_relative_eq!(v.retract(&[0.5, -1.0, 0.0]), Vec3::new(1.5, 1.0, 3.0));
        assert_relative_eq!(2.0f64.retract(&[0.25]), 2.25);
    }
}
