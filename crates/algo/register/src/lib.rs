//! Point-cloud registration: depth to cloud, FPFH, RANSAC, ICP variants, information matrices.
