//! Forward kinematics, frame placements, frame Jacobians and J̇q̇.
//!
//! Frame velocities and accelerations are given LOCAL_WORLD_ALIGNED (Pinocchio's name): at the
//! frame origin, in world axes, linear part first.

use crate::data::Data;
use crate::error::{check_data, check_vector, Result};
use crate::model::{Axis, FrameId, Joint, JointKind, Model};
use crate::spatial::{axis_angle, Mat3, Motion, Placement};
use nalgebra::{Matrix6xX, Vector6};

/// Placement of a joint's body in its parent body at joint coordinate `q`.
#[inline]
pub(crate) fn joint_placement(joint: &Joint, q: f64) -> Placement {
    if let Some((axis, sign)) = joint.unit_axis {
        return match axis {
            Axis::X => revolute_about_unit_axis::<0, 1, 2>(&joint.placement, sign, q),
            Axis::Y => revolute_about_unit_axis::<1, 2, 0>(&joint.placement, sign, q),
            Axis::Z => revolute_about_unit_axis::<2, 0, 1>(&joint.placement, sign, q),
        };
    }
    let motion = match joint.kind {
        JointKind::Revolute | JointKind::Continuous => {
            Placement { rotation: axis_angle(&joint.axis, q), translation: Default::default() }
        }
        JointKind::Prismatic => Placement { rotation: Mat3::identity(), translation: joint.axis * q },
    };
    joint.placement.compose(&motion)
}

/// `placement` composed with the rotation by `q` about ±e_K (`sign` = ±1; (K, A, B) cyclic), most
/// URDF joints: two columns of the fixed rotation mix, the third is scaled by the rotation's
/// diagonal entry, the translation stays. Every entry is the one [`axis_angle`] and the general
/// product give (their other terms are exact zeros), so this changes no result, only the work.
#[inline]
fn revolute_about_unit_axis<const K: usize, const A: usize, const B: usize>(
    placement: &Placement,
    sign: f64,
    q: f64,
) -> Placement {
    let (s, c) = q.sin_cos();
    let s = s * sign;
    // axis_angle's entry along the axis, c + (1 − c)·1, as it computes it.
    let d = c + (1.0 - c);
    let r0 = &placement.rotation;
    let (ca, cb) = (r0.column(A), r0.column(B));
    let mut r = Mat3::zeros();
    // The rotation about e_K takes e_A to c e_A + s e_B and e_B to −s e_A + c e_B.
    r.set_column(A, &(ca * c + cb * s));
    r.set_column(B, &(ca * -s + cb * c));
    r.set_column(K, &(r0.column(K) * d));
    Placement { rotation: r, translation: placement.translation }
}

/// Body placements `data.li_m_i` and `data.o_m_i` at configuration `q`.
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) -> Result<()> {
    check_data(model, data)?;
    check_vector("q", q, model.nv())?;
    fk_unchecked(model, data, q);
    Ok(())
}

pub(crate) fn fk_unchecked(model: &Model, data: &mut Data, q: &[f64]) {
    for &i in model.topological_order() {
        let j = &model.joints()[i];
        data.li_m_i[i] = joint_placement(j, q[i]);
        data.o_m_i[i] = match j.parent {
            Some(p) => data.o_m_i[p].compose(&data.li_m_i[i]),
            None => data.li_m_i[i],
        };
    }
}

/// World placement of a frame, from the body placements of the last kinematics call
/// (`forward_kinematics`, or RNEA and the other dynamics algorithms except CRBA and ABA, at the
/// same q).
pub fn frame_placement(model: &Model, data: &Data, frame: FrameId) -> Result<Placement> {
    check_data(model, data)?;
    let f = model.frame(frame)?;
    Ok(match f.body {
        Some(b) => data.o_m_i[b].compose(&f.placement),
        None => f.placement,
    })
}

/// Frame Jacobian at `q` into `data.jacobian` (6×n; rows: linear velocity of the frame origin,
/// then angular velocity, both in world axes). Columns of joints that do not move the frame
/// are zero.
pub fn frame_jacobian<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    frame: FrameId,
) -> Result<&'d Matrix6xX<f64>> {
    forward_kinematics(model, data, q)?;
    let p = frame_placement(model, data, frame)?.translation;
    data.jacobian.fill(0.0);
    let mut body = model.frame(frame)?.body;
    while let Some(i) = body {
        let j = &model.joints()[i];
        let o = &data.o_m_i[i];
        let axis = o.rotation * j.axis;
        let col = match j.kind {
            JointKind::Prismatic => Vector6::new(axis.x, axis.y, axis.z, 0.0, 0.0, 0.0),
            _ => {
                let lin = axis.cross(&(p - o.translation));
                Vector6::new(lin.x, lin.y, lin.z, axis.x, axis.y, axis.z)
            }
        };
        data.jacobian.set_column(i, &col);
        body = j.parent;
    }
    Ok(&data.jacobian)
}

/// J̇(q, q̇)q̇ of a frame: the classical acceleration of the frame origin (linear, then angular;
/// world axes) when q̈ = 0. Also leaves body twists in `data.v`.
pub fn frame_jdot_qdot(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    frame: FrameId,
) -> Result<Vector6<f64>> {
    let n = model.nv();
    check_data(model, data)?;
    check_vector("q", q, n)?;
    check_vector("v", v, n)?;
    let f = model.frame(frame)?;
    for &i in model.topological_order() {
        let j = &model.joints()[i];
        data.li_m_i[i] = joint_placement(j, q[i]);
        let vj = Motion { linear: j.subspace.linear * v[i], angular: j.subspace.angular * v[i] };
        let (o_parent, v_parent, a_parent) = match j.parent {
            Some(p) => (data.o_m_i[p], data.v[p], data.a[p]),
            None => (Placement::identity(), Motion::zero(), Motion::zero()),
        };
        data.o_m_i[i] = o_parent.compose(&data.li_m_i[i]);
        let x = &data.li_m_i[i];
        let vi = x.inverse_act_motion(&v_parent);
        let vi = Motion { linear: vi.linear + vj.linear, angular: vi.angular + vj.angular };
        let ai = x.inverse_act_motion(&a_parent);
        let ai = {
            let c = vi.cross_motion(&vj);
            Motion { linear: ai.linear + c.linear, angular: ai.angular + c.angular }
        };
        data.v[i] = vi;
        data.a[i] = ai;
    }
    let Some(b) = f.body else { return Ok(Vector6::zeros()) };
    let (vb, ab) = (data.v[b], data.a[b]);
    let r = f.placement.translation;
    // Frame origin velocity and spatial acceleration, body axes; then the classical correction.
    let v_lin = vb.linear + vb.angular.cross(&r);
    let a_lin = ab.linear + ab.angular.cross(&r) + vb.angular.cross(&v_lin);
    let rot = data.o_m_i[b].rotation;
    let lin = rot * a_lin;
    let ang = rot * ab.angular;
    Ok(Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z))
}
