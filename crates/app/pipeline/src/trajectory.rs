//! Recording -> camera trajectory (being written).
