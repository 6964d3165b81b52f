//! Rigid-body dynamics M(q)q̈ + C(q, q̇)q̇ + g(q) = τ (with rotor inertia on M's diagonal).
//!
//! Featherstone's algorithms (Rigid Body Dynamics Algorithms, 2008) in body frames: RNEA for
//! inverse dynamics, CRBA for M(q), ABA for forward dynamics. The Coriolis matrix is the
//! Christoffel-consistent factorization, so Ṁ − 2C is skew-symmetric.

use crate::data::Data;
use crate::error::{check_data, check_vector, ModelError, Result};
use crate::kinematics::{fk_unchecked, joint_placement};
use crate::model::Model;
use crate::spatial::{Force, Motion, Placement};
use nalgebra::{DMatrix, DVector, Matrix6, Vector6};

/// Recursive Newton–Euler: τ = RNEA(q, q̇, q̈), `None` meaning zero. Writes `data.tau`.
fn rnea_impl(model: &Model, data: &mut Data, q: &[f64], v: Option<&[f64]>, a: Option<&[f64]>) {
    let g = model.gravity();
    // The fixed base accelerates upwards at −g: gravity enters every body for free.
    let a_base = Motion { linear: -g, angular: Default::default() };
    for &i in model.topological_order() {
        let j = &model.joints()[i];
        let x = joint_placement(j, q[i]);
        data.li_m_i[i] = x;
        let qd = v.map_or(0.0, |v| v[i]);
        let qdd = a.map_or(0.0, |a| a[i]);
        let (v_parent, a_parent) = match j.parent {
            Some(p) => {
                data.o_m_i[i] = data.o_m_i[p].compose(&x);
                (data.v[p], data.a[p])
            }
            None => {
                data.o_m_i[i] = x;
                (Motion::zero(), a_base)
            }
        };
        let s = &j.subspace;
        let vi = x.inverse_act_motion(&v_parent).add_scaled(s, qd);
        let ai = x.inverse_act_motion(&a_parent).add_scaled(s, qdd).add_scaled(&vi.cross_motion(s), qd);
        let inertia = model.body_inertia(i);
        data.f[i] = inertia.apply(&ai) + vi.cross_force(&inertia.apply(&vi));
        data.v[i] = vi;
        data.a[i] = ai;
    }
    for &i in model.topological_order().iter().rev() {
        let j = &model.joints()[i];
        data.tau[i] = j.subspace.dot(&data.f[i]) + j.armature * a.map_or(0.0, |a| a[i]);
        if let Some(p) = j.parent {
            let fp = data.li_m_i[i].act_force(&data.f[i]);
            data.f[p] += fp;
        }
    }
}

/// Inverse dynamics τ = M(q)q̈ + C(q, q̇)q̇ + g(q) into `data.tau`.
pub fn rnea<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
) -> Result<&'d DVector<f64>> {
    let n = model.nv();
    check_data(model, data)?;
    check_vector("q", q, n)?;
    check_vector("v", v, n)?;
    check_vector("a", a, n)?;
    rnea_impl(model, data, q, Some(v), Some(a));
    Ok(&data.tau)
}

/// Nonlinear effects h(q, q̇) = C(q, q̇)q̇ + g(q) into `data.nle`.
pub fn nonlinear_effects<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<&'d DVector<f64>> {
    let n = model.nv();
    check_data(model, data)?;
    check_vector("q", q, n)?;
    check_vector("v", v, n)?;
    rnea_impl(model, data, q, Some(v), None);
    data.nle.copy_from(&data.tau);
    Ok(&data.nle)
}

/// Generalized gravity g(q) into `data.g`.
pub fn gravity_torque<'d>(model: &Model, data: &'d mut Data, q: &[f64]) -> Result<&'d DVector<f64>> {
    check_data(model, data)?;
    check_vector("q", q, model.nv())?;
    rnea_impl(model, data, q, None, None);
    data.g.copy_from(&data.tau);
    Ok(&data.g)
}

