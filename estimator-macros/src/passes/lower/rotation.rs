//! Rotations (`UnitQuaternion<f64>`): the quaternion algebra of nalgebra written on four nodes
//! (w, i, j, k), and the exponential map in functions that are smooth at zero
//! ([`Fun::HalfCos`], [`Fun::HalfSinc`]).

use super::{At, Lowerer, Value};
use crate::ir::{Fun, Graph, Id};

/// The Hamilton product a ⊗ b.
pub fn mul(g: &mut Graph, a: [Id; 4], b: [Id; 4]) -> [Id; 4] {
    let [aw, ai, aj, ak] = a;
    let [bw, bi, bj, bk] = b;
    let mut sum = |terms: [(f64, Id, Id); 4]| {
        let mut acc = g.constant(0.0);
        for (s, x, y) in terms {
            let p = g.mul(x, y);
            acc = if s > 0.0 {
                g.add(acc, p)
            } else {
                g.sub(acc, p)
            };
        }
        acc
    };
    [
        sum([
            (1.0, aw, bw),
            (-1.0, ai, bi),
            (-1.0, aj, bj),
            (-1.0, ak, bk),
        ]),
        sum([(1.0, aw, bi), (1.0, ai, bw), (1.0, aj, bk), (-1.0, ak, bj)]),
        sum([(1.0, aw, bj), (-1.0, ai, bk), (1.0, aj, bw), (1.0, ak, bi)]),
        sum([(1.0, aw, bk), (1.0, ai, bj), (-1.0, aj, bi), (1.0, ak, bw)]),
    ]
}

/// The conjugate (the inverse of a unit quaternion).
pub fn conj(g: &mut Graph, q: [Id; 4]) -> [Id; 4] {
    [q[0], g.neg(q[1]), g.neg(q[2]), g.neg(q[3])]
}

fn cross(g: &mut Graph, a: [Id; 3], b: [Id; 3]) -> [Id; 3] {
    let mut c = [a[0]; 3];
    for (k, (i, j)) in [(1, 2), (2, 0), (0, 1)].into_iter().enumerate() {
        let l = g.mul(a[i], b[j]);
        let r = g.mul(a[j], b[i]);
        c[k] = g.sub(l, r);
    }
    c
}

/// q v q⁻¹ as nalgebra computes it for a unit q: t = 2 (u × v), v + w t + u × t.
pub fn rotate(g: &mut Graph, q: [Id; 4], v: [Id; 3]) -> [Id; 3] {
    let u = [q[1], q[2], q[3]];
    let two = g.constant(2.0);
    let uv = cross(g, u, v);
    let t = uv.map(|c| g.mul(two, c));
    let ut = cross(g, u, t);
    let mut out = v;
    for k in 0..3 {
        let wt = g.mul(q[0], t[k]);
        let s = g.add(v[k], wt);
        out[k] = g.add(s, ut[k]);
    }
    out
}

/// The rotation matrix of q, column-major, in the homogeneous form nalgebra uses.
pub fn matrix(g: &mut Graph, q: [Id; 4]) -> Vec<Id> {
    let [w, i, j, k] = q;
    let two = g.constant(2.0);
    let sq = |g: &mut Graph, a: Id| g.powi(a, 2);
    let (ww, ii, jj, kk) = (sq(g, w), sq(g, i), sq(g, j), sq(g, k));
    let diag = |g: &mut Graph, p: Id, m1: Id, m2: Id| {
        let a = g.add(ww, p);
        let b = g.sub(a, m1);
        g.sub(b, m2)
    };
    let r00 = diag(g, ii, jj, kk);
    let r11 = diag(g, jj, ii, kk);
    let r22 = diag(g, kk, ii, jj);
    let off = |g: &mut Graph, a: Id, b: Id, c: Id, d: Id, plus: bool| {
        let p = g.mul(a, b);
        let q = g.mul(c, d);
        let s = if plus { g.add(p, q) } else { g.sub(p, q) };
        g.mul(two, s)
    };
    let r01 = off(g, i, j, w, k, false);
    let r02 = off(g, i, k, w, j, true);
    let r10 = off(g, i, j, w, k, true);
    let r12 = off(g, j, k, w, i, false);
    let r20 = off(g, i, k, w, j, false);
    let r21 = off(g, j, k, w, i, true);
    vec![r00, r10, r20, r01, r11, r21, r02, r12, r22]
}

/// Exp(v) = (cos(|v|/2), S(|v|²) v), S(t) = sin(√t/2)/√t, smooth at v = 0.
pub fn exp(g: &mut Graph, v: [Id; 3]) -> [Id; 4] {
    let mut t = g.constant(0.0);
    for c in v {
        let s = g.powi(c, 2);
        t = g.add(t, s);
    }
    let c = g.fun(Fun::HalfCos, t);
    let s = g.fun(Fun::HalfSinc, t);
    [c, g.mul(s, v[0]), g.mul(s, v[1]), g.mul(s, v[2])]
}

