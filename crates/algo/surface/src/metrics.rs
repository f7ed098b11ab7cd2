//! Surface quality against a reference: accuracy (reconstruction to
//! reference), completeness (reference to reconstruction), Chamfer, the 95th
//! percentile and the fractions within distance thresholds, inside a ball
//! around the ear; plus the visibility mask that restricts completeness to
//! the part of the reference the cameras could see.

mod sampling;
mod surface_metrics;
mod visibility;

pub use sampling::sample_surface;
pub use surface_metrics::{
    SurfaceMetrics, SurfaceMetricsConfig, ThresholdFractions, surface_metrics, surface_metrics_with,
};
pub use visibility::{VisibilityConfig, visible_triangles};
