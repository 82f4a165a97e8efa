//! Every parameter name the core puts in an `InvalidParameter` error has its allowed range in
//! `error::allowed_range`, so every such message says what the value must be.

use std::path::Path;

/// The string literals after `pattern` in `text`.
fn names_after<'a>(text: &'a str, pattern: &str) -> Vec<&'a str> {
    text.match_indices(pattern).filter_map(|(i, _)| text[i + pattern.len()..].split('"').next()).collect()
}

fn sources(dir: &Path, out: &mut Vec<(String, String)>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push((p.display().to_string(), std::fs::read_to_string(&p).unwrap()));
        }
    }
}

#[test]
fn every_invalid_parameter_name_has_its_range() {
    let mut files = Vec::new();
    sources(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"), &mut files);
    let mut names = Vec::new();
    for (path, text) in &files {
        for pattern in ["InvalidParameter { name: \"", "check_finite(\""] {
            names.extend(names_after(text, pattern).into_iter().map(|n| (n.to_string(), path.clone())));
        }
    }
    assert!(names.len() > 30, "found only {} names: the patterns no longer match the sources", names.len());
    let missing: Vec<_> = names.iter().filter(|(n, _)| maizedem_core::error::allowed_range(n).is_none()).collect();
    assert!(missing.is_empty(), "names without an allowed range in error::allowed_range: {missing:?}");
}

#[test]
fn the_message_names_the_field_its_value_and_its_range() {
    let e = maizedem_core::Error::InvalidParameter { name: "material.poisson_ratio", value: 0.7 };
    assert_eq!(e.to_string(), "invalid parameter material.poisson_ratio = 0.7: it must be in (−1, 0.5)");
}
