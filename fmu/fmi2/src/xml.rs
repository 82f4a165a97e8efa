//! modelDescription.xml, the GUID and the variable table of documentation/index.html, all
//! generated from the model's [`ModelInfo`] and variable table (the one source of truth).

use std::fmt::Write;

use maizedem_core::checksum::{self, Fnv1a};

use super::log::CATEGORIES;
use super::spec::{Causality, Initial, Model, Start, VarType};

/// Escape text for an XML/HTML attribute or element.
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c => o.push(c),
        }
    }
    o
}

fn real(x: f64) -> String {
    // Rust's shortest round-trip form; valid xs:double ("0.0", "1e-6", "2.5").
    format!("{x:?}")
}

const BASE: [&str; 8] = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];

/// The capability flags written into `<CoSimulation>`: each is true to the code of the shared
/// layer (`fmi2::api`) and the model.
pub fn capability_flags<M: Model>() -> Vec<(&'static str, String)> {
    let info = M::info();
    vec![
        ("modelIdentifier", info.model_identifier.to_string()),
        ("needsExecutionTool", "false".into()),
        ("canHandleVariableCommunicationStepSize", info.variable_step.to_string()),
        ("canInterpolateInputs", "false".into()),
        ("maxOutputDerivativeOrder", "0".into()),
        ("canRunAsynchronuously", "false".into()),
        ("canBeInstantiatedOnlyOncePerProcess", "false".into()),
        ("canNotUseMemoryManagementFunctions", "true".into()),
        ("canGetAndSetFMUstate", "true".into()),
        ("canSerializeFMUstate", "true".into()),
        ("providesDirectionalDerivative", "false".into()),
    ]
}

