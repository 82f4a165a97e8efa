//! Build every FMU of the workspace:
//!
//! ```text
//! cargo run -p maizedem-fmu --bin build-fmu --release -- [OUT_DIR] [--so PATH]
//! ```
//!
//! Cargo builds each FMU's cdylib next to this binary as part of the same command (MaizeLab's is
//! this crate's own library; the others are dependencies of this crate that no code references,
//! so their fmi2 symbols never meet MaizeLab's). Each is zipped with its modelDescription.xml and
//! documentation/index.html (generated from its variable table) into `OUT_DIR/<NAME>.fmu`
//! (default `out/fmu`), and beside it `OUT_DIR/<NAME>.fmi2-exports.h`: the C prototypes of the
//! exports (maizedem_fmi2::abi, checked by tests/fmu/test_abi.py). The last line printed is the
//! path of MaizeLab.fmu (the pytest fixture reads it); every .fmu path is printed.
//!
//! `--so PATH` replaces MaizeLab's cdylib (the others are always found next to the binary).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// One FMU: name, library name of its cdylib, the writer of its .fmu.
struct Fmu {
    name: &'static str,
    lib: &'static str,
    write: fn(&Path, &Path) -> Result<PathBuf, String>,
}

/// Every FMU of the workspace; MaizeLab last (its path is the last line printed).
const FMUS: &[Fmu] = &[
    Fmu { name: "MaizeDrive", lib: maizedem_fmu_drive::package::LIB_NAME, write: maizedem_fmu_drive::package::write_fmu },
    Fmu { name: "MaizeHeaderRow", lib: maizedem_fmu_header_row::package::LIB_NAME, write: maizedem_fmu_header_row::package::write_fmu },
    Fmu { name: "MaizeLab", lib: maizedem_fmu::package::LIB_NAME, write: maizedem_fmu::package::write_fmu },
];

fn main() -> ExitCode {
    let mut out = PathBuf::from("out/fmu");
    let mut so: Option<PathBuf> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--so" => so = args.next().map(PathBuf::from),
            "-h" | "--help" => {
                println!("usage: build-fmu [OUT_DIR] [--so PATH_TO_MAIZELAB_CDYLIB]");
                return ExitCode::SUCCESS;
            }
            _ => out = PathBuf::from(a),
        }
    }
    for fmu in FMUS {
        let lib = match (&so, fmu.name) {
            (Some(p), "MaizeLab") => p.clone(),
            _ => maizedem_fmi2::package::find_cdylib(fmu.lib),
        };
        let p = match (fmu.write)(&lib, &out) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("build-fmu: {}: {e}", fmu.name);
                return ExitCode::FAILURE;
            }
        };
        // The C prototypes of the exports, from the export table, for the ABI check against the
        // standard's fmi2Functions.h (tests/fmu/test_abi.py).
        let h = p.with_file_name(format!("{}.fmi2-exports.h", fmu.name));
        if let Err(e) = std::fs::write(&h, maizedem_fmi2::abi::c_header(fmu.name)) {
            eprintln!("build-fmu: cannot write {}: {e}", h.display());
            return ExitCode::FAILURE;
        }
        println!("{}", p.display());
    }
    ExitCode::SUCCESS
}
