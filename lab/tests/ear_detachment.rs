//! ED on the default set of the coarse resolution (calibrated-coarse, the one the main job
//! runs, S_T fitted by `calibrate --ed-only`): the shank–ear bond breaks within the stroke,
//! and the detachment force the testing machine would have recorded (means over its 100 Hz
//! samples) lies in the measured 457.3 N ± 58.2 N (4.2.6, pooled mean and its 95 % interval,
//! data/measurements.toml [ED]); the every-step peak, which holds sub-sample impacts, is not
//! below it. One run, ~1 min.

use maizedem_lab::experiment::{self, Options};
use maizedem_lab::Scenario;

#[test]
fn recorded_detachment_force_is_in_the_measured_interval() {
    let measured: toml::Table = toml::from_str(include_str!("../../data/measurements.toml")).unwrap();
    let ed = &measured["ED"];
    let (mean, ci) = (ed["pooled_mean_N"].as_float().unwrap(), ed["pooled_ci95_N"].as_float().unwrap());
    let s = Scenario::from_file(experiment::build("ED", &Options::parse("resolution=coarse").unwrap()).unwrap()).unwrap();
    let mut r = maizedem_lab::Run::build(&s).unwrap();
    r.advance(s.duration()).unwrap();
    let out = |n: &str| r.output(r.output_index(n).unwrap()).unwrap();
    let (recorded, instant, at) = (out("detachment_force"), out("detachment_force_instant"), out("detachment_displacement"));
    println!("ED: recorded {recorded:.1} N, every step {instant:.1} N, at {:.1} mm", at * 1e3);
    assert_eq!(out("shank_ear_intact"), 0.0, "the shank–ear bond held over the whole stroke");
    assert!((recorded - mean).abs() <= ci, "recorded detachment force {recorded:.1} N outside {mean} ± {ci} N");
    assert!(instant >= recorded, "every-step peak {instant:.1} N below the recorded {recorded:.1} N");
}
