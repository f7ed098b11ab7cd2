//! TSDF fusion, marching cubes, mesh clean-up, the ear model, the earplug and its mould.
