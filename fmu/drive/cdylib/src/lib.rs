//! The MaizeDrive FMU binary: the 44 fmi2 symbols of [`maizedem_fmu_drive::MaizeDrive`]
//! (one FMU = one shared library; see fmu/README.md).

maizedem_fmi2::fmi2_export!(maizedem_fmu_drive::MaizeDrive);
