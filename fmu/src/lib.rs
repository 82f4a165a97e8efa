//! # maizedem-fmu
//!
//! FMI 2.0 Co-Simulation FMUs of maizedem. [`fmi2`] is the shared layer (every fmi2 function,
//! the standard's state machine, logging, FMU state, modelDescription.xml from the variable
//! table); [`model`] is the `MaizeLab` virtual-laboratory model on `maizedem_lab::Run`;
//! [`package`] writes the `.fmu` (used by the `build-fmu` binary:
//! `cargo run -p maizedem-fmu --bin build-fmu --release -- out/fmu/`).
//!
//! The cdylib exports the fmi2 symbols of `MaizeLab`; the rlib exposes the same functions
//! (`maizedem_fmu::fmi2DoStep`, ...) for in-process tests.

pub mod fmi2;
pub mod model;
pub mod package;

pub use model::MaizeLab;

fmi2_export!(crate::model::MaizeLab);
