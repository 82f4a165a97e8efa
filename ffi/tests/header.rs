//! The checked-in C header `include/maizedem.h` must be what cbindgen generates from the
//! crate with `ffi/cbindgen.toml`. cbindgen is used as a library (a dev-dependency), so the
//! check does not depend on anything installed by hand.
//!
//! Regenerate after changing the ABI:
//!
//! ```text
//! MAIZEDEM_BLESS=1 cargo test -p maizedem-ffi --test header
//! ```

use std::path::PathBuf;

fn generate() -> String {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("read ffi/cbindgen.toml");
    // Parsed from the crate's sources (lib.rs and the modules it declares).
    let bindings = cbindgen::Builder::new()
        .with_config(config)
        .with_crate(&dir)
        .generate()
        .expect("cbindgen failed to generate the header");
    let mut out = Vec::new();
    bindings.write(&mut out);
    String::from_utf8(out).expect("header is UTF-8")
}

#[test]
fn header_is_current() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../include/maizedem.h");
    let generated = generate();
    if std::env::var_os("MAIZEDEM_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &generated).expect("write include/maizedem.h");
        eprintln!("wrote {}", path.display());
        return;
    }
    let current = std::fs::read_to_string(&path).unwrap_or_default();
    if current != generated {
        let first = current
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .unwrap_or_else(|| current.lines().count().min(generated.lines().count()));
        panic!(
            "include/maizedem.h is out of date with ffi/src (first difference at line {}).\n\
             Regenerate it with:\n    MAIZEDEM_BLESS=1 cargo test -p maizedem-ffi --test header\n\
             and check in the result.",
            first + 1
        );
    }
}

#[test]
fn header_declares_the_abi() {
    let h = generate();
    for needle in [
        "#ifndef MAIZEDEM_H",
        "typedef struct MaizedemWorld MaizedemWorld;",
        "MAIZEDEM_OK = 0,",
        "MAIZEDEM_ERROR_INTERNAL = 9,",
        "enum MaizedemStatus maizedem_world_create_from_text(const char *toml, struct MaizedemWorld **out);",
        "const char *maizedem_last_error_message(void);",
        "extern \"C\" {",
    ] {
        assert!(h.contains(needle), "generated header lacks `{needle}`:\n{h}");
    }
}
