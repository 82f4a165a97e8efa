//! Packaging of one FMU: modelDescription.xml (from the model's variable table),
//! `binaries/<platform>/<modelIdentifier>.<ext>` (the model's cdylib),
//! `documentation/index.html` and optional extra files, zipped into
//! `<out_dir>/<modelIdentifier>.fmu`; and finding the cdylib cargo built.
//!
//! One FMU is one shared library with the unprefixed fmi2 symbols, so every model has a cdylib
//! crate of its own that invokes [`fmi2_export!`](crate::fmi2_export) once; the `build-fmu`
//! binary (crate maizedem-fmu) packages each of them with [`write_fmu`].

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::log::CATEGORIES;
use crate::spec::Model;
use crate::xml::{self, escape};

/// FMI platform folder and shared-library suffix of the build target.
pub fn platform() -> (&'static str, &'static str) {
    if cfg!(target_os = "windows") {
        ("win64", "dll")
    } else if cfg!(target_os = "macos") {
        ("darwin64", "dylib")
    } else {
        ("linux64", "so")
    }
}

/// File name cargo gives the cdylib of the library `lib_name` (`libmaizedem_fmu.so` on Linux
/// for `maizedem_fmu`).
pub fn cdylib_name(lib_name: &str) -> String {
    let (_, ext) = platform();
    if cfg!(target_os = "windows") {
        format!("{lib_name}.{ext}")
    } else {
        format!("lib{lib_name}.{ext}")
    }
}

/// The cdylib `lib_name` built by the same cargo command as the running executable: as a
/// dependency it stays in `deps/` next to it (it is uplifted beside it when the library is
/// built directly); the newer of the two.
pub fn find_cdylib(lib_name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap_or_default();
    let dir = exe.parent().unwrap_or(Path::new(".")).to_path_buf();
    let name = cdylib_name(lib_name);
    let candidates = [dir.join("deps").join(&name), dir.join(&name)];
    let newest = candidates
        .iter()
        .filter_map(|p| std::fs::metadata(p).and_then(|m| m.modified()).ok().map(|t| (t, p.clone())))
        .max_by_key(|(t, _)| *t);
    newest.map(|(_, p)| p).unwrap_or_else(|| candidates[0].clone())
}

/// documentation/index.html: title, description, identifier and GUID, the model's own rules
/// (`rules_html`), the capability flags, the log categories, the variable table, then
/// `appendix_html` (e.g. MaizeLab's built-in scenarios).
pub fn documentation<M: Model>(rules_html: &str, appendix_html: &str) -> String {
    let info = M::info();
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{name}</title>\n<style>body{{font-family:sans-serif;max-width:70em;margin:auto}}table{{border-collapse:collapse}}td,th{{border:1px solid #aaa;padding:2px 6px;vertical-align:top}}</style></head><body>\n<h1>{name} {ver}</h1>\n<p>{desc}</p>\n<p>FMI 2.0 Co-Simulation, modelIdentifier <code>{id}</code>, GUID <code>{guid}</code>.</p>\n",
        name = escape(info.model_name),
        ver = escape(info.version),
        desc = escape(info.description),
        id = escape(info.model_identifier),
        guid = escape(M::guid())
    );
    h.push_str(rules_html);
    let _ = writeln!(h, "<h2>Capability flags</h2>\n<ul>");
    for (k, v) in xml::capability_flags::<M>() {
        let _ = writeln!(h, "<li><code>{k}=\"{}\"</code></li>", escape(&v));
    }
    let _ = writeln!(h, "</ul>\n<h2>Log categories</h2>\n<ul>");
    for (n, _, d) in CATEGORIES {
        let _ = writeln!(h, "<li><code>{n}</code>: {}</li>", escape(d));
    }
    let _ = writeln!(
        h,
        "</ul><p>With loggingOn = fmi2False at instantiation only the status categories are on; fmi2SetDebugLogging changes them.</p>\n<h2>Variables</h2>"
    );
    h.push_str(&xml::html_variable_table::<M>());
    h.push_str(appendix_html);
    let _ = writeln!(h, "</body></html>");
    h
}

/// Write `<out_dir>/<modelIdentifier>.fmu` of model `M` from the cdylib at `so`:
/// modelDescription.xml, binaries/&lt;platform&gt;/&lt;modelIdentifier&gt;.&lt;ext&gt;,
/// documentation/index.html (`documentation_html`) and `extra` (archive path, bytes), through a
/// temporary file renamed at the end. Returns the path of the .fmu.
pub fn write_fmu<M: Model>(so: &Path, out_dir: &Path, documentation_html: &str, extra: &[(String, Vec<u8>)]) -> Result<PathBuf, String> {
    let info = M::info();
    xml::check_table::<M>()?;
    let binary = std::fs::read(so).map_err(|e| format!("cannot read the FMU binary {}: {e}", so.display()))?;
    std::fs::create_dir_all(out_dir).map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;
    let path = out_dir.join(format!("{}.fmu", info.model_identifier));
    let tmp = out_dir.join(format!(".{}.fmu.tmp", info.model_identifier));
    let (plat, ext) = platform();
    let mut entries: Vec<(String, &[u8], u32)> = Vec::new();
    let md = xml::model_description::<M>();
    entries.push(("modelDescription.xml".into(), md.as_bytes(), 0o644));
    entries.push((format!("binaries/{plat}/{}.{ext}", info.model_identifier), &binary, 0o755));
    entries.push(("documentation/index.html".into(), documentation_html.as_bytes(), 0o644));
    for (name, data) in extra {
        entries.push((name.clone(), data, 0o644));
    }
    write_zip(&tmp, &entries)?;
    std::fs::rename(&tmp, &path).map_err(|e| format!("cannot move {} to {}: {e}", tmp.display(), path.display()))?;
    Ok(path)
}

/// Write a zip archive of `(name, bytes, unix mode)` entries (deflated) to `path`.
pub fn write_zip(path: &Path, entries: &[(String, &[u8], u32)]) -> Result<(), String> {
    let f = std::fs::File::create(path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    let mut z = zip::ZipWriter::new(f);
    let err = |e: zip::result::ZipError| format!("zip {}: {e}", path.display());
    for (name, data, mode) in entries {
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .unix_permissions(*mode);
        z.start_file(name.as_str(), opts).map_err(err)?;
        z.write_all(data).map_err(|e| format!("zip {}: {e}", path.display()))?;
    }
    z.finish().map_err(err)?;
    Ok(())
}
