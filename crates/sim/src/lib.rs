//! Scan simulator: parametric ear and head, TrueDepth depth and colour, IMU, Niryo Ned, with ground truth.
