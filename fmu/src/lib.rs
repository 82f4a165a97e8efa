//! # maizedem-fmu
//!
//! The `MaizeLab` FMI 2.0 Co-Simulation FMU (the virtual laboratory on `maizedem_lab::Run`) and
//! the `build-fmu` binary that packages every FMU of the workspace
//! (`cargo run -p maizedem-fmu --bin build-fmu --release -- out/fmu/`). [`fmi2`] is the shared
//! layer (crate `maizedem-fmi2`, re-exported); [`model`] is the MaizeLab model; [`package`]
//! writes `MaizeLab.fmu`.
//!
//! The cdylib exports the fmi2 symbols of `MaizeLab` (one FMU = one shared library; the other
//! FMUs have cdylib crates of their own, see fmu/README.md); the rlib exposes the same functions
//! (`maizedem_fmu::fmi2DoStep`, ...) for in-process tests.

pub use maizedem_fmi2 as fmi2;
pub mod model;
pub mod package;

pub use model::MaizeLab;

maizedem_fmi2::fmi2_export!(crate::model::MaizeLab);
