//! # maizedem-lab
//!
//! The std side of maizedem: scenario files (TOML) that describe a world, what a master
//! drives and what is reported, the verification scenarios with their analytic answers,
//! and a [`Run`] that steps a built scenario. The C ABI (`maizedem-ffi`) and the FMUs
//! (`maizedem-fmu`) are thin layers over this crate.

pub mod error;
pub mod experiment;
pub mod plant;
pub mod run;
pub mod scenario;
pub mod verify;

pub use error::LabError;
pub use run::Run;
pub use scenario::{Check, InputSpec, OutputSpec, ParameterInfo, Scenario};
