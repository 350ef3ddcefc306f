//! The aggregate reader's VTK parser; see `soot_fuzz::aggregate`.
#![no_main]

soot_fuzz::aggregate_target!(Vtk);
