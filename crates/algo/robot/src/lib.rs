//! Niryo Ned / Ned2 kinematics from the URDF, hand-eye calibration.
