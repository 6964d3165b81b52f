//! Spatial algebra: rigid placements, motion and force vectors, rigid-body inertia.
//!
//! Conventions (the same as Pinocchio's): a spatial vector stacks its linear part above its
//! angular part; a motion vector `(v, ω)` is the velocity of the point at the frame origin and the
//! angular velocity, both in frame coordinates; a force vector `(f, n)` is the force and the moment
//! about the frame origin.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// 3-vector of `f64`.
pub type Vec3 = Vector3<f64>;
/// 3×3 matrix of `f64`.
pub type Mat3 = Matrix3<f64>;

/// Skew-symmetric matrix `[a]×` with `[a]× b = a × b`.
#[inline]
pub fn skew(a: &Vec3) -> Mat3 {
    Mat3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Rotation by `angle` about the unit vector `axis` (Rodrigues' formula).
#[inline]
pub fn axis_angle(axis: &Vec3, angle: f64) -> Mat3 {
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    let (x, y, z) = (axis.x, axis.y, axis.z);
    // R = c I + s [a]× + (1 − c) a aᵀ, written out.
    Mat3::new(
        c + t * x * x,
        t * x * y - s * z,
        t * x * z + s * y,
        t * x * y + s * z,
        c + t * y * y,
        t * y * z - s * x,
        t * x * z - s * y,
        t * y * z + s * x,
        c + t * z * z,
    )
}

/// Exponential map: the rotation by the rotation vector `w` (axis · angle).
pub fn rotation_exp(w: &Vec3) -> Mat3 {
    let angle = w.norm();
    if angle < 1e-12 {
        return Mat3::identity() + skew(w);
    }
    axis_angle(&(w / angle), angle)
}

/// Rotation vector (axis·angle, angle in [0, π]) of a rotation matrix: the log map SO(3) → so(3).
/// The angle is taken with atan2 (accurate near 0 and π); near π the axis comes from the symmetric
/// part, R + Rᵀ = 2 cos θ I + 2 (1 − cos θ) n nᵀ, with its sign from the antisymmetric part.
pub fn rotation_log(r: &Mat3) -> Vec3 {
    // vee(R − Rᵀ) = 2 sin θ n, tr R − 1 = 2 cos θ.
    let vee = Vec3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]);
    let two_sin = vee.norm();
    let two_cos = r.trace() - 1.0;
    let angle = two_sin.atan2(two_cos);
    if angle < 1e-4 {
        // θ/(2 sin θ) = ½ (1 + θ²/6 + O(θ⁴)).
        return vee * (0.5 + angle * angle / 12.0);
    }
    if angle < std::f64::consts::PI - 1e-4 {
        return vee * (angle / two_sin);
    }
    let c = 0.5 * two_cos;
    let b = (r + r.transpose()) * 0.5 - Mat3::identity() * c; // (1 − c) n nᵀ
    let k = if b[(0, 0)] >= b[(1, 1)] && b[(0, 0)] >= b[(2, 2)] {
        0
    } else if b[(1, 1)] >= b[(2, 2)] {
        1
    } else {
        2
    };
    let mut axis: Vec3 = b.column(k).into_owned();
    let norm = axis.norm();
    if norm > 0.0 {
        axis /= norm;
    }
    if axis.dot(&vee) < 0.0 {
        axis = -axis;
    }
    axis * angle
}

/// A rigid placement `(R, p)` of a child frame in a parent frame: `x_parent = R x_child + p`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Rotation taking child coordinates to parent coordinates.
    pub rotation: Mat3,
    /// Position of the child origin in parent coordinates.
    pub translation: Vec3,
}

impl Default for Placement {
    fn default() -> Self {
        Self::identity()
    }
}

impl Placement {
    /// The identity placement.
    pub fn identity() -> Self {
        Self { rotation: Mat3::identity(), translation: Vec3::zeros() }
    }

