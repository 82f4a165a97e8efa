//! Fixed capacities: typed errors instead of panics, nothing dropped, and no heap
//! allocation while stepping (counting global allocator).

mod common;
use common::*;
use maizedem_core::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Counts allocations made on the thread that switched counting on.
struct Counting;
thread_local! {
    static ON: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if ON.with(|o| o.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if ON.with(|o| o.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.realloc(p, l, n) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

const R: f64 = 1e-3;
/// Time step of the column (s).
const DT: f64 = 2e-7;

/// A bonded, breakable column of spheres falling onto a plane and a cylinder.
fn column(cap_contacts: usize) -> OwnedWorld {
    let cap = Capacity { particles: 64, clumps: 1, bonds: 256, contacts: cap_contacts, geometry_contacts: 256, geometry_bodies: 2, shapes: 4 };
    let mut w = World::new(WorldBuffers::with_capacity(&cap), WorldConfig::default()).unwrap();
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    let steel = w.add_material(material(2e11, 0.3, 7850.0)).unwrap();
    w.set_interaction(m, steel, Interaction { restitution: 0.5, static_friction: 0.5, rolling_friction: 0.01, modulus_scale: 1.0 }).unwrap();
    let c = w
        .add_bond_class(BondClass { tensile_strength: 1e5, shear_strength: 1e5, strength_cov: [0.2; 3], damping: 0.3, ..BondClass::elastic(1e8, 0.3) })
        .unwrap();
    for k in 0..40 {
        let x = Vec3::new((k % 2) as f64 * 2.0 * R, ((k / 2) % 2) as f64 * 2.0 * R, (k / 4) as f64 * 2.0 * R + 1.02 * R);
        w.add_sphere(SphereDesc::new(x, R, m).velocity(Vec3::new(0.0, 0.0, -2.0))).unwrap();
    }
    // Loose spheres beside the column, free to collide.
    for k in 0..8 {
        w.add_sphere(SphereDesc::new(Vec3::new(6.0 * R, 2.1 * R * k as f64, 3.0 * R), R, m)).unwrap();
    }
    w.form_bonds(1.05, |_, _| Some(c)).unwrap();
    let floor = w.add_geometry_body(GeometryBody::at(Vec3::zeros(), steel)).unwrap();
    w.add_shape(floor, Shape::Plane { point: Vec3::zeros(), normal: Vec3::z() }).unwrap();
    w.add_shape(floor, Shape::Cylinder { center: Vec3::new(2.0 * R, 3.0 * R, 0.0), axis: Vec3::y(), radius: R, half_length: 10.0 * R })
        .unwrap();
    w.set_gravity(Vec3::new(0.0, 0.0, -9.81)).unwrap();
    w
}

#[test]
fn no_allocation_while_stepping() {
    let mut w = column(2048);
    w.step(DT).unwrap();
    let rebuilds_before = w.diagnostics().rebuilds;
    ON.with(|o| o.set(true));
    let mut result = Ok(());
    let mut wall_contacts = 0;
    for _ in 0..1000 {
        result = result.and(w.step(DT));
        wall_contacts = wall_contacts.max(w.diagnostics().geometry_contacts);
    }
    // Snapshots into a caller buffer do not allocate either.
    let mut buf = [0u8; 64 * 1024];
    let saved = w.save_state(&mut buf);
    ON.with(|o| o.set(false));
    result.unwrap();
    saved.unwrap();
    let d = w.diagnostics();
    let allocations = COUNT.with(|c| c.get());
    println!(
        "1000 steps: {allocations} allocations; rebuilds {:?} → {:?}, contacts {}, geometry contacts (max) {wall_contacts}, broken {}",
        rebuilds_before, d.rebuilds, d.contacts, d.broken_total()
    );
    assert_eq!(allocations, 0);
    // The steps exercised what could allocate: list rebuilds, contacts, breakage.
    assert!(d.rebuilds[0] > rebuilds_before[0]);
    assert!(wall_contacts > 0 && d.broken_total() > 0);
}

#[test]
fn contact_overflow_is_reported_and_nothing_changes() {
    let mut w = column(4);
    let before = w.state_hash();
    match w.step(DT) {
        Err(Error::CapacityExceeded { store: Store::Contacts, capacity: 4, needed }) => {
            println!("contacts needed {needed}, capacity 4");
            assert!(needed > 4);
        }
        other => panic!("expected a contact-capacity error, got {other:?}"),
    }
    assert_eq!(w.state_hash(), before, "a refused step must not change the state");
    assert_eq!(w.time(), 0.0);
    // It keeps refusing (does not silently drop contacts).
    assert!(w.step(DT).is_err());
}

#[test]
fn inserting_past_capacity_is_a_typed_error() {
    let cap = Capacity { particles: 2, clumps: 0, bonds: 1, contacts: 4, geometry_contacts: 1, geometry_bodies: 0, shapes: 0 };
    let mut w = World::new(WorldBuffers::with_capacity(&cap), WorldConfig::default()).unwrap();
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    let c = w.add_bond_class(BondClass::elastic(1e8, 0.3)).unwrap();
    w.add_sphere(SphereDesc::new(Vec3::zeros(), R, m)).unwrap();
    w.add_sphere(SphereDesc::new(Vec3::new(2.0 * R, 0.0, 0.0), R, m)).unwrap();
    let e = w.add_sphere(SphereDesc::new(Vec3::new(4.0 * R, 0.0, 0.0), R, m)).unwrap_err();
    assert_eq!(e, Error::CapacityExceeded { store: Store::Particles, capacity: 2, needed: 3 });
    assert!(matches!(w.add_clump(&[Vec3::zeros()], &[R], m, 0, ClumpMass::Total(1.0), Motion::Free), Err(Error::CapacityExceeded { .. })));
    assert!(matches!(w.add_geometry_body(GeometryBody::at(Vec3::zeros(), m)), Err(Error::CapacityExceeded { store: Store::GeometryBodies, .. })));
    w.add_bonds(&[(0, 1, c)]).unwrap();
    assert!(matches!(w.add_bonds(&[(0, 1, c)]), Err(Error::CapacityExceeded { store: Store::Bonds, .. })));
    // Bad input: NaN, bad index, duplicate bond.
    assert!(matches!(w.add_sphere(SphereDesc::new(Vec3::new(f64::NAN, 0.0, 0.0), R, m)), Err(Error::InvalidParameter { .. })));
    for bad in [-1.0, 0.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(w.step(bad), Err(Error::InvalidParameter { name: "dt", .. })), "dt {bad}");
    }
    assert_eq!(w.time(), 0.0);
    assert!(matches!(w.set_external_load(9, Vec3::zeros(), Vec3::zeros()), Err(Error::InvalidIndex { store: Store::Particles, index: 9 })));
}

#[test]
fn formation_overflow_adds_nothing() {
    let cap = Capacity { particles: 8, clumps: 0, bonds: 3, contacts: 64, geometry_contacts: 1, geometry_bodies: 0, shapes: 0 };
    let mut w = World::new(WorldBuffers::with_capacity(&cap), WorldConfig::default()).unwrap();
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    let c = w.add_bond_class(BondClass::elastic(1e8, 0.3)).unwrap();
    for k in 0..6 {
        w.add_sphere(SphereDesc::new(Vec3::new(2.0 * R * k as f64, 0.0, 0.0), R, m)).unwrap();
    }
    let e = w.form_bonds(1.05, |_, _| Some(c)).unwrap_err();
    assert_eq!(e, Error::CapacityExceeded { store: Store::Bonds, capacity: 3, needed: 5 });
    assert!(w.bonds().is_empty());
}

#[test]
fn unstable_time_step_is_refused() {
    let mut w = column(2048);
    let lim = w.stability_limit();
    let (limit, _) = lim.limit();
    println!("limits: Rayleigh {:e} s, bond {:e} s", lim.rayleigh, lim.bond);
    let before = w.state_hash();
    assert!(matches!(w.step(1.5 * limit), Err(Error::UnstableTimeStep { .. })));
    assert_eq!(w.state_hash(), before);
    w.step(0.5 * limit).unwrap();
}