/// Composite rigid-body algorithm: the full symmetric M(q) into `data.m`.
///
/// Like Pinocchio's CRBA in its local convention it needs the joints' placements in their parents
/// only: it writes `data.li_m_i` but not the world placements `data.o_m_i` (call
/// [`crate::forward_kinematics`] for frame placements at this q).
pub fn crba<'d>(model: &Model, data: &'d mut Data, q: &[f64]) -> Result<&'d DMatrix<f64>> {
    check_data(model, data)?;
    check_vector("q", q, model.nv())?;
    for &i in model.topological_order() {
        data.li_m_i[i] = joint_placement(&model.joints()[i], q[i]);
    }
    for i in 0..model.nv() {
        data.ycrb[i] = *model.body_inertia(i);
    }
    for &i in model.topological_order().iter().rev() {
        if let Some(p) = model.joints()[i].parent {
            let y = data.li_m_i[i].act_inertia(&data.ycrb[i]);
            data.ycrb[p] += y;
        }
    }
    for i in 0..model.nv() {
        let ji = &model.joints()[i];
        // Force needed to accelerate subtree i by S_i, carried up the ancestors.
        let mut f = data.ycrb[i].apply(&ji.subspace);
        data.m[(i, i)] = ji.subspace.dot(&f) + ji.armature;
        let mut k = i;
        while let Some(p) = model.joints()[k].parent {
            f = data.li_m_i[k].act_force(&f);
            let mpi = model.joints()[p].subspace.dot(&f);
            data.m[(p, i)] = mpi;
            data.m[(i, p)] = mpi;
            k = p;
        }
    }
    // Entries between joints on different branches are never written: they stay zero.
    Ok(&data.m)
}

/// Coriolis matrix C(q, q̇) into `data.c`, with C q̇ + g = h and Ṁ − 2C skew-symmetric.
///
/// World-frame factorization C = Σᵢ Jᵢᵀ(Iᵢ J̇ᵢ + Bᵢ Jᵢ) with Bᵢ = ½[(vᵢ×*)Iᵢ − Iᵢ(vᵢ×) + (Iᵢvᵢ)×̄*]
/// (Echeandia & Wensing, 2021); Bᵢ's last term makes C the one given by Christoffel symbols.
pub fn coriolis_matrix<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<&'d DMatrix<f64>> {
    let n = model.nv();
    check_data(model, data)?;
    check_vector("q", q, n)?;
    check_vector("v", v, n)?;
    fk_unchecked(model, data, q);
    // World twists of each body, world motion axes S and their rates Ṡ = v × S.
    for &i in model.topological_order() {
        let j = &model.joints()[i];
        let o = data.o_m_i[i];
        let s = o.act_motion(&j.subspace);
        let vp = j.parent.map_or(Motion::zero(), |p| data.o_v[p]);
        let vi = vp.add_scaled(&s, v[i]);
        data.o_v[i] = vi;
        data.o_s[i] = s.to_vector();
        data.o_sdot[i] = vi.cross_motion(&s).to_vector();
        let inertia = o.act_inertia(model.body_inertia(i));
        let im = inertia.to_matrix();
        let iv = inertia.apply(&vi);
        data.o_inertia[i] = im;
        data.o_b[i] = (vi.cross_force_matrix() * im - im * vi.cross_matrix() + iv.cross_bar_matrix()) * 0.5;
    }
    // Subtree sums.
    for &i in model.topological_order().iter().rev() {
        if let Some(p) = model.joints()[i].parent {
            let (ci, bi) = (data.o_inertia[i], data.o_b[i]);
            data.o_inertia[p] += ci;
            data.o_b[p] += bi;
        }
    }
    data.c.fill(0.0);
    for jb in 0..n {
        // Pairs (jb, k) with k an ancestor of jb (or jb itself): the deeper body is jb.
        let ic = &data.o_inertia[jb];
        let bc = &data.o_b[jb];
        let sj = data.o_s[jb];
        let col_j: Vector6<f64> = ic * data.o_sdot[jb] + bc * sj;
        let mut k = Some(jb);
        while let Some(kb) = k {
            let sk = data.o_s[kb];
            let col_k: Vector6<f64> = ic * data.o_sdot[kb] + bc * sk;
            data.c[(jb, kb)] = sj.dot(&col_k);
            if kb != jb {
                data.c[(kb, jb)] = sk.dot(&col_j);
            }
            k = model.joints()[kb].parent;
        }
    }
    Ok(&data.c)
}

