//! Poly-disperse core packing by collective rearrangement (in the spirit of Labra and Oñate
//! 2009, which the thesis used, 5.2.1): spheres with Gaussian diameters are dropped at
//! random into a cylinder and then repeatedly pushed apart, all pairs at once (Jacobi
//! sweeps), with every centre projected back into the cylinder, until the largest overlap
//! is below a fraction of the smaller radius. Spheres left without a neighbour inside the
//! bond reach η (r_a + r_b) (core or the fixed skin/node spheres) are then moved against
//! their nearest neighbour and the rearrangement repeated, so that bond formation gives
//! every core sphere at least one bond.
//!
//! Deterministic for a seed: one seeded PCG-64 stream (`rand_pcg`, through
//! [`maizedem_core::bond::strength::StrengthStream`]), fixed sweep order, no threads.

use std::time::Instant;

use maizedem_core::bond::strength::StrengthStream;

/// Uniform and normal deviates from the core's seeded PCG-64 stream. The stream hands out
/// standard normals; a pair (n1, n2) of them is isotropic, so atan2(n2, n1)/2π + 1/2 and
/// exp(−(n1² + n2²)/2) are two independent uniforms on (0, 1) — exact, not approximate.
pub(crate) struct Deviates {
    stream: StrengthStream,
    spare: Option<f64>,
}

impl Deviates {
    pub(crate) fn new(seed: u64) -> Self {
        Deviates { stream: StrengthStream::new(seed), spare: None }
    }

    pub(crate) fn normal(&mut self) -> f64 {
        self.stream.standard_normal()
    }

    pub(crate) fn uniform(&mut self) -> f64 {
        if let Some(u) = self.spare.take() {
            return u;
        }
        let (a, b) = (self.normal(), self.normal());
        let u1 = b.atan2(a) / (2.0 * std::f64::consts::PI) + 0.5;
        let u2 = (-0.5 * (a * a + b * b)).exp();
        self.spare = Some(u2);
        u1.clamp(0.0, 1.0)
    }

    /// Normal(mean, sd) truncated to [lo, hi] by rejection.
    pub(crate) fn truncated_normal(&mut self, mean: f64, sd: f64, lo: f64, hi: f64) -> f64 {
        if sd <= 0.0 {
            return mean.clamp(lo, hi);
        }
        loop {
            let x = mean + sd * self.normal();
            if x >= lo && x <= hi {
                return x;
            }
        }
    }
}

/// The region a core fills: a cylinder along +x.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CoreRegion {
    /// Axial start and end (m).
    pub x0: f64,
    pub x1: f64,
    /// Radius (m) of the cylinder the spheres must stay inside (R_ring − d_p/2).
    pub radius: f64,
}

/// Settings of the rearrangement.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PackSettings {
    /// Stop when the largest overlap is below this fraction of the smaller radius.
    pub overlap_tol: f64,
    /// Cap on rearrangement sweeps (all rounds together).
    pub max_sweeps: usize,
    /// Cap on isolated-sphere rounds.
    pub max_rounds: usize,
    /// Contact radius multiplier η of bond formation.
    pub eta: f64,
}

/// What the packing reached.
#[derive(Clone, Debug, Default)]
pub struct PackReport {
    /// Core spheres.
    pub count: usize,
    /// Solid fraction of the core cylinder (1 − porosity).
    pub solid_fraction: f64,
    /// Largest remaining overlap over the smaller radius.
    pub max_overlap: f64,
    /// Rearrangement sweeps used.
    pub sweeps: usize,
    /// Isolated-sphere rounds used.
    pub rounds: usize,
    /// Core spheres with no neighbour within the bond reach at the end.
    pub isolated: usize,
    /// Wall-clock time (s).
    pub seconds: f64,
}

/// Uniform grid over a box: counting sort of indices into cells.
pub(crate) struct Grid {
    lo: [f64; 3],
    inv: f64,
    dims: [usize; 3],
    starts: Vec<u32>,
    entries: Vec<u32>,
}

