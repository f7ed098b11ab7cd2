//! Test helpers: check any factor's analytic Jacobians against central
//! differences through the variables' own retraction.

use crate::factor::Factor;
use crate::values::Values;
use nalgebra::DVector;

/// Panics (this is for tests) unless every Jacobian of `factor` at `values`
/// matches the central difference of `δ ↦ r(x_k ⊞ δ)` to `tol` (relative to the
/// larger of 1 and the Jacobian's largest entry).
pub fn assert_factor_jacobians(factor: &dyn Factor, values: &Values, tol: f64) {
    let lin = match factor.linearize(values) {
        Ok(lin) => lin,
        Err(e) => panic!("linearize failed: {e}"),
    };
    let keys = factor.keys();
    assert_eq!(lin.jacobians.len(), keys.len(), "one Jacobian per key");
    assert_eq!(lin.residual.len(), factor.residual_dim(), "residual_dim");
    for (key, analytic) in keys.iter().zip(&lin.jacobians) {
        let dim = match values.dim(*key) {
            Ok(d) => d,
            Err(e) => panic!("{e}"),
        };
        let residual_at = |delta: &DVector<f64>| -> DVector<f64> {
            let perturbed = match values.with_retracted(*key, delta.as_slice()) {
                Ok(v) => v,
                Err(e) => panic!("{e}"),
            };
            match factor.residual(&perturbed) {
                Ok(r) => r,
                Err(e) => panic!("residual failed: {e}"),
            }
        };
        f2e_geom::testing::assert_jacobian_numeric(
            residual_at,
            &DVector::zeros(dim),
            analytic,
            tol,
        );
    }
}
