//! The bond kernel gives the same bits on every register set this CPU has (portable, SSE2,
//! AVX: `bond::lanes::Kernel`): a bonded block that loads, breaks and turns into contacts
//! under falling spheres and clumps, on a floor, stepped on each, ends in one state.

mod common;

use common::*;
use maizedem_core::bond::lanes::Kernel;
use maizedem_core::*;

#[test]
fn every_kernel_gives_the_same_bits() {
    let mut reference = None;
    let kernels = [Kernel::Portable, Kernel::Sse2, Kernel::Avx];
    let mut ran = 0;
    for kernel in kernels.into_iter().filter(|k| k.supported()) {
        let mut w = scene(1, true);
        w.set_bond_kernel(kernel).unwrap();
        assert_eq!(w.bond_kernel(), kernel);
        let dt = timestep::safe_dt(&w.stability_limit(), 0.5);
        let mut broken = 0;
        for _ in 0..1500 {
            w.step(dt).unwrap();
            broken += w.diagnostics().broken_this_step;
        }
        let d = *w.diagnostics();
        let got = (w.state_hash(), d.kinetic_energy.to_bits(), d.bond_energy.to_bits(), d.contact_energy.to_bits(), d.dissipated_energy.to_bits());
        println!("{kernel:?}: hash {:016x}, broken {broken}, {d:?}", got.0);
        assert!(broken > 0 && d.contacts > 0, "the scene must break bonds and touch");
        match reference {
            None => reference = Some(got),
            Some(r) => assert_eq!(got, r, "{kernel:?} differs from the portable kernel"),
        }
        ran += 1;
    }
    // The portable kernel always runs; on x86-64 SSE2 as well, so two or more were compared.
    assert!(ran >= if cfg!(target_arch = "x86_64") { 2 } else { 1 }, "{ran} kernels ran");
}