    /// Placement from URDF `xyz` and fixed-axis `rpy` (R = Rz(yaw)·Ry(pitch)·Rx(roll)).
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        let (sr, cr) = rpy[0].sin_cos();
        let (sp, cp) = rpy[1].sin_cos();
        let (sy, cy) = rpy[2].sin_cos();
        let rotation = Mat3::new(
            cy * cp,
            cy * sp * sr - sy * cr,
            cy * sp * cr + sy * sr,
            sy * cp,
            sy * sp * sr + cy * cr,
            sy * sp * cr - cy * sr,
            -sp,
            cp * sr,
            cp * cr,
        );
        Self { rotation, translation: Vec3::from(xyz) }
    }

    /// `self ∘ other`: placement of `other`'s child in `self`'s parent.
    #[inline]
    pub fn compose(&self, other: &Placement) -> Placement {
        Placement {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }

    /// The inverse placement.
    #[inline]
    pub fn inverse(&self) -> Placement {
        let rt = self.rotation.transpose();
        Placement { rotation: rt, translation: -(rt * self.translation) }
    }

    /// A point given in child coordinates, in parent coordinates.
    #[inline]
    pub fn act_point(&self, x: &Vec3) -> Vec3 {
        self.rotation * x + self.translation
    }

    /// A motion vector given in the child frame, expressed in the parent frame.
    #[inline]
    pub fn act_motion(&self, m: &Motion) -> Motion {
        let angular = self.rotation * m.angular;
        Motion { linear: self.rotation * m.linear + self.translation.cross(&angular), angular }
    }

    /// A motion vector given in the parent frame, expressed in the child frame.
    #[inline]
    pub fn inverse_act_motion(&self, m: &Motion) -> Motion {
        let rt = self.rotation.transpose();
        Motion { linear: rt * (m.linear - self.translation.cross(&m.angular)), angular: rt * m.angular }
    }

    /// A force vector given in the child frame, expressed in the parent frame.
    #[inline]
    pub fn act_force(&self, f: &Force) -> Force {
        let linear = self.rotation * f.linear;
        Force { linear, angular: self.rotation * f.angular + self.translation.cross(&linear) }
    }

    /// A rigid-body inertia given in the child frame, expressed in the parent frame.
    #[inline]
    pub fn act_inertia(&self, i: &Inertia) -> Inertia {
        let r = &self.rotation;
        let p = &self.translation;
        let rh = r * i.first_moment;
        // Parallel-axis theorem for the inertia about the new origin, written for (m, m·c, I_o):
        // R I_o Rᵀ − ([p]×[Rh]× + [Rh]×[p]×) − m [p]×², with [a]×[b]× = b aᵀ − (a·b) I.
        let io: [[f64; 3]; 3] = std::array::from_fn(|a| std::array::from_fn(|b| i.rotational[(a, b)]));
        let rot = rotate_symmetric(r, &io);
        let diagonal = 2.0 * p.dot(&rh) + i.mass * p.dot(p);
        let mut out = Mat3::zeros();
        for a in 0..3 {
            for b in a..3 {
                let mut v = rot[a][b] - p[a] * rh[b] - rh[a] * p[b] - i.mass * p[a] * p[b];
                if a == b {
                    v += diagonal;
                }
                out[(a, b)] = v;
                out[(b, a)] = v;
            }
        }
        Inertia { mass: i.mass, first_moment: rh + p * i.mass, rotational: out }
    }

    /// The 6×6 matrix `X` with `X·m = self.inverse_act_motion(m)` (parent → child motion map).
    pub fn inverse_motion_matrix(&self) -> Matrix6<f64> {
        let rt = self.rotation.transpose();
        let mut x = Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&rt);
        x.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-(rt * skew(&self.translation))));
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&rt);
        x
    }

    /// `out += Xᵀ·A·X` for a symmetric 6×6 `A` given in the child frame ([`Self::act_symmetric6`]
    /// added into the parent's articulated inertia).
    #[inline]
    pub fn add_act_symmetric6(&self, a: &Matrix6<f64>, out: &mut Matrix6<f64>) {
        let base = *out;
        self.act_symmetric6_onto(a, &base, out);
    }

    /// `out = base + Xᵀ·A·X` for a symmetric 6×6 `A` given in the child frame: the blocks written
    /// out so that each symmetric block is formed once (its upper triangle) and the skew products
    /// P·M take six products a column, with no temporaries of 6×6. The inner loop of ABA.
    #[inline]
    pub fn act_symmetric6_onto(&self, a: &Matrix6<f64>, base: &Matrix6<f64>, out: &mut Matrix6<f64>) {
        let r = &self.rotation;
        let block = |i0: usize, j0: usize| -> [[f64; 3]; 3] {
            std::array::from_fn(|i| std::array::from_fn(|j| a[(i0 + i, j0 + j)]))
        };
        let a1 = rotate_symmetric(r, &block(0, 0));
        let b1 = rotate(r, &block(0, 3));
        let c1 = rotate_symmetric(r, &block(3, 3));
        let t = [self.translation.x, self.translation.y, self.translation.z];
        let pa = skew_times(&t, &a1);
        let pb = skew_times(&t, &b1);
        // P·A'·P, symmetric: (P A')·P column by column, P's columns being t × e_j.
        let pap = |i: usize, j: usize| match j {
            0 => pa[i][1] * t[2] - pa[i][2] * t[1],
            1 => pa[i][2] * t[0] - pa[i][0] * t[2],
            _ => pa[i][0] * t[1] - pa[i][1] * t[0],
        };
        for i in 0..3 {
            for j in 0..3 {
                out[(i, j)] = base[(i, j)] + a1[i][j];
                // B' − A'P = B' + (P A')ᵀ.
                let tr = b1[i][j] + pa[j][i];
                out[(i, j + 3)] = base[(i, j + 3)] + tr;
                out[(j + 3, i)] = base[(j + 3, i)] + tr;
                out[(i + 3, j + 3)] = base[(i + 3, j + 3)] + (c1[i][j] + pb[i][j] + pb[j][i] - pap(i, j));
            }
        }
    }

    /// `Xᵀ·A·X` for a symmetric 6×6 `A` given in the child frame, with `X` the parent → child
    /// motion map: the articulated-body inertia `A` expressed in the parent frame
    /// ([`Self::act_symmetric6_onto`] zeros).
    #[inline]
    pub fn act_symmetric6(&self, a: &Matrix6<f64>) -> Matrix6<f64> {
        let mut out = Matrix6::zeros();
        self.act_symmetric6_onto(a, &Matrix6::zeros(), &mut out);
        out
    }
}

