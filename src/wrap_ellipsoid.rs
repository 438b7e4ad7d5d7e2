//! Wrapping over an ellipsoid as OpenSim computes it (its
//! `WrapEllipsoid::wrapLine`, "hybrid" method), which is not a geodesic:
//! the path on the surface is the curve where a plane through both path
//! points and a contact point `c1` cuts the ellipsoid.
//!
//! In the ellipsoid's frame (centre at the origin, radii along x, y, z),
//! coordinates scaled by `3 / (a + b + c)` as OpenSim scales them:
//! 1. the segment must cut the ellipsoid (else no wrap); its two crossings
//!    `r1`, `r2` are found;
//! 2. `c1`: the surface point nearest to where the segment crosses the
//!    coordinate plane of the axis it is most parallel to ("Frans"), or the
//!    average direction from the segment's points to their nearest surface
//!    points ("fan", 298 samples), blended by how parallel the segment is
//!    (fully Frans above 0.9, fully fan below 0.7073), and moved to the
//!    quadrant's side when it is not on it;
//! 3. the plane through the two path points and `c1`; in it the ellipsoid
//!    is an ellipse, and the tangent points from each path point are found
//!    in closed form (an affine map makes the ellipse a circle and keeps
//!    tangency), the one on `c1`'s side;
//! 4. the length on the surface: the chords of rays from a point of the
//!    plane on a coordinate axis, at equal angles, one per millimetre of
//!    the chord from tangent point to tangent point (at most 499).
//!
//! The nearest surface point is Eberly's (Graphics Gems IV) root of a
//! polynomial by Newton's method from the same start OpenSim uses, with
//! its reduction to an ellipse for points on a coordinate plane.

use crate::model::Quadrant;
use crate::syntax::ast::Axis;
use crate::wrap::{Action, Contact};
use nalgebra::{Matrix2, Vector2, Vector3};
use std::f64::consts::PI;

const MU_BLEND_MIN: f64 = 0.7073;
const MU_BLEND_MAX: f64 = 0.9;
const FAN_SAMPLES: usize = 300;
const SV_BOUNDARY_BLEND: f64 = 0.3;
/// OpenSim's `ROUNDOFF_ERROR`: a coordinate this close to 0 is on a plane.
const ROUNDOFF: f64 = 2e-13;
/// The wanted length of one chord on the surface, m.
const SEGMENT: f64 = 0.001;

fn axis_index(a: Axis) -> usize {
    match a {
        Axis::X => 0,
        Axis::Y => 1,
        Axis::Z => 2,
    }
}

/// Component `i` of `v` (0: x, 1: y, else z).
fn at(v: &Vector3<f64>, i: usize) -> f64 {
    match i {
        0 => v.x,
        1 => v.y,
        _ => v.z,
    }
}

/// `v` with component `i` set to `x`.
fn with(mut v: Vector3<f64>, i: usize, x: f64) -> Vector3<f64> {
    match i {
        0 => v.x = x,
        1 => v.y = x,
        _ => v.z = x,
    }
    v
}

fn unit_or_zero(v: Vector3<f64>) -> Vector3<f64> {
    let n = v.norm();
    if n > 0.0 {
        v / n
    } else {
        Vector3::zeros()
    }
}

