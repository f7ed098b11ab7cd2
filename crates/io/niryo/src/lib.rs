//! The Niryo Ned TCP protocol (port 40001): a client that drives the arm and a simulated robot that speaks it.