fn render<M: Model>(guid: &str) -> String {
    let info = M::info();
    let vars = M::variables();
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(x, "<fmiModelDescription");
    let _ = writeln!(x, r#"  fmiVersion="2.0""#);
    let _ = writeln!(x, r#"  modelName="{}""#, escape(info.model_name));
    let _ = writeln!(x, r#"  guid="{}""#, escape(guid));
    let _ = writeln!(x, r#"  description="{}""#, escape(info.description));
    let _ = writeln!(x, r#"  author="{}""#, escape(info.author));
    let _ = writeln!(x, r#"  version="{}""#, escape(info.version));
    let _ = writeln!(x, r#"  license="{}""#, escape(info.license));
    let _ = writeln!(x, r#"  generationTool="{}""#, escape(info.generation_tool));
    let _ = writeln!(x, r#"  variableNamingConvention="flat""#);
    let _ = writeln!(x, r#"  numberOfEventIndicators="0">"#);
    let _ = write!(x, "  <CoSimulation");
    for (k, v) in capability_flags::<M>() {
        let _ = write!(x, "\n    {k}=\"{}\"", escape(&v));
    }
    let _ = writeln!(x, "/>");
    let _ = writeln!(x, "  <UnitDefinitions>");
    for u in info.units {
        let mut attrs = String::new();
        for (k, e) in BASE.iter().zip(u.base.iter()) {
            if *e != 0 {
                let _ = write!(attrs, r#" {k}="{e}""#);
            }
        }
        if attrs.is_empty() {
            let _ = writeln!(x, r#"    <Unit name="{}"/>"#, escape(u.name));
        } else {
            let _ = writeln!(x, r#"    <Unit name="{}"><BaseUnit{attrs}/></Unit>"#, escape(u.name));
        }
    }
    let _ = writeln!(x, "  </UnitDefinitions>");
    let _ = writeln!(x, "  <LogCategories>");
    for (n, _, d) in CATEGORIES {
        let _ = writeln!(x, r#"    <Category name="{n}" description="{}"/>"#, escape(d));
    }
    let _ = writeln!(x, "  </LogCategories>");
    if let Some((a, b)) = info.default_experiment {
        let _ = writeln!(x, r#"  <DefaultExperiment startTime="{}" stopTime="{}"/>"#, real(a), real(b));
    }
    let _ = writeln!(x, "  <ModelVariables>");
    for (i, v) in vars.iter().enumerate() {
        let _ = writeln!(x, "    <!-- index {} -->", i + 1);
        let _ = write!(
            x,
            r#"    <ScalarVariable name="{}" valueReference="{}" description="{}" causality="{}" variability="{}""#,
            escape(v.name),
            v.vr,
            escape(v.description),
            v.causality.name(),
            v.variability.name()
        );
        if let Some(i) = v.initial {
            let _ = write!(x, r#" initial="{}""#, i.name());
        }
        let _ = writeln!(x, ">");
        let mut el = String::new();
        let _ = write!(el, "<{}", v.ty.name());
        if let Some(u) = v.unit {
            let _ = write!(el, r#" unit="{}""#, escape(u));
        }
        match v.start {
            Start::None => {}
            Start::Real(r) => {
                let _ = write!(el, r#" start="{}""#, real(r));
            }
            Start::Integer(n) => {
                let _ = write!(el, r#" start="{n}""#);
            }
            Start::Boolean(b) => {
                let _ = write!(el, r#" start="{b}""#);
            }
            Start::String(s) => {
                let _ = write!(el, r#" start="{}""#, escape(s));
            }
        }
        let _ = writeln!(x, "      {el}/>");
        let _ = writeln!(x, "    </ScalarVariable>");
    }
    let _ = writeln!(x, "  </ModelVariables>");
    let _ = writeln!(x, "  <ModelStructure>");
    let _ = writeln!(x, "    <Outputs>");
    for (i, v) in vars.iter().enumerate() {
        if v.causality == Causality::Output {
            let _ = writeln!(x, r#"      <Unknown index="{}"/>"#, i + 1);
        }
    }
    let _ = writeln!(x, "    </Outputs>");
    let _ = writeln!(x, "    <InitialUnknowns>");
    for (i, v) in vars.iter().enumerate() {
        let out = v.causality == Causality::Output && matches!(v.effective_initial(), Initial::Approx | Initial::Calculated);
        if out || v.causality == Causality::CalculatedParameter {
            let _ = writeln!(x, r#"      <Unknown index="{}"/>"#, i + 1);
        }
    }
    let _ = writeln!(x, "    </InitialUnknowns>");
    let _ = writeln!(x, "  </ModelStructure>");
    let _ = writeln!(x, "</fmiModelDescription>");
    x
}


/// The GUID: a 128-bit FNV-1a hash of modelDescription.xml rendered without a GUID (so of
/// the variable table, the metadata with the version, the units and the capability flags),
/// written as `{8-4-4-4-12}`. Stable as long as none of those change.
pub fn compute_guid<M: Model>() -> String {
    let text = render::<M>("");
    let half = |basis| {
        let mut h = Fnv1a::with_basis(basis);
        h.bytes(text.as_bytes());
        h.finish()
    };
    let (a, b) = (half(checksum::OFFSET_BASIS), half(0x84222325_cbf29ce4));
    let h = ((a as u128) << 64) | b as u128;
    let s = format!("{h:032x}");
    format!("{{{}-{}-{}-{}-{}}}", &s[0..8], &s[8..12], &s[12..16], &s[16..20], &s[20..32])
}

/// modelDescription.xml.
pub fn model_description<M: Model>() -> String {
    render::<M>(M::guid())
}

/// An HTML table of the variables (for documentation/index.html).
pub fn html_variable_table<M: Model>() -> String {
    let mut h = String::new();
    let _ = writeln!(
        h,
        "<table>\n<tr><th>name</th><th>vr</th><th>type</th><th>causality</th><th>variability</th><th>unit</th><th>start</th><th>description</th></tr>"
    );
    for v in M::variables() {
        let start = match v.start {
            Start::None => String::new(),
            Start::Real(r) => real(r),
            Start::Integer(n) => n.to_string(),
            Start::Boolean(b) => b.to_string(),
            Start::String(s) => format!("\"{s}\""),
        };
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td><code>{}</code></td><td>{}</td></tr>",
            escape(v.name),
            v.vr,
            v.ty.name(),
            v.causality.name(),
            v.variability.name(),
            escape(v.unit.unwrap_or("")),
            escape(&start),
            escape(v.description)
        );
    }
    let _ = writeln!(h, "</table>");
    h
}

/// Consistency checks of a variable table (used by the tests): value references strictly
/// ascending, names unique, start values of the right type where the standard needs them,
/// units only on Reals and declared.
pub fn check_table<M: Model>() -> Result<(), String> {
    let vars = M::variables();
    let info = M::info();
    for w in vars.windows(2) {
        if w[0].vr >= w[1].vr {
            return Err(format!("value references not ascending at {} / {}", w[0].name, w[1].name));
        }
    }
    let mut names: Vec<&str> = vars.iter().map(|v| v.name).collect();
    names.sort();
    for w in names.windows(2) {
        if w[0] == w[1] {
            return Err(format!("duplicate name {}", w[0]));
        }
    }
    for v in vars {
        let needs_start = v.causality == Causality::Input || matches!(v.initial, Some(Initial::Exact | Initial::Approx));
        let ok_type = matches!(
            (v.ty, v.start),
            (_, Start::None)
                | (VarType::Real, Start::Real(_))
                | (VarType::Integer, Start::Integer(_))
                | (VarType::Boolean, Start::Boolean(_))
                | (VarType::String, Start::String(_))
        );
        if !ok_type {
            return Err(format!("{}: start of the wrong type", v.name));
        }
        if needs_start == matches!(v.start, Start::None) {
            return Err(format!("{}: start {} but needs_start = {needs_start}", v.name, if needs_start { "missing" } else { "given" }));
        }
        if let Some(u) = v.unit {
            if v.ty != VarType::Real {
                return Err(format!("{}: unit on a non-Real", v.name));
            }
            if !info.units.iter().any(|d| d.name == u) {
                return Err(format!("{}: unit {u} not declared", v.name));
            }
        }
    }
    Ok(())
}