/// The wrap of the segment `p1`–`p2` (ellipsoid frame, m) over the
/// ellipsoid of radii `radii`.
pub fn ellipsoid(
    radii: Vector3<f64>,
    q: Quadrant,
    p1: Vector3<f64>,
    p2: Vector3<f64>,
) -> (Action, Option<Contact>) {
    let factor = 3.0 / radii.sum();
    let a = radii * factor;
    let (p1, p2) = (p1 * factor, p2 * factor);
    let level = |p: &Vector3<f64>| p.component_div(&a).norm_squared() - 1.0;
    let (p1e, p2e) = (level(&p1), level(&p2));
    if p1e < -0.0001 || p2e < -0.0001 {
        return (Action::Inside, None);
    }
    let p1p2 = p1 - p2;
    if (unit_or_zero(p1).dot(&unit_or_zero(p2)) - 1.0).abs() < 0.0001 {
        return (Action::NoWrap, None);
    }
    // Where the line crosses the surface: p2 + l * (p1 - p2).
    let (f1, f2) = (p1p2.component_div(&a), p2.component_div(&a));
    let (aa, bb, cc) = (f1.dot(&f1), 2.0 * f1.dot(&f2), f2.dot(&f2) - 1.0);
    let disc = bb * bb - 4.0 * aa * cc;
    if disc < 0.0 {
        return (Action::NoWrap, None);
    }
    let (l1, l2) = (
        (-bb + disc.sqrt()) / (2.0 * aa),
        (-bb - disc.sqrt()) / (2.0 * aa),
    );
    if !(l1 > 0.0 && l1 < 1.0 && l2 > 0.0 && l2 < 1.0) {
        return (Action::NoWrap, None);
    }
    let (r1, r2) = (p2 + l1 * p1p2, p2 + l2 * p1p2);
    let (c1, mu, fan_weight) = contact_point(&a, &radii, r1, r2, p1p2);
    let c1 = match q {
        Quadrant::All => c1,
        Quadrant::Half(ax, sign) => to_side(&a, &radii, c1, axis_index(ax), sign, mu, fan_weight),
    };
    // The plane through p1, p2 and c1: vs . x + vs4 = 0.
    let vs = unit_or_zero(p1p2.cross(&(p1 - c1)));
    let vs4 = -vs.dot(&c1);
    let Some(plane) = PlaneEllipse::new(&a, vs, c1) else {
        return (Action::NoWrap, None);
    };
    let t1 = if p1e.abs() < 0.0001 {
        p1
    } else {
        plane.tangent(p1, c1)
    };
    let t2 = if p2e.abs() < 0.0001 {
        p2
    } else {
        plane.tangent(p2, c1)
    };
    let mut far = false;
    let mut pts = surface_path(&a, t1, t2, vs, vs4, far, factor);
    if matches!(q, Quadrant::Half(..)) && pts.len() > 2 {
        // A wrong-way wrap (the first or last piece doubles back): the
        // other way round.
        let (w1, w2) = (pts.get(1).copied(), pts.iter().rev().nth(1).copied());
        if let (Some(w1), Some(w2)) = (w1, w2) {
            if (p1 - t1).dot(&(w1 - t1)) > 0.0 || (p2 - t2).dot(&(w2 - t2)) > 0.0 {
                far = true;
                pts = surface_path(&a, t1, t2, vs, vs4, far, factor);
            }
        }
    }
    let arc: f64 = pts
        .windows(2)
        .map(|w| match w {
            [x, y] => (y - x).norm(),
            _ => 0.0,
        })
        .sum();
    (
        Action::Mandatory,
        Some(Contact {
            t1: t1 / factor,
            t2: t2 / factor,
            arc: arc / factor,
        }),
    )
}

/// Step 2: `c1`, the segment's parallelism `mu` along its best axis (as
/// blended) and the fan's weight (`-inf` when the fan was not used).
fn contact_point(
    a: &Vector3<f64>,
    dims: &Vector3<f64>,
    r1: Vector3<f64>,
    r2: Vector3<f64>,
    p1p2: Vector3<f64>,
) -> (Vector3<f64>, f64, f64) {
    let r1r2 = r2 - r1;
    let dir = unit_or_zero(p1p2).abs();
    let mut best = 0;
    for i in 1..3 {
        if at(&dir, i) > at(&dir, best) {
            best = i;
        }
    }
    let t = -at(&r1, best) / at(&r1r2, best);
    let sv_frans = r1 + t * r1r2;
    let c1_frans = closest(a, dims, sv_frans, Some(best));
    let mut mu = at(&dir, best);
    if mu > MU_BLEND_MIN {
        let s = if !(0.0..=1.0).contains(&t) {
            0.0
        } else if t < SV_BOUNDARY_BLEND {
            t / SV_BOUNDARY_BLEND
        } else if t > 1.0 - SV_BOUNDARY_BLEND {
            (1.0 - t) / SV_BOUNDARY_BLEND
        } else {
            1.0
        };
        if s < 1.0 {
            mu = MU_BLEND_MIN + s * (mu - MU_BLEND_MIN);
        }
    }
    let mut c1 = if mu > MU_BLEND_MIN {
        c1_frans
    } else {
        Vector3::zeros()
    };
    let mut fan_weight = f64::NEG_INFINITY;
    if mu < MU_BLEND_MAX {
        let mut sum = Vector3::zeros();
        // Each sample starts from the last two roots, extrapolated (the
        // samples are evenly spaced), or from the last one.
        let (mut root, mut before): (Option<f64>, Option<f64>) = (None, None);
        for i in 1..FAN_SAMPLES - 1 {
            let sv = r1 + (i as f64 / FAN_SAMPLES as f64) * r1r2;
            let start = match (root, before) {
                (Some(t), Some(u)) => Some(2.0 * t - u),
                (t, _) => t,
            };
            let (c, t) = closest_from(a, dims, sv, None, start);
            (before, root) = (root, t);
            sum += unit_or_zero(c - sv);
        }
        let mid = r1 + 0.5 * r1r2;
        let tip = mid + unit_or_zero(sum);
        if mu <= MU_BLEND_MIN {
            c1 = closest(a, dims, tip, None);
            fan_weight = 1.0;
        } else {
            let tt = (mu - MU_BLEND_MIN) / (MU_BLEND_MAX - MU_BLEND_MIN);
            let fan = closest(a, dims, tip, None);
            c1 = closest(a, dims, tt * c1 + (1.0 - tt) * fan, None);
            fan_weight = 1.0 - tt;
        }
    }
    (c1, mu, fan_weight)
}