impl Grid {
    pub(crate) fn new(lo: [f64; 3], hi: [f64; 3], cell: f64) -> Grid {
        let mut dims = [1usize; 3];
        for k in 0..3 {
            dims[k] = (((hi[k] - lo[k]) / cell).ceil() as usize).max(1);
        }
        Grid { lo, inv: 1.0 / cell, dims, starts: Vec::new(), entries: Vec::new() }
    }

    fn cell_of(&self, p: &[f64; 3]) -> [usize; 3] {
        let mut c = [0usize; 3];
        for k in 0..3 {
            let v = ((p[k] - self.lo[k]) * self.inv).floor();
            c[k] = if v < 0.0 { 0 } else { (v as usize).min(self.dims[k] - 1) };
        }
        c
    }

    fn index(&self, c: [usize; 3]) -> usize {
        (c[0] * self.dims[1] + c[1]) * self.dims[2] + c[2]
    }

    pub(crate) fn fill(&mut self, pos: &[[f64; 3]]) {
        let n = self.dims[0] * self.dims[1] * self.dims[2];
        self.starts.clear();
        self.starts.resize(n + 1, 0);
        let cells: Vec<usize> = pos.iter().map(|p| self.index(self.cell_of(p))).collect();
        for &c in &cells {
            self.starts[c + 1] += 1;
        }
        for k in 0..n {
            self.starts[k + 1] += self.starts[k];
        }
        self.entries.clear();
        self.entries.resize(pos.len(), 0);
        let mut fill = self.starts.clone();
        for (i, &c) in cells.iter().enumerate() {
            self.entries[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
    }

    /// Calls f(j) for every index in the 27 cells around p.
    fn around(&self, p: &[f64; 3], mut f: impl FnMut(usize)) {
        let c = self.cell_of(p);
        let r = |k: usize| c[k].saturating_sub(1)..=(c[k] + 1).min(self.dims[k] - 1);
        for a in r(0) {
            for b in r(1) {
                for d in r(2) {
                    let cell = self.index([a, b, d]);
                    for e in &self.entries[self.starts[cell] as usize..self.starts[cell + 1] as usize] {
                        f(*e as usize);
                    }
                }
            }
        }
    }

    /// Calls f(j) for every index in the cells that overlap the cube of half-side `radius`
    /// around p.
    pub(crate) fn within(&self, p: &[f64; 3], radius: f64, mut f: impl FnMut(usize)) {
        let a = self.cell_of(&[p[0] - radius, p[1] - radius, p[2] - radius]);
        let b = self.cell_of(&[p[0] + radius, p[1] + radius, p[2] + radius]);
        for x in a[0]..=b[0] {
            for y in a[1]..=b[1] {
                for z in a[2]..=b[2] {
                    let cell = self.index([x, y, z]);
                    for e in &self.entries[self.starts[cell] as usize..self.starts[cell + 1] as usize] {
                        f(*e as usize);
                    }
                }
            }
        }
    }

    /// Calls f(i, j) once for every unordered pair in the same or neighbouring cells.
    pub(crate) fn pairs(&self, mut f: impl FnMut(usize, usize)) {
        let [nx, ny, nz] = self.dims;
        // Half of the 26 neighbours (plus the cell itself) so each pair is seen once.
        const HALF: [[i64; 3]; 13] = [
            [1, 0, 0],
            [1, 1, 0],
            [1, -1, 0],
            [0, 1, 0],
            [1, 0, 1],
            [1, 0, -1],
            [0, 1, 1],
            [0, 1, -1],
            [0, 0, 1],
            [1, 1, 1],
            [1, 1, -1],
            [1, -1, 1],
            [1, -1, -1],
        ];
        for a in 0..nx {
            for b in 0..ny {
                for d in 0..nz {
                    let c = self.index([a, b, d]);
                    let here = &self.entries[self.starts[c] as usize..self.starts[c + 1] as usize];
                    for (k, &i) in here.iter().enumerate() {
                        for &j in &here[k + 1..] {
                            f(i as usize, j as usize);
                        }
                    }
                    for o in HALF {
                        let (x, y, z) = (a as i64 + o[0], b as i64 + o[1], d as i64 + o[2]);
                        if x < 0 || y < 0 || z < 0 || x >= nx as i64 || y >= ny as i64 || z >= nz as i64 {
                            continue;
                        }
                        let c2 = self.index([x as usize, y as usize, z as usize]);
                        let there = &self.entries[self.starts[c2] as usize..self.starts[c2 + 1] as usize];
                        for &i in here {
                            for &j in there {
                                f(i as usize, j as usize);
                            }
                        }
                    }
                }
            }
        }
    }
}

fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn norm(a: &[f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// Keep the sphere of radius r inside the region (centre radius ≤ R − r, x0 + r ≤ x ≤ x1 − r).
fn project(p: &mut [f64; 3], r: f64, reg: &CoreRegion) {
    let lim = (reg.radius - r).max(0.0);
    let rho = (p[1] * p[1] + p[2] * p[2]).sqrt();
    if rho > lim {
        let s = lim / rho;
        p[1] *= s;
        p[2] *= s;
    }
    let (a, b) = (reg.x0 + r, reg.x1 - r);
    if a <= b {
        p[0] = p[0].clamp(a, b);
    } else {
        p[0] = 0.5 * (reg.x0 + reg.x1);
    }
}

/// Pack `radii` into `region`; `fixed` are the skin and node spheres around it ([x, y, z, r]),
/// which count as bond partners but never move (the cylinder keeps the core clear of them).
/// Returns the centres.
pub(crate) fn pack_core(radii: &[f64], region: CoreRegion, fixed: &[[f64; 4]], rng: &mut Deviates, s: PackSettings) -> (Vec<[f64; 3]>, PackReport) {
    let t0 = Instant::now();
    let n = radii.len();
    let mut report = PackReport { count: n, ..Default::default() };
    if n == 0 {
        return (Vec::new(), report);
    }
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    // Random start: uniform in the cylinder each centre may occupy.
    let mut pos: Vec<[f64; 3]> = radii
        .iter()
        .map(|&r| {
            let lim = (region.radius - r).max(0.0);
            let rho = lim * rng.uniform().sqrt();
            let phi = 2.0 * std::f64::consts::PI * rng.uniform();
            let (a, b) = (region.x0 + r, region.x1 - r);
            let x = if a < b { a + (b - a) * rng.uniform() } else { 0.5 * (region.x0 + region.x1) };
            [x, rho * phi.cos(), rho * phi.sin()]
        })
        .collect();
    let lo = [region.x0 - r_max, -region.radius - r_max, -region.radius - r_max];
    let hi = [region.x1 + r_max, region.radius + r_max, region.radius + r_max];
    // Cell ≥ the largest bond reach between two core spheres.
    let mut grid = Grid::new(lo, hi, 2.0 * s.eta * r_max);
    // Fixed spheres in their own grid (cell ≥ reach of a core sphere to the largest fixed one).
    let rf_max = fixed.iter().map(|f| f[3]).fold(0.0, f64::max);
    let fixed_pos: Vec<[f64; 3]> = fixed.iter().map(|f| [f[0], f[1], f[2]]).collect();
    let flo = [region.x0 - 3.0 * rf_max - r_max, -region.radius - 3.0 * rf_max, -region.radius - 3.0 * rf_max];
    let fhi = [region.x1 + 3.0 * rf_max + r_max, region.radius + 3.0 * rf_max, region.radius + 3.0 * rf_max];
    let mut fgrid = Grid::new(flo, fhi, (s.eta * (r_max + rf_max)).max(1e-12));
    fgrid.fill(&fixed_pos);
    let mut disp = vec![[0.0f64; 3]; n];
    let mut max_ov = f64::INFINITY;
    // η used for the isolation test: a little inside the formation reach, so that the
    // sub-tolerance moves of later rearrangement cannot take a partner out of reach.
    let eta_check = 1.0 + 0.9 * (s.eta - 1.0);
    loop {
        // Rearrangement sweeps.
        while report.sweeps < s.max_sweeps {
            grid.fill(&pos);
            for d in disp.iter_mut() {
                *d = [0.0; 3];
            }
            max_ov = 0.0;
            grid.pairs(|i, j| {
                let d = sub(&pos[i], &pos[j]);
                let rs = radii[i] + radii[j];
                let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                if d2 >= rs * rs {
                    return;
                }
                let dist = d2.sqrt();
                let ov = rs - dist;
                let rel = ov / radii[i].min(radii[j]);
                if rel > max_ov {
                    max_ov = rel;
                }
                // Coincident centres: separate along x, deterministically.
                let nrm = if dist > 1e-15 { [d[0] / dist, d[1] / dist, d[2] / dist] } else { [1.0, 0.0, 0.0] };
                // Each moves half the overlap, a little more so the pair ends just apart.
                let h = 0.5 * ov * 1.02;
                for k in 0..3 {
                    disp[i][k] += nrm[k] * h;
                    disp[j][k] -= nrm[k] * h;
                }
            });
            if max_ov < s.overlap_tol {
                break;
            }
            report.sweeps += 1;
            for i in 0..n {
                for k in 0..3 {
                    pos[i][k] += disp[i][k];
                }
                project(&mut pos[i], radii[i], &region);
            }
        }
        // Isolated spheres: move each against its nearest neighbour.
        grid.fill(&pos);
        let mut isolated = Vec::new();
        for i in 0..n {
            let mut bonded = false;
            let mut best: Option<(f64, [f64; 3], f64)> = None; // (gap, centre, radius)
            let mut visit = |c: &[f64; 3], r: f64| {
                let dist = norm(&sub(&pos[i], c));
                if dist < eta_check * (radii[i] + r) {
                    bonded = true;
                }
                let gap = dist - radii[i] - r;
                if best.is_none() || gap < best.map_or(0.0, |b| b.0) {
                    best = Some((gap, *c, r));
                }
            };
            grid.around(&pos[i], |j| {
                if j != i {
                    visit(&pos[j], radii[j]);
                }
            });
            fgrid.around(&pos[i], |j| visit(&fixed_pos[j], fixed[j][3]));
            if !bonded {
                isolated.push((i, best));
            }
        }
        report.isolated = isolated.len();
        if isolated.is_empty() || report.rounds >= s.max_rounds || report.sweeps >= s.max_sweeps {
            break;
        }
        report.rounds += 1;
        for (i, best) in isolated {
            let target = match best {
                Some((_, c, r)) => {
                    let d = sub(&pos[i], &c);
                    let dist = norm(&d);
                    // Touching at (r_i + r) · 1.001 from the partner's centre.
                    let want = (radii[i] + r) * 1.001;
                    if dist > 1e-15 {
                        [c[0] + d[0] / dist * want, c[1] + d[1] / dist * want, c[2] + d[2] / dist * want]
                    } else {
                        pos[i]
                    }
                }
                // Nobody within a cell: step halfway towards the axis.
                None => [pos[i][0], 0.5 * pos[i][1], 0.5 * pos[i][2]],
            };
            pos[i] = target;
            project(&mut pos[i], radii[i], &region);
        }
    }
    report.max_overlap = if max_ov.is_finite() { max_ov } else { 0.0 };
    let vol: f64 = radii.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r).sum();
    report.solid_fraction = vol / (std::f64::consts::PI * region.radius * region.radius * (region.x1 - region.x0));
    report.seconds = t0.elapsed().as_secs_f64();
    (pos, report)
}
