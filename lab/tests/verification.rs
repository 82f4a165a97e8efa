//! Every built-in verification scenario reproduces its analytic answer (computed from
//! the scenario's own parameters) within the scenario's tolerance.

use maizedem_lab::{catalogue, verify};

#[test]
fn builtin_scenarios_match_their_analytic_answers() {
    let mut failures = Vec::new();
    for name in catalogue::builtin_names() {
        let s = catalogue::builtin(name).unwrap();
        let outcomes = verify::run_checks(&s).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(!outcomes.is_empty(), "{name} has no check");
        for o in outcomes {
            println!("{name:<18} {:<22} analytic {:e} simulated {:e} ({})", o.check.output, o.check.expected, o.simulated, o.passed);
            if !o.passed {
                failures.push(format!("{name}/{}: expected {:e}, got {:e}", o.check.output, o.check.expected, o.simulated));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