/// Articulated-body algorithm: q̈ = M(q)⁻¹(τ − h(q, q̇)) into `data.ddq`.
///
/// Fails with [`ModelError::SingularInertia`] where an articulated inertia vanishes. Like
/// Pinocchio's ABA in its local convention it writes `data.li_m_i` but not the world placements
/// `data.o_m_i` (call [`crate::forward_kinematics`] for frame placements at this q).
pub fn aba<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
) -> Result<&'d DVector<f64>> {
    let n = model.nv();
    check_data(model, data)?;
    check_vector("q", q, n)?;
    check_vector("v", v, n)?;
    check_vector("tau", tau, n)?;
    let g = model.gravity();
    for &i in model.topological_order() {
        let j = &model.joints()[i];
        let x = joint_placement(j, q[i]);
        data.li_m_i[i] = x;
        let vp = j.parent.map_or(Motion::zero(), |p| data.v[p]);
        let vj = Motion { linear: j.subspace.linear * v[i], angular: j.subspace.angular * v[i] };
        let vi = x.inverse_act_motion(&vp).add_scaled(&vj, 1.0);
        data.v[i] = vi;
        data.cc[i] = vi.cross_motion(&vj);
        let inertia = model.body_inertia(i);
        data.ia[i] = *model.body_inertia_matrix(i);
        data.pa[i] = vi.cross_force(&inertia.apply(&vi)).to_vector();
    }
    for &i in model.topological_order().iter().rev() {
        let j = &model.joints()[i];
        let s = j.subspace.to_vector();
        let u = data.ia[i] * s;
        let d = s.dot(&u) + j.armature;
        if d.is_nan() || d <= 0.0 {
            return Err(ModelError::SingularInertia { joint: j.name.clone(), pivot: d });
        }
        let uu = tau[i] - s.dot(&data.pa[i]);
        data.u[i] = u;
        data.d[i] = d;
        data.uu[i] = uu;
        if let Some(p) = j.parent {
            // IAᵃ = IA − u uᵀ/d (one division a row, not one an entry).
            let ud = u / d;
            let ia: Matrix6<f64> = data.ia[i] - u * ud.transpose();
            let c = data.cc[i].to_vector();
            let pa = data.pa[i] + ia * c + u * (uu / d);
            let x = &data.li_m_i[i];
            x.add_act_symmetric6(&ia, &mut data.ia[p]);
            let fp = x.act_force(&force_from(&pa));
            data.pa[p] += fp.to_vector();
        }
    }
    let a_base = Motion { linear: -g, angular: Default::default() };
    for &i in model.topological_order() {
        let j = &model.joints()[i];
        let ap = match j.parent {
            Some(p) => data.a[p],
            None => a_base,
        };
        let a1 = data.li_m_i[i].inverse_act_motion(&ap).add_scaled(&data.cc[i], 1.0);
        let qdd = (data.uu[i] - data.u[i].dot(&a1.to_vector())) / data.d[i];
        data.ddq[i] = qdd;
        data.a[i] = a1.add_scaled(&j.subspace, qdd);
    }
    Ok(&data.ddq)
}

#[inline]
fn force_from(v: &Vector6<f64>) -> Force {
    Force {
        linear: nalgebra::Vector3::new(v[0], v[1], v[2]),
        angular: nalgebra::Vector3::new(v[3], v[4], v[5]),
    }
}

/// Kinetic energy ½ q̇ᵀ M(q) q̇ (bodies plus rotors). Leaves body twists in `data.v`.
pub fn kinetic_energy(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> Result<f64> {
    let n = model.nv();
    check_data(model, data)?;
    check_vector("q", q, n)?;
    check_vector("v", v, n)?;
    let mut e = 0.0;
    for &i in model.topological_order() {
        let j = &model.joints()[i];
        let x = joint_placement(j, q[i]);
        let vp = j.parent.map_or(Motion::zero(), |p| data.v[p]);
        let vi = x.inverse_act_motion(&vp).add_scaled(&j.subspace, v[i]);
        data.v[i] = vi;
        e += model.body_inertia(i).kinetic_energy(&vi) + 0.5 * j.armature * v[i] * v[i];
    }
    Ok(e)
}

/// Potential energy of gravity −Σ mᵢ gᵀ cᵢ (zero at the world origin). Leaves placements in
/// `data.o_m_i`.
pub fn potential_energy(model: &Model, data: &mut Data, q: &[f64]) -> Result<f64> {
    crate::kinematics::forward_kinematics(model, data, q)?;
    let g = model.gravity();
    let mut e = 0.0;
    for i in 0..model.nv() {
        let inertia = model.body_inertia(i);
        let o: &Placement = &data.o_m_i[i];
        // World first moment m·c_world = R h + m p.
        let h = o.rotation * inertia.first_moment + o.translation * inertia.mass;
        e -= g.dot(&h);
    }
    Ok(e)
}