/// R·M·Rᵀ of a 3×3 matrix.
#[inline]
fn rotate(r: &Mat3, m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let rm: [[f64; 3]; 3] = std::array::from_fn(|i| {
        std::array::from_fn(|j| r[(i, 0)] * m[0][j] + r[(i, 1)] * m[1][j] + r[(i, 2)] * m[2][j])
    });
    std::array::from_fn(|i| {
        std::array::from_fn(|j| rm[i][0] * r[(j, 0)] + rm[i][1] * r[(j, 1)] + rm[i][2] * r[(j, 2)])
    })
}

/// R·M·Rᵀ of a symmetric 3×3 matrix: its upper triangle, mirrored.
#[inline]
fn rotate_symmetric(r: &Mat3, m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let rm: [[f64; 3]; 3] = std::array::from_fn(|i| {
        std::array::from_fn(|j| r[(i, 0)] * m[0][j] + r[(i, 1)] * m[1][j] + r[(i, 2)] * m[2][j])
    });
    let mut out = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in i..3 {
            let v = rm[i][0] * r[(j, 0)] + rm[i][1] * r[(j, 1)] + rm[i][2] * r[(j, 2)];
            out[i][j] = v;
            out[j][i] = v;
        }
    }
    out
}

/// [t]×·M, six products a column.
#[inline]
fn skew_times(t: &[f64; 3], m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    [
        std::array::from_fn(|j| t[1] * m[2][j] - t[2] * m[1][j]),
        std::array::from_fn(|j| t[2] * m[0][j] - t[0] * m[2][j]),
        std::array::from_fn(|j| t[0] * m[1][j] - t[1] * m[0][j]),
    ]
}

