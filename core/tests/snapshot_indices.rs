//! Regression tests from fuzzing (fuzz/, target `state`): a snapshot whose checksum was
//! made to match but whose indices point outside the world must be refused by
//! `World::load_state`. Before the fix it loaded, and the next step panicked with an index
//! out of bounds (`stability_limit`: `materials[p.material]`; the clump contact stiffness:
//! `props[..][body.material]`, `clumps[p.clump]`) or, with break counts above the number of
//! bonds, an overflow of the u32 counter at the next break; through the C ABI that is
//! MAIZEDEM_ERROR_INTERNAL, through the FMU fmi2Fatal.

mod common;

use common::*;
use maizedem_core::checksum::fnv1a64;
use maizedem_core::*;

/// Two spheres over a floor: 1 material, no clump, 1 geometry body.
fn world() -> OwnedWorld {
    let mut w = common::world(2, 1, WorldConfig::default());
    let m = w.add_material(material(1e7, 0.3, 1000.0)).unwrap();
    w.add_sphere(SphereDesc::new(Vec3::new(0.0, 0.0, 0.01), 0.005, m)).unwrap();
    w.add_sphere(SphereDesc::new(Vec3::new(0.02, 0.0, 0.01), 0.005, m)).unwrap();
    let floor = w.add_geometry_body(GeometryBody::at(Vec3::new(0.0, 0.0, 0.0), m)).unwrap();
    w.add_shape(floor, Shape::Plane { point: Vec3::new(0.0, 0.0, 0.0), normal: Vec3::new(0.0, 0.0, 1.0) }).unwrap();
    w
}

// Layout (core/src/state.rs, version 3): header 36 B (magic u64, version u32, 6 counts u32),
// pair and wall-pair counts (2 × u64), then per particle 8 Vec3 + Quat + 4 f64 (256 B) and
// the u32 words material | type << 16, motion, clump; then the Verlet references (24 B per
// particle), clumps, bonds, pairs, wall pairs (none before the first step), geometry bodies
// (6 Vec3 + 2 Quat + 2 f64 = 224 B, then the u32 material).
const PARTICLES: usize = 36 + 16;
const PARTICLE: usize = 256 + 12;
const MATERIAL_OF_0: usize = PARTICLES + 256;
const MOTION_OF_0: usize = MATERIAL_OF_0 + 4;
const CLUMP_OF_0: usize = MOTION_OF_0 + 4;
const BODY_MATERIAL: usize = PARTICLES + 2 * PARTICLE + 2 * 24 + 224;
// Then the diagnostics: 6 f64, the step (u64), 6 u32 counts, the broken counts per class
// (MAX_BOND_CLASSES u32) and per mode (3 u32), the rebuilds (2 u64).
const DIAGNOSTICS: usize = BODY_MATERIAL + 4;
const STEP: usize = DIAGNOSTICS + 48;
const BROKEN_PER_MODE: usize = STEP + 8 + 24 + 4 * maizedem_core::bond::MAX_BOND_CLASSES;

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}

/// `snap` with the u32 at `at` replaced and the checksum made to match again.
fn forged(snap: &[u8], at: usize, value: u32) -> Vec<u8> {
    let mut b = snap.to_vec();
    b[at..at + 4].copy_from_slice(&value.to_le_bytes());
    let n = b.len() - 8;
    let sum = fnv1a64(&b[..n]);
    b[n..].copy_from_slice(&sum.to_le_bytes());
    b
}

#[test]
fn forged_snapshots_with_indices_outside_the_world_are_refused() {
    let mut w = world();
    let mut snap = vec![0u8; w.state_size()];
    let n = w.save_state(&mut snap).unwrap();
    snap.truncate(n);
    // The offsets are where the layout says (so the forgeries below change what they name).
    assert_eq!(u32_at(&snap, MATERIAL_OF_0), 0, "material | type << 16 of particle 0");
    assert_eq!(u32_at(&snap, MOTION_OF_0), 0, "motion code of particle 0 (Free)");
    assert_eq!(u32_at(&snap, CLUMP_OF_0), NONE, "clump of particle 0");
    assert_eq!(u32_at(&snap, BODY_MATERIAL), 0, "material of the floor");
    let before = w.state_hash();
    assert_eq!(u32_at(&snap, STEP), 0, "step count (low word)");
    assert_eq!(u32_at(&snap, BROKEN_PER_MODE), 0, "bonds broken in tension");
    for (what, at, value) in [
        ("particle material 7 of 1", MATERIAL_OF_0, 7),
        ("particle material 65535 of 1", MATERIAL_OF_0, 0xffff),
        ("a clump member with no clump", MOTION_OF_0, 3),
        ("a free particle in clump 0 of none", CLUMP_OF_0, 0),
        ("geometry material 1 of 1", BODY_MATERIAL, 1),
        // A break count above the bonds: the next break overflowed the u32 (fuzz target
        // `state`: "attempt to add with overflow" in break_bond).
        ("1 bond broken in tension of 0 bonds", BROKEN_PER_MODE, 1),
        ("step 2^63 (high word)", STEP + 4, 0x8000_0000),
    ] {
        let bad = forged(&snap, at, value);
        let r = w.load_state(&bad);
        assert!(matches!(r, Err(Error::BufferMismatch { .. })), "{what}: {r:?}");
        assert_eq!(w.state_hash(), before, "{what}: the world must be unchanged");
    }
    // The genuine snapshot still loads, and the world steps on.
    w.load_state(&snap).unwrap();
    w.step_n(10, 1e-6).unwrap();
}
