//! # maizedem-lab
//!
//! The std side of maizedem: scenario files (TOML) that describe a world, what a master
//! drives and what is reported, the verification scenarios with their analytic answers,
//! and a [`Run`] that steps a built scenario. The C ABI (`maizedem-ffi`) and the FMUs
//! (`maizedem-fmu`) are thin layers over this crate: both build through [`RunSpec`].
//!
//! Modules, lowest first (each uses only those above it): [`error`]; [`scenario`] (the
//! data format); [`plant`] (the plant builder); [`experiment`] (the virtual laboratory, each
//! experiment a scenario file); [`catalogue`] (a name → a scenario); [`run`] (a scenario →
//! a world, stepped); [`verify`] (analytic answers); [`spec`] (what a run is made from).

pub mod catalogue;
pub mod error;
pub mod experiment;
pub mod plant;
pub mod run;
pub mod scenario;
pub mod spec;
pub mod verify;

pub use catalogue::load;
pub use error::LabError;
pub use run::{default_memory_budget, Run};
pub use scenario::{InputSpec, OutputSpec, ParameterInfo, Scenario};
pub use spec::RunSpec;
pub use verify::Check;