/// A spatial motion vector (twist or spatial acceleration).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Motion {
    /// Linear part: velocity (or acceleration) of the point at the frame origin.
    pub linear: Vec3,
    /// Angular part.
    pub angular: Vec3,
}

impl Motion {
    /// The zero motion.
    #[inline]
    pub fn zero() -> Self {
        Self { linear: Vec3::zeros(), angular: Vec3::zeros() }
    }

    /// Motion cross product `self × m` (derivative of `m` moving with velocity `self`).
    #[inline]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            linear: self.angular.cross(&m.linear) + self.linear.cross(&m.angular),
            angular: self.angular.cross(&m.angular),
        }
    }

    /// Force cross product `self ×* f`.
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            linear: self.angular.cross(&f.linear),
            angular: self.angular.cross(&f.angular) + self.linear.cross(&f.linear),
        }
    }

    /// Inner product with a force (power).
    #[inline]
    pub fn dot(&self, f: &Force) -> f64 {
        self.linear.dot(&f.linear) + self.angular.dot(&f.angular)
    }

    /// As a stacked 6-vector `[linear; angular]`.
    #[inline]
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(
            self.linear.x,
            self.linear.y,
            self.linear.z,
            self.angular.x,
            self.angular.y,
            self.angular.z,
        )
    }

    /// From a stacked 6-vector `[linear; angular]`.
    #[inline]
    pub fn from_vector(v: &Vector6<f64>) -> Self {
        Self { linear: Vec3::new(v[0], v[1], v[2]), angular: Vec3::new(v[3], v[4], v[5]) }
    }

    /// `self + k·m`.
    #[inline]
    pub fn add_scaled(&self, m: &Motion, k: f64) -> Motion {
        Motion { linear: self.linear + m.linear * k, angular: self.angular + m.angular * k }
    }

    /// The 6×6 matrix of `self ×` (motion cross product).
    pub fn cross_matrix(&self) -> Matrix6<f64> {
        let w = skew(&self.angular);
        let v = skew(&self.linear);
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&w);
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&v);
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&w);
        m
    }

    /// The 6×6 matrix of `self ×*` (force cross product), equal to `-(self ×)ᵀ`.
    pub fn cross_force_matrix(&self) -> Matrix6<f64> {
        let w = skew(&self.angular);
        let v = skew(&self.linear);
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&w);
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&v);
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&w);
        m
    }
}

/// A spatial force vector (wrench, or momentum).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Force {
    /// Force.
    pub linear: Vec3,
    /// Moment about the frame origin.
    pub angular: Vec3,
}

impl Force {
    /// The zero force.
    #[inline]
    pub fn zero() -> Self {
        Self { linear: Vec3::zeros(), angular: Vec3::zeros() }
    }

    /// As a stacked 6-vector `[linear; angular]`.
    #[inline]
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(
            self.linear.x,
            self.linear.y,
            self.linear.z,
            self.angular.x,
            self.angular.y,
            self.angular.z,
        )
    }

    /// The 6×6 matrix `B` with `B·m = m ×* self` for every motion `m` (the "bar" operator of
    /// the Coriolis-matrix factorization).
    pub fn cross_bar_matrix(&self) -> Matrix6<f64> {
        let fl = skew(&self.linear);
        let fa = skew(&self.angular);
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-fl));
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-fl));
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-fa));
        m
    }
}

impl std::ops::Add for Force {
    type Output = Force;
    #[inline]
    fn add(self, o: Force) -> Force {
        Force { linear: self.linear + o.linear, angular: self.angular + o.angular }
    }
}

impl std::ops::AddAssign for Force {
    #[inline]
    fn add_assign(&mut self, o: Force) {
        self.linear += o.linear;
        self.angular += o.angular;
    }
}

