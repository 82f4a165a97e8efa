//! maizedem-run from the command line: `--param` overrides reach the physics, `--list-params`
//! shows them, and a bad override is refused with a message and exit status 2.

use std::process::Command;

fn run(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_maizedem-run")).args(args).output().expect("maizedem-run starts")
}

/// Last CSV row's value of column `name`.
fn last_value(csv: &str, name: &str) -> f64 {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    let last = lines.last().expect("a data row");
    last.split(',').nth(col).expect("value").parse().expect("number")
}

/// Combined modulus E* of the hertz_impact sphere (ν 0.35) on its steel plane (200 GPa, ν 0.3).
fn e_star(e_grain: f64) -> f64 {
    1.0 / ((1.0 - 0.35f64.powi(2)) / e_grain + (1.0 - 0.3f64.powi(2)) / 2.0e11)
}

#[test]
fn param_override_changes_the_hertz_peak_as_theory_says() {
    let dir = std::env::temp_dir().join(format!("maizedem-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let peak = |e: Option<f64>| -> f64 {
        let csv = dir.join(format!("run-{}.csv", e.map_or(0.0, |v| v)));
        let mut args = vec!["hertz_impact".to_string(), "--prints".into(), "50".into(), "--csv".into(), csv.display().to_string()];
        if let Some(v) = e {
            args.push("--param".into());
            args.push(format!("material.grain.youngs_modulus={v:e}"));
        }
        let out = run(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(out.status.success(), "maizedem-run failed: {}", String::from_utf8_lossy(&out.stderr));
        last_value(&std::fs::read_to_string(&csv).unwrap(), "peak_force")
    };
    let (base, stiff) = (peak(None), peak(Some(4.0 * 2.7e8)));
    // Same mass and speed: F_max = 4/3 E* √r δ_max^1.5 with δ_max ∝ E*^(-2/5), so F_max ∝ E*^(2/5).
    let expected = (e_star(4.0 * 2.7e8) / e_star(2.7e8)).powf(0.4);
    let ratio = stiff / base;
    assert!((ratio / expected - 1.0).abs() < 5e-3, "peak ratio {ratio:.5} vs Hertz {expected:.5}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn list_params_shows_an_override_and_a_bad_one_is_refused() {
    let out = run(&["hertz_impact", "--param", "interaction.grain.steel.static_friction=0.25", "--list-params"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.lines().any(|l| l.starts_with("interaction.grain.steel.static_friction = 2.5e-1 ")), "{text}");

    for (bad, says) in [("material.nothing.density=1", "no parameter"), ("numerics.dt=fast", "not a number"), ("numerics.dt", "NAME=VALUE")] {
        let out = run(&["hertz_impact", "--param", bad]);
        assert_eq!(out.status.code(), Some(2), "{bad} was accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{bad}: stderr '{err}' does not say '{says}'");
    }
}
