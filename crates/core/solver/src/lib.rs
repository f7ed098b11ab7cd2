//! Sparse non-linear least squares on manifolds: typed variables, factors, robust kernels, Levenberg-Marquardt on a sparse Cholesky.
