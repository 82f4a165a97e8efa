//! Build `MaizeLab.fmu`:
//!
//! ```text
//! cargo run -p maizedem-fmu --bin build-fmu --release -- [OUT_DIR] [--so PATH]
//! ```
//!
//! Cargo builds the cdylib (`libmaizedem_fmu.so`) next to this binary as part of the same
//! command; it is zipped with modelDescription.xml and documentation/index.html (both
//! generated from the variable table) into `OUT_DIR/MaizeLab.fmu` (default `out/fmu`). Beside it,
//! `OUT_DIR/MaizeLab.fmi2-exports.h`: the C prototypes of the exports (fmi2::abi).

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut out = PathBuf::from("out/fmu");
    let mut so: Option<PathBuf> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--so" => so = args.next().map(PathBuf::from),
            "-h" | "--help" => {
                println!("usage: build-fmu [OUT_DIR] [--so PATH_TO_CDYLIB]");
                return ExitCode::SUCCESS;
            }
            _ => out = PathBuf::from(a),
        }
    }
    // Built by the same cargo command: as a dependency of this binary the cdylib stays in
    // `deps/` next to it (it is uplifted beside it when the library is built directly).
    let so = so.unwrap_or_else(|| {
        let exe = std::env::current_exe().unwrap_or_default();
        let dir = exe.parent().unwrap_or(std::path::Path::new(".")).to_path_buf();
        let name = maizedem_fmu::package::cdylib_name();
        let candidates = [dir.join("deps").join(&name), dir.join(&name)];
        let newest = candidates
            .iter()
            .filter_map(|p| std::fs::metadata(p).and_then(|m| m.modified()).ok().map(|t| (t, p.clone())))
            .max_by_key(|(t, _)| *t);
        newest.map(|(_, p)| p).unwrap_or_else(|| candidates[0].clone())
    });
    match maizedem_fmu::package::write_fmu(&so, &out) {
        Ok(p) => {
            // The C prototypes of the exports, from the export table, for the ABI check
            // against the standard's fmi2Functions.h (tests/fmu/test_abi.py).
            let h = p.with_file_name("MaizeLab.fmi2-exports.h");
            if let Err(e) = std::fs::write(&h, maizedem_fmu::fmi2::abi::c_header()) {
                eprintln!("build-fmu: cannot write {}: {e}", h.display());
                return ExitCode::FAILURE;
            }
            println!("{}", p.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("build-fmu: {e}");
            ExitCode::FAILURE
        }
    }
}
