//! Marching cubes: a derived, crack-free case table ([`table`]), the
//! polygonising core shared with the TSDF ([`polygonise`]) and the dense-grid
//! entry point [`marching_cubes_dense`].

mod dense;
pub(crate) mod polygonise;
pub(crate) mod table;

pub use dense::marching_cubes_dense;