/// `c1` moved to the quadrant's side (axis `k`, `sign`) when it is not on
/// it: mirrored, then pulled back towards the plane by the fan's weight.
fn to_side(
    a: &Vector3<f64>,
    dims: &Vector3<f64>,
    c1: Vector3<f64>,
    k: usize,
    sign: i8,
    mu: f64,
    fan_weight: f64,
) -> Vector3<f64> {
    let on = if at(&c1, k) >= 0.0 { 1 } else { -1 };
    if on == sign {
        return c1;
    }
    let mut c = with(c1, k, -at(&c1, k));
    let mut w = if fan_weight == f64::NEG_INFINITY {
        1.0 - (mu - MU_BLEND_MIN) / (MU_BLEND_MAX - MU_BLEND_MIN)
    } else {
        fan_weight
    };
    if w > 1.0 {
        w = 1.0;
    }
    if w > 0.0 {
        // The bisection of c1 and its mirror image is the plane itself.
        c = with(c, k, at(&c, k) * (1.0 - w));
        c = closest(a, dims, c, None);
    }
    c
}

/// The ellipse where a plane through `o` with normal `n` cuts the
/// ellipsoid, as centre and the affine map to the unit circle.
struct PlaneEllipse {
    o: Vector3<f64>,
    e1: Vector3<f64>,
    e2: Vector3<f64>,
    /// The ellipse's centre in plane coordinates.
    centre: Vector2<f64>,
    /// Plane coordinates (from the centre) to the unit circle's.
    to_circle: Matrix2<f64>,
    from_circle: Matrix2<f64>,
}

impl PlaneEllipse {
    fn new(a: &Vector3<f64>, n: Vector3<f64>, o: Vector3<f64>) -> Option<PlaneEllipse> {
        if n.norm() < 0.5 {
            return None;
        }
        let helper = if n.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let e1 = n.cross(&helper).normalize();
        let e2 = n.cross(&e1);
        // x = o + s e1 + t e2 in sum (x_i / a_i)^2 = 1:
        // [s t] A [s t]' + 2 b . [s t] + c = 0.
        let (u1, u2, uo) = (e1.component_div(a), e2.component_div(a), o.component_div(a));
        let m = Matrix2::new(u1.dot(&u1), u1.dot(&u2), u1.dot(&u2), u2.dot(&u2));
        let b = Vector2::new(u1.dot(&uo), u2.dot(&uo));
        let c = uo.dot(&uo) - 1.0;
        let inv = m.try_inverse()?;
        let centre = -(inv * b);
        let k = b.dot(&(inv * b)) - c;
        if k.is_nan() || k <= 0.0 {
            return None;
        }
        let eig = m.symmetric_eigen();
        let v = eig.eigenvectors;
        let (l0, l1) = (eig.eigenvalues.x, eig.eigenvalues.y);
        if !(l0 > 0.0 && l1 > 0.0) {
            return None;
        }
        // (q - centre)' M (q - centre) = k: semi-axes sqrt(k / l) along v.
        let (s0, s1) = ((k / l0).sqrt(), (k / l1).sqrt());
        let from_circle = v * Matrix2::new(s0, 0.0, 0.0, s1);
        let to_circle = Matrix2::new(1.0 / s0, 0.0, 0.0, 1.0 / s1) * v.transpose();
        Some(PlaneEllipse {
            o,
            e1,
            e2,
            centre,
            to_circle,
            from_circle,
        })
    }

    fn circle(&self, x: Vector3<f64>) -> Vector2<f64> {
        let d = x - self.o;
        self.to_circle * (Vector2::new(d.dot(&self.e1), d.dot(&self.e2)) - self.centre)
    }

