//! Snapshot of a world's dynamic state into a caller buffer, and back.
//!
//! Used for FMI `fmi2GetFMUstate`/`fmi2SerializeFMUstate` and checkpoints: a world restored
//! from a snapshot continues bit-identically. The snapshot holds everything that evolves
//! (particles, clumps, bonds, contact lists with their history, geometry, diagnostics,
//! the random stream, the Verlet references); the configuration (materials, classes,
//! capacities) must be the same as the world it was taken from — counts are checked.
//! Layout: magic, version, counts, payload, FNV-1a checksum; all little-endian. A bond's
//! history is its `MAX_HISTORY` words (a change of `MAX_HISTORY` changes the layout: bump
//! `VERSION`). Version 3 dropped the time step the world used to keep (the step takes it
//! per call now): 8 bytes shorter than version 2, otherwise the same bytes.

use crate::body::{Clump, Motion, Particle};
use crate::bond::{Bond, BondHistory, BondStatus, BondStiffness, FailureMode, LocalLoad};
use crate::contact::{Pair, WallPair};
use crate::diagnostics::Diagnostics;
use crate::error::{Error, Result};
use crate::geometry::GeometryBody;
use crate::math::{Quat, Quaternion, Vec3};

const MAGIC: u64 = 0x4d41_495a_4544_454d; // "MAIZEDEM"
const VERSION: u32 = 3;

/// Error for a snapshot that does not fit, or does not belong to this world.
#[inline]
fn corrupt(what: &'static str) -> Error {
    Error::BufferMismatch { what }
}

/// Byte writer over a caller slice; counts bytes even past the end (to size a buffer).
pub struct Writer<'a> {
    buf: &'a mut [u8],
    at: usize,
}

impl<'a> Writer<'a> {
    /// Writer into `buf` (may be empty, to measure).
    pub fn new(buf: &'a mut [u8]) -> Self {
        Writer { buf, at: 0 }
    }
    /// Bytes written (or that would have been).
    pub fn len(&self) -> usize {
        self.at
    }
    /// Size of the target buffer.
    pub fn capacity(&self) -> usize {
        self.buf.len()
    }
    /// True when nothing was written.
    pub fn is_empty(&self) -> bool {
        self.at == 0
    }
    #[inline]
    fn bytes(&mut self, b: &[u8]) {
        if self.at + b.len() <= self.buf.len() {
            self.buf[self.at..self.at + b.len()].copy_from_slice(b);
        }
        self.at += b.len();
    }
    #[inline]
    fn u64(&mut self, x: u64) {
        self.bytes(&x.to_le_bytes())
    }
    #[inline]
    fn u32(&mut self, x: u32) {
        self.bytes(&x.to_le_bytes())
    }
    #[inline]
    fn f(&mut self, x: f64) {
        self.u64(x.to_bits())
    }
    #[inline]
    fn v(&mut self, x: &Vec3) {
        self.f(x.x);
        self.f(x.y);
        self.f(x.z);
    }
    #[inline]
    fn q(&mut self, x: &Quat) {
        let q = x.quaternion();
        self.f(q.w);
        self.f(q.i);
        self.f(q.j);
        self.f(q.k);
    }
}

/// Byte reader over a snapshot.
pub struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// Reader of `buf`.
    pub fn new(buf: &'a [u8]) -> Self {
        Reader { buf, at: 0 }
    }
    #[inline]
    fn take<const N: usize>(&mut self) -> Result<[u8; N]> {
        if self.at + N > self.buf.len() {
            return Err(corrupt("snapshot truncated"));
        }
        let mut out = [0u8; N];
        out.copy_from_slice(&self.buf[self.at..self.at + N]);
        self.at += N;
        Ok(out)
    }
    #[inline]
    fn u64(&mut self) -> Result<u64> {
        Ok(u64::from_le_bytes(self.take()?))
    }
    #[inline]
    fn u32(&mut self) -> Result<u32> {
        Ok(u32::from_le_bytes(self.take()?))
    }
    #[inline]
    fn f(&mut self) -> Result<f64> {
        Ok(f64::from_bits(self.u64()?))
    }
    #[inline]
    fn v(&mut self) -> Result<Vec3> {
        Ok(Vec3::new(self.f()?, self.f()?, self.f()?))
    }
    #[inline]
    fn q(&mut self) -> Result<Quat> {
        let (w, i, j, k) = (self.f()?, self.f()?, self.f()?, self.f()?);
        Ok(Quat::new_unchecked(Quaternion::new(w, i, j, k)))
    }
}

/// A value that can be written to and read from a snapshot.
pub trait Snap: Sized {
    /// Append to `w`.
    fn put(&self, w: &mut Writer);
    /// Read back.
    fn get(r: &mut Reader) -> Result<Self>;
}

fn motion_code(m: Motion) -> u32 {
    match m {
        Motion::Free => 0,
        Motion::Fixed => 1,
        Motion::Prescribed => 2,
        Motion::ClumpMember => 3,
    }
}

