//! The step on 1, 2 and 3 threads (feature `parallel`) gives bit-identical worlds: bonds that
//! load, break and turn into contacts, loose spheres and clumps landing on them, a floor.
#![cfg(feature = "parallel")]

mod common;

use common::*;
use maizedem_core::*;

/// With clumps and geometry the particles are damped in a pass of their own.
#[test]
fn any_thread_count_gives_the_same_bits() {
    same_bits_on_1_2_3_threads(true);
}

/// Without them, in the gather's pass.
#[test]
fn any_thread_count_gives_the_same_bits_without_bodies() {
    same_bits_on_1_2_3_threads(false);
}

fn same_bits_on_1_2_3_threads(bodies: bool) {
    let mut reference = None;
    for threads in [1, 2, 3] {
        let mut w = scene(threads, bodies);
        let dt = timestep::safe_dt(&w.stability_limit(), 0.5);
        let mut broken = 0;
        let mut contacts = 0;
        for _ in 0..1500 {
            w.step(dt).unwrap();
            broken += w.diagnostics().broken_this_step;
            contacts = contacts.max(w.diagnostics().contacts);
        }
        let d = *w.diagnostics();
        let got = (w.state_hash(), d.kinetic_energy.to_bits(), d.bond_energy.to_bits(), d.contact_energy.to_bits(), d.dissipated_energy.to_bits());
        println!("threads {threads}: hash {:016x}, broken {broken}, max contacts {contacts}, {d:?}", got.0);
        assert!(broken > 0 && contacts > 0 && (d.geometry_contacts > 0) == bodies, "the scene must break bonds and touch");
        match reference {
            None => reference = Some(got),
            Some(r) => assert_eq!(got, r, "{threads} threads differ from one"),
        }
    }
}

/// Changing the thread count between steps (as the C ABI and the FMU may) changes nothing.
#[test]
fn switching_threads_mid_run_gives_the_same_bits() {
    let run = |switch: &[usize]| {
        let mut w = scene(1, true);
        let dt = timestep::safe_dt(&w.stability_limit(), 0.5);
        for (k, &threads) in switch.iter().enumerate() {
            w.set_threads(threads).unwrap();
            assert_eq!(w.threads(), threads.max(1), "step block {k}");
            w.step_n(500, dt).unwrap();
        }
        w.state_hash()
    };
    assert_eq!(run(&[2, 1, 3]), run(&[1, 1, 1]));
}