    fn space(&self, u: Vector2<f64>) -> Vector3<f64> {
        let q = self.centre + self.from_circle * u;
        self.o + q.x * self.e1 + q.y * self.e2
    }

    /// The tangent point from `p` (in the plane) on the side of `near`.
    fn tangent(&self, p: Vector3<f64>, near: Vector3<f64>) -> Vector3<f64> {
        let (u, w) = (self.circle(p), self.circle(near));
        let d = u.norm();
        let f = u.y.atan2(u.x);
        let g = (1.0 / d).clamp(-1.0, 1.0).acos();
        let (ta, tb) = (f + g, f - g);
        let fw = w.y.atan2(w.x);
        let gap = |t: f64| {
            let x = (t - fw).rem_euclid(2.0 * PI);
            x.min(2.0 * PI - x)
        };
        let t = if gap(ta) <= gap(tb) { ta } else { tb };
        self.space(Vector2::new(t.cos(), t.sin()))
    }
}

/// Step 4: the points on the surface from `r1` to `r2` (scaled
/// coordinates), as OpenSim's `CalcDistanceOnEllipsoid` places them.
fn surface_path(
    a: &Vector3<f64>,
    r1: Vector3<f64>,
    r2: Vector3<f64>,
    vs: Vector3<f64>,
    vs4: f64,
    far: bool,
    factor: f64,
) -> Vec<Vector3<f64>> {
    let len = (r1 - r2).norm() / factor;
    if len < SEGMENT {
        return vec![r1, r2];
    }
    let n = ((len / SEGMENT) as usize).clamp(1, 499);
    let mut imax = 0;
    for i in 1..3 {
        if at(&vs, i).abs() > at(&vs, imax).abs() {
            imax = i;
        }
    }
    let u = with(Vector3::zeros(), imax, 1.0);
    let a0 = u * (-vs4 / vs.dot(&u));
    let ar1 = unit_or_zero(r1 - a0);
    let ar2 = unit_or_zero(r2 - a0);
    let phi0 = ar1.dot(&ar2).clamp(-1.0, 1.0).acos();
    let dphi = if far {
        -(2.0 * PI - phi0) / n as f64
    } else {
        phi0 / n as f64
    };
    let vsz = unit_or_zero(ar1.cross(&ar2));
    let vsy = vsz.cross(&ar1);
    let mut pts = Vec::with_capacity(n + 1);
    pts.push(r1);
    let f2 = a0.component_div(a);
    for i in 0..n.saturating_sub(1) {
        let phi = (i + 1) as f64 * dphi;
        let r = phi.cos() * ar1 + phi.sin() * vsy;
        let f1 = r.component_div(a);
        let (aa, bb, cc) = (f1.dot(&f1), 2.0 * f1.dot(&f2), f2.dot(&f2) - 1.0);
        let mu3 = (-bb + (bb * bb - 4.0 * aa * cc).max(0.0).sqrt()) / (2.0 * aa);
        pts.push(a0 + mu3 * r);
    }
    pts.push(r2);
    pts
}

/// The surface point nearest to `p` (Eberly): on a coordinate plane
/// (`special`, or found within OpenSim's round-off) the ellipse of that
/// plane, else Newton's method on the sixth-degree polynomial from OpenSim's
/// start. `dims` are the unscaled radii, which choose among planes.
fn closest(
    a: &Vector3<f64>,
    dims: &Vector3<f64>,
    p: Vector3<f64>,
    special: Option<usize>,
) -> Vector3<f64> {
    closest_from(a, dims, p, special, None).0
}