fn motion_from(c: u32) -> Result<Motion> {
    Ok(match c {
        0 => Motion::Free,
        1 => Motion::Fixed,
        2 => Motion::Prescribed,
        3 => Motion::ClumpMember,
        _ => return Err(corrupt("snapshot: bad motion code")),
    })
}

impl Snap for Particle {
    fn put(&self, w: &mut Writer) {
        for v in [&self.position, &self.velocity, &self.angular_velocity, &self.force, &self.torque, &self.external_force, &self.external_torque, &self.clump_offset] {
            w.v(v);
        }
        w.q(&self.orientation);
        for x in [self.damping, self.radius, self.mass, self.inertia] {
            w.f(x);
        }
        w.u32(self.material as u32 | (self.type_id as u32) << 16);
        w.u32(motion_code(self.motion));
        w.u32(self.clump);
    }
    fn get(r: &mut Reader) -> Result<Self> {
        let mut p = Particle::EMPTY;
        p.position = r.v()?;
        p.velocity = r.v()?;
        p.angular_velocity = r.v()?;
        p.force = r.v()?;
        p.torque = r.v()?;
        p.external_force = r.v()?;
        p.external_torque = r.v()?;
        p.clump_offset = r.v()?;
        p.orientation = r.q()?;
        p.damping = r.f()?;
        p.radius = r.f()?;
        p.mass = r.f()?;
        p.inertia = r.f()?;
        let mt = r.u32()?;
        p.material = (mt & 0xffff) as u16;
        p.type_id = (mt >> 16) as u16;
        p.motion = motion_from(r.u32()?)?;
        p.clump = r.u32()?;
        Ok(p)
    }
}

impl Snap for Clump {
    fn put(&self, w: &mut Writer) {
        for v in [&self.position, &self.velocity, &self.angular_momentum, &self.angular_velocity, &self.force, &self.torque, &self.principal_inertia] {
            w.v(v);
        }
        w.q(&self.orientation);
        w.f(self.mass);
        w.u32(self.first_member);
        w.u32(self.member_count);
        w.u32(motion_code(self.motion));
    }
    fn get(r: &mut Reader) -> Result<Self> {
        let mut c = Clump::EMPTY;
        c.position = r.v()?;
        c.velocity = r.v()?;
        c.angular_momentum = r.v()?;
        c.angular_velocity = r.v()?;
        c.force = r.v()?;
        c.torque = r.v()?;
        c.principal_inertia = r.v()?;
        c.orientation = r.q()?;
        c.mass = r.f()?;
        c.first_member = r.u32()?;
        c.member_count = r.u32()?;
        c.motion = motion_from(r.u32()?)?;
        Ok(c)
    }
}

fn status_code(s: BondStatus) -> u32 {
    match s {
        BondStatus::Intact => 0,
        BondStatus::Broken(FailureMode::Tension) => 1,
        BondStatus::Broken(FailureMode::Compression) => 2,
        BondStatus::Broken(FailureMode::Shear) => 3,
    }
}

impl Snap for Bond {
    fn put(&self, w: &mut Writer) {
        w.u32(self.a);
        w.u32(self.b);
        w.u32(self.class as u32);
        w.u32(status_code(self.status));
        w.q(&self.frame_in_a);
        w.q(&self.frame_in_b);
        let k = &self.stiffness;
        for x in [k.radius, k.area, k.inertia, k.length, k.k1, k.k3, k.k4, k.k5, k.k6] {
            w.f(x);
        }
        for x in self.strength {
            w.f(x);
        }
        for x in self.history.0 {
            w.f(x);
        }
        w.v(&self.load.force_b);
        w.v(&self.load.moment_a);
        w.v(&self.load.moment_b);
        w.u64(self.broken_at_step);
    }
    fn get(r: &mut Reader) -> Result<Self> {
        let a = r.u32()?;
        let b = r.u32()?;
        let class = r.u32()? as u16;
        let status = match r.u32()? {
            0 => BondStatus::Intact,
            1 => BondStatus::Broken(FailureMode::Tension),
            2 => BondStatus::Broken(FailureMode::Compression),
            3 => BondStatus::Broken(FailureMode::Shear),
            _ => return Err(corrupt("snapshot: bad bond status")),
        };
        let frame_in_a = r.q()?;
        let frame_in_b = r.q()?;
        let stiffness = BondStiffness {
            radius: r.f()?,
            area: r.f()?,
            inertia: r.f()?,
            length: r.f()?,
            k1: r.f()?,
            k3: r.f()?,
            k4: r.f()?,
            k5: r.f()?,
            k6: r.f()?,
        };
        let strength = [r.f()?, r.f()?, r.f()?];
        let mut history = BondHistory::ZERO;
        for x in history.0.iter_mut() {
            *x = r.f()?;
        }
        let load = LocalLoad { force_b: r.v()?, moment_a: r.v()?, moment_b: r.v()? };
        let broken_at_step = r.u64()?;
        Ok(Bond { a, b, class, status, frame_in_a, frame_in_b, stiffness, strength, history, load, broken_at_step })
    }
}

