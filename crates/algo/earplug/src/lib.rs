//! The personalised earplug and its casting mould, built in a signed-distance grid from the ear model.
