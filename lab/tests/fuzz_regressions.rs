//! Regression tests from fuzzing (fuzz/, docs/fuzzing.md): inputs the fuzzer found that
//! broke the lab, each with what it did before the fix.

use maizedem_core::{Error as CoreError, Store};
use maizedem_lab::{LabError, Run, Scenario};

/// Two chains whose sphere counts sum past `usize::MAX`. The capacity sums of the build
/// (particles, 16 contact slots per particle) overflowed: a panic ("attempt to multiply with
/// overflow", lab/src/run/build.rs) with overflow checks, and with wrapping arithmetic a
/// small capacity that passed the memory check. Now they saturate and the memory check
/// refuses the build before anything is allocated.
#[test]
fn chain_counts_that_overflow_the_capacity_sums_are_refused_by_the_memory_budget() {
    let chain = |name: &str| {
        format!(
            "[[chain]]\nname = \"{name}\"\nstart = [0.0, 0.0, 0.0]\ndirection = [1.0, 0.0, 0.0]\ncount = {}\nradius = 1.0e-3\nspacing = 2.0e-3\nmaterial = \"grain\"\nbond_class = \"beam\"\n",
            i64::MAX
        )
    };
    let text = format!(
        "[scenario]\nname = \"overflow\"\nduration = 0.1\n[[material]]\nname = \"grain\"\nyoungs_modulus = 1.0e8\npoisson_ratio = 0.3\ndensity = 1000.0\n[[bond_class]]\nname = \"beam\"\nyoungs_modulus = 1.0e9\npoisson_ratio = 0.3\nradius_multiplier = 1.0\n{}{}",
        chain("a"),
        chain("b")
    );
    let s = Scenario::from_toml_str(&text).unwrap();
    for budget in [1usize << 30, usize::MAX - 1] {
        let e = Run::build_within(&s, budget).err().expect("a world of 2^64 spheres cannot be built");
        let LabError::Core(CoreError::CapacityExceeded { store: Store::Memory, capacity, needed }) = e else { panic!("{e}") };
        assert_eq!((capacity, needed), (budget, usize::MAX), "the request saturates at usize::MAX bytes");
    }
}
