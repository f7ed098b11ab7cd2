//! The Fit2Ear recording layout (read every accepted variant, write the canonical form), PLY, STL, 3MF and TUM files.
