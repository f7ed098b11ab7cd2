//! ATE / RPE and evaluation against ground truth (being written).