/// A rigid-body spatial inertia, stored as mass `m`, first moment `h = m·c` and rotational
/// inertia about the frame origin `I_o = I_c − m[c]×²`. This form adds by plain summation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    /// Mass, kg.
    pub mass: f64,
    /// First moment of mass `m·c` about the frame origin, kg·m.
    pub first_moment: Vec3,
    /// Rotational inertia about the frame origin, kg·m².
    pub rotational: Mat3,
}

impl Default for Inertia {
    fn default() -> Self {
        Self::zero()
    }
}

impl Inertia {
    /// No mass.
    pub fn zero() -> Self {
        Self { mass: 0.0, first_moment: Vec3::zeros(), rotational: Mat3::zeros() }
    }

    /// From mass, centre of mass and rotational inertia about the centre of mass.
    pub fn from_com(mass: f64, com: Vec3, inertia_com: Mat3) -> Self {
        let sc = skew(&com);
        Self { mass, first_moment: com * mass, rotational: inertia_com - sc * sc * mass }
    }

    /// Centre of mass (zero for a massless body).
    pub fn com(&self) -> Vec3 {
        if self.mass > 0.0 {
            self.first_moment / self.mass
        } else {
            Vec3::zeros()
        }
    }

    /// Momentum `I·v` of a body moving with twist `v`.
    #[inline]
    pub fn apply(&self, v: &Motion) -> Force {
        let linear = v.linear * self.mass - self.first_moment.cross(&v.angular);
        let angular = self.rotational * v.angular + self.first_moment.cross(&v.linear);
        Force { linear, angular }
    }

    /// The 6×6 matrix of this inertia acting on `[linear; angular]` motions.
    pub fn to_matrix(&self) -> Matrix6<f64> {
        let sh = skew(&self.first_moment);
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Mat3::identity() * self.mass));
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sh));
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&sh);
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rotational);
        m
    }

    /// Kinetic energy `½ vᵀ I v` of a body moving with twist `v`.
    #[inline]
    pub fn kinetic_energy(&self, v: &Motion) -> f64 {
        0.5 * v.dot(&self.apply(v))
    }
}

impl std::ops::Add for Inertia {
    type Output = Inertia;
    #[inline]
    fn add(self, o: Inertia) -> Inertia {
        Inertia {
            mass: self.mass + o.mass,
            first_moment: self.first_moment + o.first_moment,
            rotational: self.rotational + o.rotational,
        }
    }
}

