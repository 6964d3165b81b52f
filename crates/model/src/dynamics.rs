//! Rigid-body dynamics M(q)q̈ + C(q, q̇)q̇ + g(q) = τ (with rotor inertia on M's diagonal).
//!
//! Featherstone's algorithms (Rigid Body Dynamics Algorithms, 2008) in body frames: RNEA for
//! inverse dynamics, CRBA for M(q), ABA for forward dynamics. The Coriolis matrix is the
//! Christoffel-consistent factorization, so Ṁ − 2C is skew-symmetric.

use crate::data::Data;
use crate::error::{check_data, check_vector, ModelError, Result};
use crate::kinematics::{fk_unchecked, joint_placement};
use crate::model::{Joint, Model};
use crate::spatial::{Force, Inertia, Motion, Placement, Vec3};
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
        let mut f = inertia_times_subspace(&data.ycrb[i], ji);
        data.m[(i, i)] = subspace_dot(ji, &f) + ji.armature;
        let mut k = i;
        while let Some(p) = model.joints()[k].parent {
            let jp = &model.joints()[p];
            let mpi = if jp.parent.is_some() {
                f = data.li_m_i[k].act_force(&f);
                subspace_dot(jp, &f)
            } else {
                // The root's entry is the last: it needs Sᵀ(X·f) only.
                subspace_dot_of_act_force(&data.li_m_i[k], jp, &f)
            };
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
        let (vi, c) = add_joint_velocity(j, x.inverse_act_motion(&vp), v[i]);
        data.v[i] = vi;
        data.cc[i] = c;
        let inertia = model.body_inertia(i);
        data.ia_written[i] = false;
        data.pa[i] = vi.cross_force(&inertia.apply(&vi)).to_vector();
    }
    // Each articulated inertia IA starts as the body's rigid one: a leaf's is read from the
    // model, a parent's written by its first child as rigid + contribution (the sum that adding
    // into a copy gives), with no copy of 6×6 per body.
    for &i in model.topological_order().iter().rev() {
        let j = &model.joints()[i];
        let ia_i = if data.ia_written[i] { &data.ia[i] } else { model.body_inertia_matrix(i) };
        let (u, d, uu) = articulated_projections(j, ia_i, &data.pa[i], tau[i]);
        if d.is_nan() || d <= 0.0 {
            return Err(ModelError::SingularInertia { joint: j.name.clone(), pivot: d });
        }
        data.u[i] = u;
        data.d[i] = d;
        data.uu[i] = uu;
        if let Some(p) = j.parent {
            // IAᵃ = IA − u uᵀ/d (one division a row, not one an entry).
            let ud = u / d;
            let ia: Matrix6<f64> = ia_i - u * ud.transpose();
            let c = data.cc[i].to_vector();
            let pa = data.pa[i] + ia * c + u * (uu / d);
            let x = &data.li_m_i[i];
            if data.ia_written[p] {
                x.add_act_symmetric6(&ia, &mut data.ia[p]);
            } else {
                x.act_symmetric6_onto(&ia, model.body_inertia_matrix(p), &mut data.ia[p]);
                data.ia_written[p] = true;
            }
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
        data.a[i] = add_subspace(j, a1, qdd);
    }
    Ok(&data.ddq)
}

// The coordinate-axis fast paths: for a revolute joint about ±e_k, S = ±(0, e_k) and every
// product with S has one nonzero term, the others being exact zeros; each helper computes that
// term as the general product does, so both paths give the same numbers.

/// Sᵀf.
#[inline]
fn subspace_dot(j: &Joint, f: &Force) -> f64 {
    match j.unit_axis {
        Some((axis, sign)) => sign * f.angular[axis.index()],
        None => j.subspace.dot(f),
    }
}

/// Sᵀ(X·f): about ±e_k the angular component k of `act_force` alone, (R n)_k + (t × R l)_k,
/// with its products and sums in `act_force`'s order.
#[inline]
fn subspace_dot_of_act_force(x: &Placement, j: &Joint, f: &Force) -> f64 {
    let Some((axis, sign)) = j.unit_axis else { return subspace_dot(j, &x.act_force(f)) };
    let (k, a, b) = axis.cyclic();
    let r = &x.rotation;
    let row = |i: usize, v: &Vec3| r[(i, 0)] * v.x + r[(i, 1)] * v.y + r[(i, 2)] * v.z;
    let (la, lb) = (row(a, &f.linear), row(b, &f.linear));
    let t = &x.translation;
    sign * (row(k, &f.angular) + (t[a] * lb - t[b] * la))
}

/// m + S·x.
#[inline]
fn add_subspace(j: &Joint, mut m: Motion, x: f64) -> Motion {
    match j.unit_axis {
        Some((axis, sign)) => {
            m.angular[axis.index()] += sign * x;
            m
        }
        None => m.add_scaled(&j.subspace, x),
    }
}