/// [`closest`], and for a point on no coordinate plane its root `t` of
/// Eberly's polynomial, Newton's method started from `start` where given
/// (from the roots of points nearby: the fan's samples are in a row, and
/// each starts from the two before, extrapolated), else from OpenSim's
/// start. A start that does not converge, or converges off the nearest
/// point's branch or off the surface, is tried again from OpenSim's.
fn closest_from(
    a: &Vector3<f64>,
    dims: &Vector3<f64>,
    p: Vector3<f64>,
    special: Option<usize>,
    start: Option<f64>,
) -> (Vector3<f64>, Option<f64>) {
    let special = special.or_else(|| {
        let mut pick = None;
        let mut least = f64::INFINITY;
        for i in 0..3 {
            if at(&p, i).abs() <= ROUNDOFF {
                let sum: f64 = (0..3).filter(|j| *j != i).map(|j| at(dims, j)).sum();
                if least > sum {
                    pick = Some(i);
                    least = sum;
                }
            }
        }
        pick
    });
    match special {
        Some(0) => {
            let (y, z) = closest_on_ellipse(a.y, a.z, p.y, p.z);
            (Vector3::new(p.x, y, z), None)
        }
        Some(1) => {
            let (z, x) = closest_on_ellipse(a.z, a.x, p.z, p.x);
            (Vector3::new(x, p.y, z), None)
        }
        Some(_) => {
            let (x, y) = closest_on_ellipse(a.x, a.y, p.x, p.y);
            (Vector3::new(x, y, p.z), None)
        }
        None => {
            let (a2, b2, c2) = (a.x * a.x, a.y * a.y, a.z * a.z);
            let (a2u2, b2v2, c2w2) = (a2 * p.x * p.x, b2 * p.y * p.y, c2 * p.z * p.z);
            let cold = if p.component_div(a).norm_squared() < 1.0 {
                0.0
            } else {
                a.max() * p.norm()
            };
            let at = |t: f64| {
                Vector3::new(
                    a2 * p.x / (t + a2),
                    b2 * p.y / (t + b2),
                    c2 * p.z / (t + c2),
                )
            };
            // Newton's method on the polynomial from `t`, `more` steps
            // after it met the tolerance: the root, and whether it met it.
            let newton = |mut t: f64, mut more: usize| {
                for _ in 0..64 {
                    let (pp, qq, rr) = (t + a2, t + b2, t + c2);
                    let (p2, q2, r2) = (pp * pp, qq * qq, rr * rr);
                    let f = p2 * q2 * r2 - a2u2 * q2 * r2 - b2v2 * p2 * r2 - c2w2 * p2 * q2;
                    if f.abs() < 1e-9 {
                        if more == 0 {
                            return (t, true);
                        }
                        more -= 1;
                    }
                    let (pq, pr, qr, pqr) = (pp * qq, pp * rr, qq * rr, pp * qq * rr);
                    let fp = 2.0
                        * (pqr * (qr + pr + pq)
                            - a2u2 * qr * (qq + rr)
                            - b2v2 * pr * (pp + rr)
                            - c2w2 * pq * (pp + qq));
                    t -= f / fp;
                }
                (t, false)
            };
            // The nearest point's root is the one above every pole, -a²
            // (its factors positive: the point on `p`'s side of each
            // plane), where the polynomial has no other; and the
            // polynomial's tolerance is met near a pole by points off the
            // surface, so a started root must put its point on it.
            let pole = -(a2.min(b2).min(c2));
            let on_surface = |t: f64| (at(t).component_div(a).norm_squared() - 1.0).abs() < 1e-6;
            // A started root takes one step more than the tolerance asks:
            // where the factors are small (a point deep inside, its nearest
            // point along the short axis) the tolerance leaves the point
            // 1e-7 off, and the step past it brings it to rounding.
            let t = match start.filter(|t| t.is_finite()).map(|t| newton(t, 1)) {
                Some((t, true)) if t > pole && on_surface(t) => t,
                _ => newton(cold, 0).0,
            };
            (at(t), Some(t))
        }
    }
}

