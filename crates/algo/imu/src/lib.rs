//! IMU preintegration (Forster et al. 2017), bias model and the IMU factor.
