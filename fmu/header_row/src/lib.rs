//! # maizedem-fmu-header-row
//!
//! `MaizeHeaderRow`: the header row unit of maizedem-lab (experiment `RU`, thesis 5.5 and
//! chapter 8; docs/row_unit.md) as an FMI 2.0 Co-Simulation model on the shared layer
//! `maizedem-fmi2`: the machine's speeds in, the plant's reactions on the unit out.
//! [`model`] is the variable table and the `Model` over
//! `maizedem_lab::experiment::ru::driver::RowUnit` (no physics here); [`package`] writes
//! `MaizeHeaderRow.fmu`. The input limits are data (`limits.toml`). The FMU binary is the
//! cdylib crate `maizedem-fmu-header-row-cdylib` (fmu/header_row/cdylib), which exports the
//! fmi2 symbols; this crate exports none, so `build-fmu` can read its table. In-process tests
//! call `maizedem_fmi2::api::*::<MaizeHeaderRow>`.

pub mod model;
pub mod package;

pub use model::MaizeHeaderRow;
