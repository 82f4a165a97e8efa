//! FNV-1a (64 bit): the one checksum of the code base — the world's state hash, snapshot
//! checksums (core, lab, FMU) and the FMU's GUID. Not cryptographic: it detects corruption
//! and tells runs apart, nothing more.

/// The FNV-1a 64-bit offset basis.
pub const OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
const PRIME: u64 = 0x0100_0000_01b3;

/// An incremental FNV-1a 64 hash.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a::new()
    }
}

impl Fnv1a {
    /// A hash started at the standard offset basis.
    pub const fn new() -> Fnv1a {
        Fnv1a(OFFSET_BASIS)
    }
    /// A hash started at another basis (a second, independent 64 bits of one text).
    pub const fn with_basis(basis: u64) -> Fnv1a {
        Fnv1a(basis)
    }
    /// Feed bytes.
    #[inline]
    pub fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(PRIME);
        }
    }
    /// Feed a u64 as its 8 little-endian bytes.
    #[inline]
    pub fn u64(&mut self, x: u64) {
        self.bytes(&x.to_le_bytes())
    }
    /// Feed an f64 as the little-endian bytes of its bits.
    #[inline]
    pub fn f64(&mut self, x: f64) {
        self.u64(x.to_bits())
    }
    /// The hash so far.
    pub const fn finish(&self) -> u64 {
        self.0
    }
}

/// FNV-1a 64 of a byte slice.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h = Fnv1a::new();
    h.bytes(bytes);
    h.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Published FNV-1a 64 test vectors.
    #[test]
    fn matches_the_reference_vectors() {
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }
}
