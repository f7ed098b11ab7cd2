//! Composes the algorithms: configuration, pose-graph construction, reconstruct, evaluate.
