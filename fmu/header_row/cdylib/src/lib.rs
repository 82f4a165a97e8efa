//! The MaizeHeaderRow FMU binary: the 44 fmi2 symbols of
//! [`maizedem_fmu_header_row::MaizeHeaderRow`] (one FMU = one shared library; see fmu/README.md).

maizedem_fmi2::fmi2_export!(maizedem_fmu_header_row::MaizeHeaderRow);
