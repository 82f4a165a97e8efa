//! # maizedem-fmi2
//!
//! The shared FMI 2.0 Co-Simulation layer of the maizedem FMUs (in the style of the Modelica
//! Reference-FMUs: one fmi2 layer, thin models). An rlib with no exported symbols: each FMU is
//! a cdylib crate of its own that invokes [`fmi2_export!`](crate::fmi2_export) once for its
//! model (`maizedem-fmu`: MaizeLab; `maizedem-fmu-drive-cdylib`: MaizeDrive).
//!
//! - [`types`]: the C types of `fmi2TypesPlatform.h` / `fmi2FunctionTypes.h`;
//! - [`spec`]: what a model provides: the variable table (one source of truth), metadata and
//!   the [`Model`](spec::Model) trait;
//! - [`api`]: every fmi2 function, generic over the model: the standard's state machine,
//!   value-reference dispatch, FMU state get/set/serialize, `catch_unwind` on every entry;
//! - [`log`]: logging through the importer's callback, with categories;
//! - [`xml`]: modelDescription.xml and the GUID from the table;
//! - [`export`]: the [`fmi2_export!`](crate::fmi2_export) macro that exports the symbols, from
//!   one table of signatures;
//! - [`abi`]: C prototypes from the same table, to check against the standard's header;
//! - [`package`]: the .fmu archive of a model from its cdylib and its table.

pub mod abi;
pub mod api;
pub mod export;
pub mod log;
pub mod package;
pub mod spec;
pub mod types;
pub mod xml;