/// Y·S of a rigid-body inertia Y = (m, h, I): about ±e_k, (−h × ±e_k, ±I e_k).
#[inline]
fn inertia_times_subspace(y: &Inertia, j: &Joint) -> Force {
    let Some((axis, sign)) = j.unit_axis else { return y.apply(&j.subspace) };
    let (k, a, b) = axis.cyclic();
    let h = &y.first_moment;
    let mut linear = Vec3::zeros();
    linear[a] = -(h[b] * sign);
    linear[b] = h[a] * sign;
    Force { linear, angular: y.rotational.column(k) * sign }
}

/// The twist vᵢ = v + S q̇ from the parent's twist v carried into the body, and the velocity
/// product vᵢ × S q̇.
#[inline]
fn add_joint_velocity(j: &Joint, v: Motion, qd: f64) -> (Motion, Motion) {
    let Some((axis, sign)) = j.unit_axis else {
        let vj = Motion { linear: j.subspace.linear * qd, angular: j.subspace.angular * qd };
        let vi = v.add_scaled(&vj, 1.0);
        return (vi, vi.cross_motion(&vj));
    };
    let (k, a, b) = axis.cyclic();
    let w = sign * qd;
    let mut vi = v;
    vi.angular[k] += w;
    // x × w e_k has components x_b w and −x_a w along e_a and e_b.
    let cross = |x: &Vec3| {
        let mut out = Vec3::zeros();
        out[a] = x[b] * w;
        out[b] = -(x[a] * w);
        out
    };
    (vi, Motion { linear: cross(&vi.linear), angular: cross(&vi.angular) })
}

/// ABA's U = IA·S, D = SᵀU + armature and u = τ − Sᵀp of one joint: about ±e_k, U is a signed
/// column of IA, D and u one entry each.
#[inline]
fn articulated_projections(
    j: &Joint,
    ia: &Matrix6<f64>,
    pa: &Vector6<f64>,
    tau: f64,
) -> (Vector6<f64>, f64, f64) {
    let Some((axis, sign)) = j.unit_axis else {
        let s = j.subspace.to_vector();
        let u = ia * s;
        return (u, s.dot(&u) + j.armature, tau - s.dot(pa));
    };
    let k = axis.index();
    let u = ia.column(3 + k) * sign;
    (u, sign * u[3 + k] + j.armature, tau - sign * pa[3 + k])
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn models() -> Vec<(String, Model)> {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
        let mut out: Vec<(String, Model)> =
            crate::robots::BUILTIN.iter().map(|n| (n.to_string(), crate::robots::load(n).unwrap())).collect();
        for path in ["robots/panda.urdf", "robots/ur5.urdf", "crates/model/tests/data/tree.urdf"] {
            out.push((path.to_string(), Model::from_urdf_file(format!("{root}/{path}")).unwrap()));
        }
        out
    }

    fn bits(x: &[f64]) -> Vec<u64> {
        x.iter().map(|v| v.to_bits()).collect()
    }

    /// The coordinate-axis fast paths change no bit of any result.
    #[test]
    fn unit_axis_paths_are_bit_identical_to_the_general_ones() {
        for (name, fast) in models() {
            let general = fast.without_unit_axes();
            assert!(fast.joints().iter().any(|j| j.unit_axis.is_some()), "{name}");
            let n = fast.nv();
            let (mut df, mut dg) = (Data::new(&fast), Data::new(&general));
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            for _ in 0..500 {
                let q: Vec<f64> = (0..n).map(|_| rng.gen_range(-3.0..3.0)).collect();
                let v: Vec<f64> = (0..n).map(|_| rng.gen_range(-2.0..2.0)).collect();
                let a: Vec<f64> = (0..n).map(|_| rng.gen_range(-10.0..10.0)).collect();
                let tf = rnea(&fast, &mut df, &q, &v, &a).unwrap().clone();
                let tg = rnea(&general, &mut dg, &q, &v, &a).unwrap();
                assert_eq!(bits(tf.as_slice()), bits(tg.as_slice()), "{name}: rnea");
                // The placements' structural zeros may differ in sign (0·s against −0·s), nothing else.
                for (pf, pg) in df.li_m_i.iter().zip(&dg.li_m_i) {
                    assert_eq!(pf.rotation, pg.rotation, "{name}: placement");
                }
                let mf = crba(&fast, &mut df, &q).unwrap().clone();
                let mg = crba(&general, &mut dg, &q).unwrap();
                assert_eq!(bits(mf.as_slice()), bits(mg.as_slice()), "{name}: crba");
                let ddf = aba(&fast, &mut df, &q, &v, &a).unwrap().clone();
                let ddg = aba(&general, &mut dg, &q, &v, &a).unwrap();
                assert_eq!(bits(ddf.as_slice()), bits(ddg.as_slice()), "{name}: aba");
            }
        }
    }
}