impl Snap for Pair {
    fn put(&self, w: &mut Writer) {
        w.u32(self.i);
        w.u32(self.j);
        w.u32(self.touching as u32);
        w.v(&self.tangential);
    }
    fn get(r: &mut Reader) -> Result<Self> {
        Ok(Pair { i: r.u32()?, j: r.u32()?, touching: r.u32()? != 0, tangential: r.v()? })
    }
}

impl Snap for WallPair {
    fn put(&self, w: &mut Writer) {
        w.u32(self.particle);
        w.u32(self.shape);
        w.u32(self.touching as u32);
        w.v(&self.tangential);
    }
    fn get(r: &mut Reader) -> Result<Self> {
        Ok(WallPair { particle: r.u32()?, shape: r.u32()?, touching: r.u32()? != 0, tangential: r.v()? })
    }
}

impl Snap for GeometryBody {
    fn put(&self, w: &mut Writer) {
        for v in [&self.position, &self.velocity, &self.angular_velocity, &self.force, &self.torque, &self.built_position] {
            w.v(v);
        }
        w.q(&self.orientation);
        w.q(&self.built_orientation);
        w.f(self.work);
        w.f(self.reach);
        w.u32(self.material as u32);
    }
    fn get(r: &mut Reader) -> Result<Self> {
        let mut b = GeometryBody::EMPTY;
        b.position = r.v()?;
        b.velocity = r.v()?;
        b.angular_velocity = r.v()?;
        b.force = r.v()?;
        b.torque = r.v()?;
        b.built_position = r.v()?;
        b.orientation = r.q()?;
        b.built_orientation = r.q()?;
        b.work = r.f()?;
        b.reach = r.f()?;
        b.material = r.u32()? as u16;
        Ok(b)
    }
}

impl Snap for Diagnostics {
    fn put(&self, w: &mut Writer) {
        for x in [self.time, self.kinetic_energy, self.bond_energy, self.contact_energy, self.dissipated_energy, self.released_energy] {
            w.f(x);
        }
        w.u64(self.step);
        for x in [self.contacts, self.geometry_contacts, self.contact_candidates, self.geometry_candidates, self.bonds_intact, self.broken_this_step] {
            w.u32(x);
        }
        for x in self.broken_per_class {
            w.u32(x);
        }
        for x in self.broken_per_mode {
            w.u32(x);
        }
        w.u64(self.rebuilds[0]);
        w.u64(self.rebuilds[1]);
    }
    fn get(r: &mut Reader) -> Result<Self> {
        let mut d = Diagnostics {
            time: r.f()?,
            kinetic_energy: r.f()?,
            bond_energy: r.f()?,
            contact_energy: r.f()?,
            dissipated_energy: r.f()?,
            released_energy: r.f()?,
            step: r.u64()?,
            contacts: r.u32()?,
            geometry_contacts: r.u32()?,
            contact_candidates: r.u32()?,
            geometry_candidates: r.u32()?,
            bonds_intact: r.u32()?,
            broken_this_step: r.u32()?,
            ..Diagnostics::default()
        };
        for x in d.broken_per_class.iter_mut() {
            *x = r.u32()?;
        }
        for x in d.broken_per_mode.iter_mut() {
            *x = r.u32()?;
        }
        d.rebuilds = [r.u64()?, r.u64()?];
        Ok(d)
    }
}

impl Snap for Vec3 {
    fn put(&self, w: &mut Writer) {
        w.v(self)
    }
    fn get(r: &mut Reader) -> Result<Self> {
        r.v()
    }
}

/// Header of a snapshot: counts it was taken with.
pub(crate) struct Header {
    pub counts: [u32; 6],
}

pub(crate) fn put_header(w: &mut Writer, h: &Header) {
    w.u64(MAGIC);
    w.u32(VERSION);
    for c in h.counts {
        w.u32(c);
    }
}

pub(crate) fn get_header(r: &mut Reader) -> Result<Header> {
    if r.u64()? != MAGIC {
        return Err(corrupt("snapshot: not a maizedem state"));
    }
    if r.u32()? != VERSION {
        return Err(corrupt("snapshot: unsupported version"));
    }
    let mut counts = [0u32; 6];
    for c in counts.iter_mut() {
        *c = r.u32()?;
    }
    Ok(Header { counts })
}

pub(crate) fn put_u64(w: &mut Writer, x: u64) {
    w.u64(x)
}
pub(crate) fn get_u64(r: &mut Reader) -> Result<u64> {
    r.u64()
}
pub(crate) fn put_f64(w: &mut Writer, x: f64) {
    w.f(x)
}
pub(crate) fn get_f64(r: &mut Reader) -> Result<f64> {
    r.f()
}

impl<'a> Reader<'a> {
    /// Bytes consumed so far.
    pub fn position(&self) -> usize {
        self.at
    }
}
