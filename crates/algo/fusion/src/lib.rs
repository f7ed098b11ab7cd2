//! The grouped pose graph of the paper: IMU, registration and robot edges, self-calibration, solved with f2e_solver.
