//! # maizedem-fmu-drive
//!
//! `MaizeDrive`: the drivetrain of one stalk roller as an FMI 2.0 Co-Simulation model on the
//! shared layer `maizedem-fmi2`, with no physics shared with the DEM engine: an inverter-fed
//! electric motor with a speed–torque curve ([`motor`]), an ideal gear, the roller-shaft
//! inertia with viscous loss and a PI speed controller with back-calculation anti-windup
//! ([`pi`]), integrated by fixed-step RK4 sub-steps inside fmi2DoStep ([`drive`]). Parameter
//! defaults are data (`data/drive.toml`, [`params`]); [`model`] is the variable table and the
//! `Model`; [`package`] writes `MaizeDrive.fmu`. The FMU binary is the cdylib crate
//! `maizedem-fmu-drive-cdylib` (fmu/drive/cdylib), which exports the fmi2 symbols; this crate
//! exports none, so `build-fmu` can read its table. In-process tests call
//! `maizedem_fmi2::api::*::<MaizeDrive>`.

pub mod drive;
pub mod model;
pub mod motor;
pub mod package;
pub mod params;
pub mod pi;

pub use model::MaizeDrive;
