//! Closest-point queries of a point against each shape, in the shape's frame.

use super::{Proximity, Shape};
use crate::math::{normalize_or_zero, Vec3};

/// Closest point on `shape` to `x` (all in the shape's body frame).
#[inline]
pub fn query(shape: &Shape, x: &Vec3) -> Proximity {
    match shape {
        Shape::Plane { point, normal } => plane(point, normal, x),
        Shape::Cylinder { center, axis, radius, half_length } => cylinder(center, axis, *radius, *half_length, x),
        Shape::Triangle { vertices } => triangle(vertices, x),
    }
}

/// Half-space wall: signed distance along the normal.
#[inline]
pub fn plane(point: &Vec3, normal: &Vec3, x: &Vec3) -> Proximity {
    let d = (x - point).dot(normal);
    Proximity { normal: *normal, distance: d, point: x - normal * d }
}

/// Solid finite cylinder.
pub fn cylinder(center: &Vec3, axis: &Vec3, radius: f64, half_length: f64, x: &Vec3) -> Proximity {
    let rel = x - center;
    let h = rel.dot(axis);
    let radial = rel - axis * h;
    let rho = radial.norm();
    let e_r = if rho > 1e-300 {
        radial / rho
    } else {
        // On the axis: any radial direction.
        let t = if libm::fabs(axis.x) < 0.9 { Vec3::x() } else { Vec3::y() };
        axis.cross(&t).normalize()
    };
    let inside_axial = libm::fabs(h) <= half_length;
    let inside_radial = rho <= radius;
    let cap_sign = if h >= 0.0 { 1.0 } else { -1.0 };
    if inside_axial && inside_radial {
        // Inside the solid: leave through the nearest face.
        let to_side = radius - rho;
        let to_cap = half_length - libm::fabs(h);
        if to_side <= to_cap {
            let point = center + axis * h + e_r * radius;
            return Proximity { normal: e_r, distance: -to_side, point };
        }
        let point = center + axis * (cap_sign * half_length) + radial;
        return Proximity { normal: axis * cap_sign, distance: -to_cap, point };
    }
    let hc = h.clamp(-half_length, half_length);
    let rc = rho.min(radius);
    let point = center + axis * hc + e_r * rc;
    let d = x - point;
    let dist = d.norm();
    let normal = if dist > 1e-300 {
        d / dist
    } else if inside_axial {
        e_r
    } else {
        axis * cap_sign
    };
    Proximity { normal, distance: dist, point }
}

/// Triangle (two-sided), closest point by Voronoi regions (Ericson, Real-Time Collision
/// Detection, 5.1.5).
pub fn triangle(v: &[Vec3; 3], x: &Vec3) -> Proximity {
    let (a, b, c) = (v[0], v[1], v[2]);
    let ab = b - a;
    let ac = c - a;
    let ap = x - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    let cp = if d1 <= 0.0 && d2 <= 0.0 {
        a
    } else {
        let bp = x - b;
        let d3 = ab.dot(&bp);
        let d4 = ac.dot(&bp);
        if d3 >= 0.0 && d4 <= d3 {
            b
        } else {
            let vc = d1 * d4 - d3 * d2;
            if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
                a + ab * (d1 / (d1 - d3))
            } else {
                let cpv = x - c;
                let d5 = ab.dot(&cpv);
                let d6 = ac.dot(&cpv);
                if d6 >= 0.0 && d5 <= d6 {
                    c
                } else {
                    let vb = d5 * d2 - d1 * d6;
                    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
                        a + ac * (d2 / (d2 - d6))
                    } else {
                        let va = d3 * d6 - d5 * d4;
                        if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
                            b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))
                        } else {
                            let denom = 1.0 / (va + vb + vc);
                            a + ab * (vb * denom) + ac * (vc * denom)
                        }
                    }
                }
            }
        }
    };
    let d = x - cp;
    let dist = d.norm();
    let normal = if dist > 1e-300 { d / dist } else { normalize_or_zero(&ab.cross(&ac)) };
    Proximity { normal, distance: dist, point: cp }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangle_regions() {
        let v = [Vec3::zeros(), Vec3::x(), Vec3::y()];
        let p = triangle(&v, &Vec3::new(0.2, 0.2, 0.5));
        assert!((p.point - Vec3::new(0.2, 0.2, 0.0)).norm() < 1e-15 && (p.distance - 0.5).abs() < 1e-15);
        let p = triangle(&v, &Vec3::new(-1.0, -1.0, 0.0));
        assert!(p.point.norm() < 1e-15);
        let p = triangle(&v, &Vec3::new(1.0, 1.0, 0.0));
        assert!((p.point - Vec3::new(0.5, 0.5, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn cylinder_regions() {
        let c = Vec3::zeros();
        let a = Vec3::z();
        let p = cylinder(&c, &a, 1.0, 2.0, &Vec3::new(3.0, 0.0, 1.0));
        assert!((p.distance - 2.0).abs() < 1e-15 && (p.normal - Vec3::x()).norm() < 1e-15);
        let p = cylinder(&c, &a, 1.0, 2.0, &Vec3::new(0.5, 0.0, 3.0));
        assert!((p.distance - 1.0).abs() < 1e-15 && (p.normal - Vec3::z()).norm() < 1e-15);
        let p = cylinder(&c, &a, 1.0, 2.0, &Vec3::new(0.9, 0.0, 0.0));
        assert!((p.distance + 0.1).abs() < 1e-15 && (p.normal - Vec3::x()).norm() < 1e-15);
        let p = cylinder(&c, &a, 1.0, 2.0, &Vec3::new(4.0, 0.0, 6.0));
        assert!((p.distance - 5.0).abs() < 1e-14);
    }
}