/// The tangent map into q: ∂(q ⊗ Exp(δθ))/∂δθ at δθ = 0, ½ (q ⊗ (0, e_k)) for k = 0, 1, 2,
/// row-major 4×3.
pub fn retract_jacobian(g: &mut Graph, q: [Id; 4]) -> [[Id; 3]; 4] {
    let half = g.constant(0.5);
    let [w, i, j, k] = q.map(|c| g.mul(half, c));
    let (ni, nj, nk) = (g.neg(i), g.neg(j), g.neg(k));
    [[ni, nj, nk], [w, nk, j], [k, w, ni], [nj, i, w]]
}

/// The tangent map out of y: ∂ 2 vec(y⁻¹ ⊗ q)/∂q at q = y, 2 [−v | w I − [v]×] for y = (w, v),
/// row-major 3×4.
pub fn local_jacobian(g: &mut Graph, y: [Id; 4]) -> [[Id; 4]; 3] {
    let two = g.constant(2.0);
    let [w, i, j, k] = y.map(|c| g.mul(two, c));
    let (ni, nj, nk) = (g.neg(i), g.neg(j), g.neg(k));
    [[ni, w, k, nj], [nj, nk, w, i], [nk, j, ni, w]]
}

impl Lowerer<'_> {
    /// A method of a rotation.
    pub(super) fn rotation_method(
        &mut self,
        q: [Id; 4],
        method: &syn::Ident,
        args: &[Value],
        at: At<'_>,
    ) -> Value {
        let name = method.to_string();
        let vector_arg = |s: &mut Self| -> Option<[Id; 3]> {
            match args {
                [Value::Mat {
                    rows: 3,
                    cols: 1,
                    data,
                }] => Some([data[0], data[1], data[2]]),
                [v] => {
                    s.err(
                        at,
                        format!("`{name}` takes a 3-vector, not {}", v.describe()),
                    );
                    None
                }
                _ => {
                    s.err(at, format!("`{name}` takes one argument, a 3-vector"));
                    None
                }
            }
        };
        let no_args = |s: &mut Self| -> bool {
            if args.is_empty() {
                true
            } else {
                s.err(at, format!("`{name}` takes no arguments"));
                false
            }
        };
        match name.as_str() {
            "clone" if args.is_empty() => Value::Quat(q),
            "inverse" | "conjugate" => {
                if !no_args(self) {
                    return Value::Poison;
                }
                Value::Quat(conj(self.g, q))
            }
            "to_rotation_matrix" => {
                if !no_args(self) {
                    return Value::Poison;
                }
                Value::mat(3, 3, matrix(self.g, q))
            }
            "transform_vector" | "inverse_transform_vector" => {
                let Some(v) = vector_arg(self) else {
                    return Value::Poison;
                };
                let q = if name == "transform_vector" {
                    q
                } else {
                    conj(self.g, q)
                };
                Value::mat(3, 1, rotate(self.g, q, v).to_vec())
            }
            _ => self.err(
                method,
                format!("unknown method `{name}` on a rotation: the model language supports {ROTATION_METHODS}, `*` with a rotation or a 3-vector, and the components `.w`, `.i`, `.j`, `.k`"),
            ),
        }
    }

    /// `UnitQuaternion::<name>(args)`.
    pub(super) fn rotation_constructor(
        &mut self,
        method: &syn::Ident,
        args: &[Value],
        at: At<'_>,
    ) -> Value {
        match (method.to_string().as_str(), args) {
            ("identity", []) => {
                let (one, zero) = (self.g.constant(1.0), self.g.constant(0.0));
                Value::Quat([one, zero, zero, zero])
            }
            ("from_scaled_axis" | "new", [Value::Mat { rows: 3, cols: 1, data }]) => {
                Value::Quat(exp(self.g, [data[0], data[1], data[2]]))
            }
            ("from_scaled_axis" | "new", [v]) => self.err(
                at,
                format!("`UnitQuaternion::{method}` takes a rotation vector (a 3-vector), not {}", v.describe()),
            ),
            ("identity", _) => self.err(at, "`UnitQuaternion::identity` takes no arguments"),
            ("from_scaled_axis" | "new", _) => self.err(
                at,
                format!("`UnitQuaternion::{method}` takes one argument, a rotation vector"),
            ),
            (other, _) => self.err(
                method,
                format!("unknown constructor `UnitQuaternion::{other}`: the model language supports `from_scaled_axis(v)` (also written `new(v)`) and `identity()`"),
            ),
        }
    }
}

const ROTATION_METHODS: &str =
    "`inverse`, `conjugate`, `to_rotation_matrix`, `transform_vector`, `inverse_transform_vector`";