/// The point of the ellipse `(x/a)^2 + (y/b)^2 = 1` nearest to `(u, v)`
/// (Eberly), with the cases of a point on an axis.
fn closest_on_ellipse(a: f64, b: f64, u: f64, v: f64) -> (f64, f64) {
    let (a2, b2) = (a * a, b * b);
    let (a2u2, b2v2) = (a2 * u * u, b2 * v * v);
    let (near_x, near_y) = (u.abs() <= ROUNDOFF, v.abs() <= ROUNDOFF);
    if near_x && near_y {
        return if a < b {
            (if u < 0.0 { -a } else { a }, v)
        } else {
            (u, if v < 0.0 { -b } else { b })
        };
    }
    if near_x {
        return if a >= b || v.abs() >= b - a2 / b {
            (u, if v >= 0.0 { b } else { -b })
        } else {
            let y = b2 * v / (b2 - a2);
            let ydb = y / b;
            (a * (1.0 - ydb * ydb).abs().sqrt(), y)
        };
    }
    if near_y {
        return if b >= a || u.abs() >= a - b2 / a {
            (if u >= 0.0 { a } else { -a }, v)
        } else {
            let x = a2 * u / (a2 - b2);
            let xda = x / a;
            (x, b * (1.0 - xda * xda).abs().sqrt())
        };
    }
    let mut t = if (u / a).powi(2) + (v / b).powi(2) < 1.0 {
        0.0
    } else {
        a.max(b) * (u * u + v * v).sqrt()
    };
    let (mut pp, mut qq) = (t + a2, t + b2);
    for _ in 0..64 {
        pp = t + a2;
        qq = t + b2;
        let f = pp * pp * qq * qq - a2u2 * qq * qq - b2v2 * pp * pp;
        if f.abs() < 1e-9 {
            break;
        }
        let fp = 2.0 * (pp * qq * (pp + qq) - a2u2 * qq - b2v2 * pp);
        t -= f / fp;
    }
    (a2 * u / pp, b2 * v / qq)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::indexing_slicing)]
    use super::*;

    /// The nearest surface point from a start given (the fan's warm
    /// start) against the root found by bisection to 1e-15 on the branch
    /// above the poles, where it is the only one: along a chord through an
    /// ellipsoid, each sample started from the root of the one before, and
    /// from starts that are poor (far out, near a pole where the
    /// polynomial is small everywhere, not a number), the answer is within
    /// 5e-8 of it, as OpenSim's start is (its tolerance, 1e-9 on the
    /// polynomial, leaves about 1e-8).
    #[test]
    fn a_started_nearest_point_is_the_root() {
        let a = Vector3::new(1.4, 0.9, 0.7);
        let (a2, b2, c2) = (a.x * a.x, a.y * a.y, a.z * a.z);
        let (r1, r2) = (Vector3::new(-1.2, 0.2, 0.1), Vector3::new(1.1, -0.3, 0.2));
        let exact = |p: Vector3<f64>| {
            let point = |t: f64| {
                Vector3::new(
                    a2 * p.x / (t + a2),
                    b2 * p.y / (t + b2),
                    c2 * p.z / (t + c2),
                )
            };
            let f = |t: f64| point(t).component_div(&a).norm_squared() - 1.0;
            let (mut lo, mut hi) = (-c2 + 1e-15, 10.0);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if f(mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            point(0.5 * (lo + hi))
        };
        let (mut root, mut started) = (None, 0);
        for i in 1..FAN_SAMPLES - 1 {
            let sv = r1 + (i as f64 / FAN_SAMPLES as f64) * (r2 - r1);
            let want = exact(sv);
            assert!(
                (closest(&a, &a, sv, None) - want).norm() < 5e-8,
                "cold, sample {i}"
            );
            for start in [root, Some(1e6), Some(-0.999 * c2), Some(f64::NAN)] {
                let (c, t) = closest_from(&a, &a, sv, None, start);
                assert!(
                    (c - want).norm() < 5e-8,
                    "sample {i} from {start:?}: {c} vs {want}"
                );
                if start == root {
                    root = t;
                }
            }
            started += usize::from(root.is_some());
        }
        // Every sample but one on the plane y = 0 (solved as an ellipse,
        // no root) gave the next its start.
        assert_eq!(started, FAN_SAMPLES - 3);
    }

    /// On a sphere (equal radii) the plane through both points and the
    /// centre side gives the great circle: the tangents and the arc are
    /// known; the chords fall short of the arc by about `L θ² / 24` per
    /// chord.
    #[test]
    fn a_sphere_as_an_ellipsoid_is_the_great_circle() {
        let r = 0.02;
        let p1 = Vector3::new(-0.05, 0.001, 0.0);
        let p2 = Vector3::new(0.05, 0.001, 0.0);
        let (act, c) = ellipsoid(Vector3::new(r, r, r), Quadrant::All, p1, p2);
        assert_eq!(act, Action::Mandatory);
        let c = c.unwrap();
        // Exact: two tangents from distance d, and the arc over +y between
        // the tangent points, the angle between the points' directions
        // less twice acos(r / d).
        let d = p1.norm();
        let tangent = (d * d - r * r).sqrt();
        let theta = p1.angle(&p2) - 2.0 * (r / d).acos();
        assert!((c.arc - r * theta).abs() < 2e-6, "{} {}", c.arc, r * theta);
        assert!(c.arc < r * theta, "chords fall short of the arc");
        assert!(((c.t1 - p1).norm() - tangent).abs() < 1e-12);
        assert!(((p2 - c.t2).norm() - tangent).abs() < 1e-12);
        assert!((c.t1.norm() - r).abs() < 1e-12 && c.t1.y > 0.0);
    }
}
