//! The bodies of maizedem's fuzz targets, as plain functions: the cargo-fuzz entry points in
//! `fuzz_targets/` call them under libFuzzer (nightly, AddressSanitizer), and
//! `tests/replay.rs` calls them on every file of `corpus/<target>/` under `cargo test`
//! (stable). docs/fuzzing.md says what each covers and how to run it.
//!
//! A body returns normally for every input: a failure is a panic (a broken invariant, or a
//! panic the engine's own boundary would have caught, which libFuzzer's panic hook turns into
//! an abort either way), an AddressSanitizer report, or a run longer than `-timeout`.
//!
//! What the bodies bound, so that a legal but expensive request does not count as a hang:
//! the memory budget of every world ([`MEMORY_BUDGET`]), the sub-steps one call may take
//! ([`MAX_SUBSTEPS`]) and the thread count (at most 2). Illegal values (NaN, ∞, negative,
//! zero, out-of-range indices, NULL pointers) pass through unchanged.

pub mod capi;
pub mod fmi2;
pub mod overrides;
pub mod scenario;
pub mod state;

/// Bytes a fuzzed world's buffers may take (`Run::build_within`, the C ABI's
/// `maizedem_set_memory_budget`, the FMU's `memory_budget_mb`).
pub const MEMORY_BUDGET: usize = 8_000_000;

/// Sub-steps one stepping call of a fuzz input may take (a legal longer step is cut to this).
pub const MAX_SUBSTEPS: u64 = 16;

/// The built-in scenarios, their names (fixed at compile time).
pub fn builtins() -> Vec<&'static str> {
    maizedem_lab::catalogue::builtin_names().collect()
}

/// A cursor over the fuzz input that never fails: past the end every read gives zeros.
pub struct Bytes<'a> {
    data: &'a [u8],
}

impl<'a> Bytes<'a> {
    /// A cursor at the start of `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Bytes { data }
    }
    /// Bytes left.
    pub fn len(&self) -> usize {
        self.data.len()
    }
    /// Nothing left.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }
    /// Up to `n` bytes.
    pub fn take(&mut self, n: usize) -> &'a [u8] {
        let n = n.min(self.data.len());
        let (a, b) = self.data.split_at(n);
        self.data = b;
        a
    }
    /// Up to 255 bytes, their count first.
    pub fn chunk(&mut self) -> &'a [u8] {
        let n = self.u8() as usize;
        self.take(n)
    }
    /// The rest.
    pub fn rest(&mut self) -> &'a [u8] {
        self.take(self.data.len())
    }
    /// One byte (0 past the end).
    pub fn u8(&mut self) -> u8 {
        self.take(1).first().copied().unwrap_or(0)
    }
    /// A little-endian u16.
    pub fn u16(&mut self) -> u16 {
        let mut b = [0; 2];
        let s = self.take(2);
        b[..s.len()].copy_from_slice(s);
        u16::from_le_bytes(b)
    }
    /// A little-endian u32.
    pub fn u32(&mut self) -> u32 {
        let mut b = [0; 4];
        let s = self.take(4);
        b[..s.len()].copy_from_slice(s);
        u32::from_le_bytes(b)
    }
    /// A little-endian u64.
    pub fn u64(&mut self) -> u64 {
        let mut b = [0; 8];
        let s = self.take(8);
        b[..s.len()].copy_from_slice(s);
        u64::from_le_bytes(b)
    }
    /// A float: one tag byte picks an edge value (0, −0, ±1, NaN, ±∞, tiny, huge, subnormal,
    /// the f64 extremes) or 8 raw bits.
    pub fn f64(&mut self) -> f64 {
        const EDGE: [f64; 14] = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e-300,
            1e300,
            f64::MIN_POSITIVE / 2.0,
            f64::MAX,
            f64::MIN,
            1e-6,
            1e-3,
        ];
        let tag = self.u8();
        if (tag as usize) < EDGE.len() {
            EDGE[tag as usize]
        } else if tag < 128 {
            // A small decimal, as a person would type: ±k × 10^e.
            let k = self.u8() as f64;
            let e = (self.u8() % 24) as i32 - 12;
            let sign = if tag & 1 == 0 { 1.0 } else { -1.0 };
            sign * k * 10f64.powi(e)
        } else {
            f64::from_bits(self.u64())
        }
    }
    /// A string of up to `max` bytes (lossy UTF-8 unless the bytes are UTF-8), length first.
    pub fn string(&mut self, max: usize) -> String {
        let n = (self.u8() as usize).min(max);
        String::from_utf8_lossy(self.take(n)).into_owned()
    }
}

/// `h` if taking it costs at most [`MAX_SUBSTEPS`] sub-steps of `dt` (or it is not a legal
/// step at all: NaN, ∞, ≤ 0 pass through to be refused); else [`MAX_SUBSTEPS`] × `dt`.
pub fn bounded_step(h: f64, dt: f64) -> f64 {
    if h.is_finite() && h > 0.0 && dt > 0.0 && h / dt > MAX_SUBSTEPS as f64 {
        MAX_SUBSTEPS as f64 * dt
    } else {
        h
    }
}

/// The files of `corpus/<target>/` (sorted), for the replay tests.
pub fn corpus(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus").join(target);
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| {
            let p = e.unwrap().path();
            (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap())
        })
        .collect();
    out.sort();
    out
}