impl std::ops::AddAssign for Inertia {
    #[inline]
    fn add_assign(&mut self, o: Inertia) {
        self.mass += o.mass;
        self.first_moment += o.first_moment;
        self.rotational += o.rotational;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn placement() -> Placement {
        Placement::from_xyz_rpy([0.3, -0.2, 0.5], [0.4, -1.1, 2.0])
    }

    fn inertia() -> Inertia {
        let ic = Mat3::new(0.03, 0.001, -0.002, 0.001, 0.02, 0.003, -0.002, 0.003, 0.04);
        Inertia::from_com(2.5, Vec3::new(0.1, -0.05, 0.2), ic)
    }

    #[test]
    fn rotation_log_inverts_exp() {
        for w in [
            Vec3::new(0.3, -0.2, 0.9),
            Vec3::new(1e-9, 0.0, -2e-9),
            Vec3::zeros(),
            Vec3::new(0.0, 0.0, std::f64::consts::PI - 1e-9),
            Vec3::new(1.0, 2.0, -0.5).normalize() * (std::f64::consts::PI - 1e-4),
            Vec3::new(1.0, 2.0, -0.5).normalize() * 3.0,
        ] {
            let back = rotation_log(&rotation_exp(&w));
            assert!((back - w).norm() < 1e-7, "{w:?} -> {back:?}");
        }
        // Exactly π about x: either sign is the same rotation.
        let r = rotation_exp(&Vec3::new(std::f64::consts::PI, 0.0, 0.0));
        assert!((rotation_exp(&rotation_log(&r)) - r).norm() < 1e-12);
    }

    #[test]
    fn rpy_matches_axis_composition() {
        let p = Placement::from_xyz_rpy([0.0; 3], [0.4, -1.1, 2.0]);
        let r = axis_angle(&Vec3::z(), 2.0) * axis_angle(&Vec3::y(), -1.1) * axis_angle(&Vec3::x(), 0.4);
        assert!((p.rotation - r).norm() < 1e-15);
    }

    #[test]
    fn motion_transforms_are_inverse() {
        let x = placement();
        let m = Motion { linear: Vec3::new(1.0, 2.0, -3.0), angular: Vec3::new(-0.5, 0.2, 0.7) };
        let back = x.inverse_act_motion(&x.act_motion(&m));
        assert!((back.to_vector() - m.to_vector()).norm() < 1e-14);
        let xm = x.inverse_motion_matrix() * x.act_motion(&m).to_vector();
        assert!((xm - m.to_vector()).norm() < 1e-14);
    }

    #[test]
    fn power_is_frame_invariant() {
        let x = placement();
        let m = Motion { linear: Vec3::new(1.0, 2.0, -3.0), angular: Vec3::new(-0.5, 0.2, 0.7) };
        let f = Force { linear: Vec3::new(0.3, -1.0, 2.0), angular: Vec3::new(1.5, 0.1, -0.4) };
        let p_child = m.dot(&f);
        let p_parent = x.act_motion(&m).dot(&x.act_force(&f));
        assert!((p_child - p_parent).abs() < 1e-13);
    }

    #[test]
    fn inertia_transform_commutes_with_apply() {
        let x = placement();
        let i = inertia();
        let v = Motion { linear: Vec3::new(0.2, -0.4, 1.0), angular: Vec3::new(0.9, -0.3, 0.1) };
        // (X I) (X v) = X (I v)
        let lhs = x.act_inertia(&i).apply(&x.act_motion(&v));
        let rhs = x.act_force(&i.apply(&v));
        assert!((lhs.to_vector() - rhs.to_vector()).norm() < 1e-13);
        assert!((i.to_matrix() * v.to_vector() - i.apply(&v).to_vector()).norm() < 1e-14);
    }

    #[test]
    fn block_congruence_matches_dense_product() {
        let x = placement();
        let a = inertia().to_matrix() + Matrix6::from_fn(|r, c| ((r * 7 + c * 3) % 5) as f64 * 0.01);
        let a = (a + a.transpose()) * 0.5;
        let xm = x.inverse_motion_matrix();
        let dense = xm.transpose() * a * xm;
        assert!((x.act_symmetric6(&a) - dense).norm() < 1e-13);
        // Added into what is there, as ABA adds into the parent's articulated inertia.
        let mut out = a;
        x.add_act_symmetric6(&a, &mut out);
        assert!((out - a - dense).norm() < 1e-13);
    }

    #[test]
    fn cross_matrices_match_operators() {
        let v = Motion { linear: Vec3::new(0.2, -0.4, 1.0), angular: Vec3::new(0.9, -0.3, 0.1) };
        let m = Motion { linear: Vec3::new(1.0, 2.0, -3.0), angular: Vec3::new(-0.5, 0.2, 0.7) };
        let f = Force { linear: Vec3::new(0.3, -1.0, 2.0), angular: Vec3::new(1.5, 0.1, -0.4) };
        assert!((v.cross_matrix() * m.to_vector() - v.cross_motion(&m).to_vector()).norm() < 1e-14);
        assert!((v.cross_force_matrix() * f.to_vector() - v.cross_force(&f).to_vector()).norm() < 1e-14);
        assert!((f.cross_bar_matrix() * v.to_vector() - v.cross_force(&f).to_vector()).norm() < 1e-14);
        assert!((v.cross_force_matrix() + v.cross_matrix().transpose()).norm() < 1e-15);
    }
}
