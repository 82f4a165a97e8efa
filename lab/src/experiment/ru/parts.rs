//! The row unit's parts as scenario shapes (data/row_unit.toml): meshes built from its
//! dimensions, in each body's frame (world axes, origin at the body's pivot).

use std::f64::consts::PI;

use crate::scenario::ShapeDef;

/// A closed parallelepiped mesh: corner `o`, edges `a`, `b`, `c` (12 triangles).
pub fn block(o: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> ShapeDef {
    let mut vertices = Vec::with_capacity(8);
    for k in 0..8 {
        let (i, j, l) = ((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64);
        vertices.push([0, 1, 2].map(|d| o[d] + i * a[d] + j * b[d] + l * c[d]));
    }
    // Faces as quads of vertex indices (bit 0 = a, bit 1 = b, bit 2 = c).
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let mut triangles = Vec::with_capacity(12);
    for q in quads {
        triangles.push([q[0], q[1], q[2]]);
        triangles.push([q[0], q[2], q[3]]);
    }
    ShapeDef::Mesh { vertices, triangles }
}

/// An axis-aligned box from `lo` to `hi`.
pub fn aabb(lo: [f64; 3], hi: [f64; 3]) -> ShapeDef {
    block(lo, [hi[0] - lo[0], 0.0, 0.0], [0.0, hi[1] - lo[1], 0.0], [0.0, 0.0, hi[2] - lo[2]])
}

/// A flat quad (two triangles) with corners `p0`, `p1`, `p2`, `p3` in order.
pub fn quad(p: [[f64; 3]; 4]) -> ShapeDef {
    ShapeDef::Mesh { vertices: p.to_vec(), triangles: vec![[0, 1, 2], [0, 2, 3]] }
}

/// A stalk roller about the Y axis through the origin, front end of its core at y = 0,
/// extending to y = −`length`: the core (solid cylinder), `knives` radial knives (flat bars
/// from 1 mm inside the core to `r_tip`, `thick` thick) at angles `phase` + k 2π/knives
/// about Y, and a conical tip from the core radius at y = 0 to a point at y = `cone`.
pub fn roller(r_core: f64, r_tip: f64, knives: usize, thick: f64, length: f64, cone: f64, phase: f64) -> Vec<ShapeDef> {
    let mut shapes = vec![ShapeDef::Cylinder { center: [0.0, -0.5 * length, 0.0], axis: [0.0, 1.0, 0.0], radius: r_core, length }];
    for k in 0..knives {
        let t = phase + 2.0 * PI * k as f64 / knives as f64;
        let (d, n) = ([t.cos(), 0.0, t.sin()], [-t.sin(), 0.0, t.cos()]);
        let r0 = r_core - 1e-3;
        let o = [0, 1, 2].map(|i| r0 * d[i] - 0.5 * thick * n[i] + if i == 1 { -length } else { 0.0 });
        shapes.push(block(o, d.map(|x| x * (r_tip - r0)), n.map(|x| x * thick), [0.0, length, 0.0]));
    }
    // The cone: a fan of 16 triangles, its base polygon circumscribing the core.
    let m = 16;
    let rb = r_core / (PI / m as f64).cos();
    let mut vertices = vec![[0.0, cone, 0.0]];
    for k in 0..m {
        let a = 2.0 * PI * k as f64 / m as f64;
        vertices.push([rb * a.cos(), 0.0, rb * a.sin()]);
    }
    let triangles = (0..m).map(|k| [0, 1 + k, 1 + (k + 1) % m]).collect();
    shapes.push(ShapeDef::Mesh { vertices, triangles });
    shapes
}

/// A rotor about the Z axis through the origin: `count` radial blades from `r0` to `r1`,
/// the first along +X turned by `phase`; each a flat plate (two triangles, two-sided) —
/// `flat`: horizontal, `width` wide (tangentially); else vertical, `width` tall (along Z),
/// centred on z = 0. Plates, not boxes: the engine tests every free particle against every
/// triangle when it rebuilds the geometry list, so triangles cost.
pub fn rotor(count: usize, r0: f64, r1: f64, width: f64, flat: bool, phase: f64) -> Vec<ShapeDef> {
    (0..count)
        .map(|k| {
            let t = phase + 2.0 * PI * k as f64 / count as f64;
            let d = [t.cos(), t.sin(), 0.0];
            let n = if flat { [-t.sin(), t.cos(), 0.0] } else { [0.0, 0.0, 1.0] };
            let p = |r: f64, s: f64| [0, 1, 2].map(|i| r * d[i] + s * n[i]);
            quad([p(r0, -0.5 * width), p(r1, -0.5 * width), p(r1, 0.5 * width), p(r0, 0.5 * width)])
        })
        .collect()
}

/// The stump support about the Z axis: a bore of inscribed radius `r_bore` from z = 0 to
/// `depth` and a conical mouth widening at `half_angle` over `cone_height` above it, both
/// `facets`-sided triangle meshes (the facets' inner distance is the radius), and the soil
/// plane z = 0.
pub fn support(r_bore: f64, depth: f64, half_angle: f64, cone_height: f64, facets: usize) -> Vec<ShapeDef> {
    let c = 1.0 / (PI / facets as f64).cos();
    let ring = |r: f64, z: f64| (0..facets).map(move |k| {
        let a = 2.0 * PI * k as f64 / facets as f64;
        [r * c * a.cos(), r * c * a.sin(), z]
    });
    let r_top = r_bore + cone_height * half_angle.tan();
    let mut vertices: Vec<[f64; 3]> = ring(r_bore, 0.0).collect();
    vertices.extend(ring(r_bore, depth));
    vertices.extend(ring(r_top, depth + cone_height));
    let mut triangles = Vec::new();
    for band in 0..2 {
        for k in 0..facets {
            let (a, b) = (band * facets + k, band * facets + (k + 1) % facets);
            let (a2, b2) = (a + facets, b + facets);
            triangles.push([a, b, b2]);
            triangles.push([a, b2, a2]);
        }
    }
    vec![ShapeDef::Plane { point: [0.0; 3], normal: [0.0, 0.0, 1.0] }, ShapeDef::Mesh { vertices, triangles }]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn verts(s: &ShapeDef) -> &[[f64; 3]] {
        match s {
            ShapeDef::Mesh { vertices, .. } => vertices,
            _ => panic!("not a mesh"),
        }
    }

    /// The knives reach the tip radius and start inside the core; the cone's tip is ahead.
    #[test]
    fn roller_knives_span_core_to_tip() {
        let s = roller(0.033, 0.045, 4, 0.005, 0.7, 0.08, 0.0);
        assert_eq!(s.len(), 6);
        for k in &s[1..5] {
            let r: Vec<f64> = verts(k).iter().map(|v| (v[0] * v[0] + v[2] * v[2]).sqrt()).collect();
            let rmax = r.iter().cloned().fold(0.0, f64::max);
            assert!(rmax > 0.045 && rmax < 0.0451, "knife tip radius {rmax}");
            assert!(r.iter().cloned().fold(1.0, f64::min) < 0.033);
            assert!(verts(k).iter().all(|v| v[1] >= -0.7 - 1e-12 && v[1] <= 1e-12));
        }
        assert_eq!(verts(&s[5])[0], [0.0, 0.08, 0.0]);
    }

    /// The bore's facets are at the bore radius (inscribed), the mouth widens by tan(30°).
    #[test]
    fn support_bore_is_inscribed() {
        let s = support(0.015, 0.025, 30f64.to_radians(), 0.04, 24);
        let v = verts(&s[1]);
        let mid = |a: [f64; 3], b: [f64; 3]| (0.25 * ((a[0] + b[0]).powi(2) + (a[1] + b[1]).powi(2))).sqrt();
        assert!((mid(v[0], v[1]) - 0.015).abs() < 1e-12);
        assert!((mid(v[48], v[49]) - (0.015 + 0.04 * 30f64.to_radians().tan())).abs() < 1e-12);
    }
}
