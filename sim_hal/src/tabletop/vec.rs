//! Small 3-vector helpers on `[f64; 3]` (the scene's own; nalgebra would do, these read shorter).

pub(crate) type V3 = [f64; 3];

pub(crate) fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub(crate) fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

pub(crate) fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}

/// `a` scaled to unit length, or `None` when it has none (or is not finite).
pub(crate) fn unit(a: V3) -> Option<V3> {
    let n = norm(a);
    (n.is_finite() && n > 1e-12).then(|| scale(a, 1.0 / n))
}

/// The point `o + t d`.
pub(crate) fn at(o: V3, d: V3, t: f64) -> V3 {
    add(o, scale(d, t))
}

/// `(x, y)` turned by −yaw about z (world into a frame turned by yaw).
pub(crate) fn unyaw(x: f64, y: f64, yaw: f64) -> [f64; 2] {
    let (s, c) = yaw.sin_cos();
    [c * x + s * y, -s * x + c * y]
}

/// `(x, y)` turned by +yaw about z (a turned frame into the world).
pub(crate) fn yaw2(x: f64, y: f64, yaw: f64) -> [f64; 2] {
    let (s, c) = yaw.sin_cos();
    [c * x - s * y, s * x + c * y]
}

pub(crate) fn finite(a: V3) -> bool {
    a.iter().all(|c| c.is_finite())
}
