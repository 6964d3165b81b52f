//! Per-body inertial regressor: the joint torque that each body's inertia alone contributes to
//! M(q)q̈_r + C(q, q̇)q̇_r + g(q), for the Slotine–Li style adaptive controllers (ABS).
//!
//! The dynamics are linear in the body inertias: M = Σ_b M_b, C = Σ_b C_b, g = Σ_b g_b, where
//! M_b, C_b, g_b are what CRBA, the Christoffel-consistent Coriolis matrix and RNEA give for a
//! model in which only body b has an inertia (and no rotor inertia). With J_b the world-frame
//! Jacobian of body b (columns S_k, the world motion axes of b's ancestor joints k, b included)
//! and the world-frame factorization of [`crate::coriolis_matrix`]
//! (C_b = J_bᵀ(I_b J̇_b + B_b J_b), Echeandia & Wensing 2021):
//!
//! M_b q̈_r + C_b q̇_r + g_b = J_bᵀ f_b,
//! f_b = I_b α_b + ½[v_b ×* (I_b u_b) − I_b (v_b × u_b) + u_b ×* (I_b v_b)],
//!
//! with, in world coordinates, v_b = J_b q̇ the body twist, u_b = J_b q̇_r the "reference twist"
//! and α_b = J_b q̈_r + J̇_b q̇_r − a_g (J̇_b's columns are Ṡ_k = v_k × S_k; −a_g = (−g, 0) is the
//! base acceleration that brings gravity in, as in RNEA). v_b, u_b and α_b follow from the
//! parent's by one term each, so a forward pass costs O(n) and the projections S_kᵀ f_b on the
//! ancestors O(n·depth). With q̇_r = q̇ and q̈_r = q̈, f_b is RNEA's body force and the columns add
//! up to the inverse dynamics without rotor inertia.

use crate::data::Data;
use crate::error::{check_data, check_vector, ModelError, Result};
use crate::kinematics::fk_unchecked;
use crate::model::Model;
use crate::spatial::Motion;
use nalgebra::DMatrix;

/// Per-body regressor into `out` (n × n): column b is M_b(q)q̈_r + C_b(q, q̇)q̇_r + g_b(q), the
/// torque of body b's inertia alone ([`Model::body_inertia`], so payloads attached to b count as
/// part of b; rotor inertia is not included). Entry (k, b) is zero unless joint k is an ancestor
/// of body b or b itself.
///
/// `q`, `v` (= q̇), `v_r` (= q̇_r) and `a_r` (= q̈_r) have one entry per joint. Allocates nothing;
/// overwrites the body placements in `data` and the Coriolis/ABA workspace.
pub fn body_regressor(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    v_r: &[f64],
    a_r: &[f64],
    out: &mut DMatrix<f64>,
) -> Result<()> {
    let n = model.nv();
    check_data(model, data)?;
    check_vector("q", q, n)?;
    check_vector("v", v, n)?;
    check_vector("v_r", v_r, n)?;
    check_vector("a_r", a_r, n)?;
    if out.nrows() != n {
        return Err(ModelError::Dimension { field: "out (rows)", expected: n, found: out.nrows() });
    }
    if out.ncols() != n {
        return Err(ModelError::Dimension { field: "out (columns)", expected: n, found: out.ncols() });
    }
    fk_unchecked(model, data, q);
    out.fill(0.0);
    let a_base = Motion { linear: -model.gravity(), angular: Default::default() };
    // Workspace (world frame): o_v = v_b, cc = u_b, o_sdot = α_b, o_s = S_b.
    for &b in model.topological_order() {
        let j = &model.joints()[b];
        let o = data.o_m_i[b];
        let s = o.act_motion(&j.subspace);
        let (vp, up, ap) = match j.parent {
            Some(p) => (data.o_v[p], data.cc[p], Motion::from_vector(&data.o_sdot[p])),
            None => (Motion::zero(), Motion::zero(), a_base),
        };
        let vb = vp.add_scaled(&s, v[b]);
        let ub = up.add_scaled(&s, v_r[b]);
        let ab = ap.add_scaled(&s, a_r[b]).add_scaled(&vb.cross_motion(&s), v_r[b]);
        data.o_v[b] = vb;
        data.cc[b] = ub;
        data.o_sdot[b] = ab.to_vector();
        data.o_s[b] = s.to_vector();

        let inertia = o.act_inertia(model.body_inertia(b));
        let i_u = inertia.apply(&ub);
        let i_v = inertia.apply(&vb);
        let f = inertia.apply(&ab).to_vector()
            + (vb.cross_force(&i_u).to_vector() - inertia.apply(&vb.cross_motion(&ub)).to_vector()
                + ub.cross_force(&i_v).to_vector())
                * 0.5;
        let mut k = Some(b);
        while let Some(kb) = k {
            out[(kb, b)] = data.o_s[kb].dot(&f);
            k = model.joints()[kb].parent;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::{Inertia, Vec3};
    use crate::{coriolis_matrix, crba, gravity_torque, robots, Payload};
    use nalgebra::DVector;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn models() -> Vec<(&'static str, Model)> {
        let tree = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/tree.urdf");
        let mut vertical = robots::load("planar3_vertical").unwrap();
        // Gravity off every axis, so that g(q) exercises all three directions.
        vertical.set_gravity(Vec3::new(1.0, -2.0, -9.81)).unwrap();
        vec![
            ("planar3", robots::load("planar3").unwrap()),
            ("planar3_vertical (tilted gravity)", vertical),
            ("iiwa14", robots::load("iiwa14").unwrap()),
            ("tree", Model::from_urdf_file(tree).unwrap()),
        ]
    }

    /// q within the limits (±3 where unlimited), q̇, q̇_r in ±2, q̈_r in ±5.
    fn random_state(model: &Model, rng: &mut ChaCha8Rng) -> [Vec<f64>; 4] {
        let mut s: [Vec<f64>; 4] = Default::default();
        for j in model.joints() {
            s[0].push(rng.gen_range(j.limits.lower.max(-3.0)..=j.limits.upper.min(3.0)));
            s[1].push(rng.gen_range(-2.0..=2.0));
            s[2].push(rng.gen_range(-2.0..=2.0));
            s[3].push(rng.gen_range(-5.0..=5.0));
        }
        s
    }

    /// M q̈_r + C q̇_r + g of `model` with every rotor inertia removed.
    fn dynamics_without_rotors(model: &Model, s: &[Vec<f64>; 4]) -> DVector<f64> {
        let mut m = model.clone();
        for i in 0..m.nv() {
            m.set_armature(i, 0.0).unwrap();
        }
        let mut data = Data::new(&m);
        let (v_r, a_r) = (DVector::from_column_slice(&s[2]), DVector::from_column_slice(&s[3]));
        let mass = crba(&m, &mut data, &s[0]).unwrap().clone();
        let c = coriolis_matrix(&m, &mut data, &s[0], &s[1]).unwrap().clone();
        let g = gravity_torque(&m, &mut data, &s[0]).unwrap().clone();
        mass * a_r + c * v_r + g
    }

    fn regressor(model: &Model, s: &[Vec<f64>; 4]) -> DMatrix<f64> {
        let mut data = Data::new(model);
        let mut y = DMatrix::from_element(model.nv(), model.nv(), f64::NAN);
        body_regressor(model, &mut data, &s[0], &s[1], &s[2], &s[3], &mut y).unwrap();
        y
    }

    #[test]
    fn each_column_is_the_dynamics_of_that_body_alone() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for (name, model) in models() {
            let n = model.nv();
            for _ in 0..10 {
                let s = random_state(&model, &mut rng);
                let y = regressor(&model, &s);
                for b in 0..n {
                    let mut alone = model.clone();
                    for i in (0..n).filter(|&i| i != b) {
                        alone.set_body_inertia(i, Inertia::zero()).unwrap();
                    }
                    let want = dynamics_without_rotors(&alone, &s);
                    let err = (y.column(b) - &want).abs().max();
                    assert!(err <= 1e-10, "{name}: body {b}: {err:e}\n{}\n{want}", y.column(b));
                }
            }
        }
    }

    #[test]
    fn columns_add_up_to_the_dynamics_without_rotor_inertia() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        for (name, mut model) in models() {
            for round in 0..20 {
                if round == 10 {
                    // A payload counts as part of the body it is attached to.
                    let frame = model.frames().iter().rev().find(|f| f.body.is_some()).unwrap();
                    let id = model.frame_id(&frame.name.clone()).unwrap();
                    let p =
                        Payload::new(0.7, Vec3::new(0.02, -0.01, 0.05), nalgebra::Matrix3::identity() * 1e-3)
                            .unwrap();
                    model.attach_payload(id, p).unwrap();
                }
                let s = random_state(&model, &mut rng);
                let sum: DVector<f64> = regressor(&model, &s).column_sum();
                let want = dynamics_without_rotors(&model, &s);
                let err = (&sum - &want).abs().max();
                assert!(err <= 1e-10 * (1.0 + want.abs().max()), "{name}: {err:e}");
            }
        }
    }

    #[test]
    fn with_the_actual_motion_it_is_rnea() {
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        for (name, model) in models() {
            let mut s = random_state(&model, &mut rng);
            s[2] = s[1].clone();
            let sum: DVector<f64> = regressor(&model, &s).column_sum();
            let mut data = Data::new(&model);
            let tau = crate::rnea(&model, &mut data, &s[0], &s[1], &s[3]).unwrap();
            let rotor: DVector<f64> = DVector::from_iterator(
                model.nv(),
                model.joints().iter().zip(&s[3]).map(|(j, a)| j.armature * a),
            );
            let err = (sum + rotor - tau).abs().max();
            assert!(err <= 1e-10 * (1.0 + tau.abs().max()), "{name}: {err:e}");
        }
    }

    #[test]
    fn bad_input_is_named() {
        let model = robots::load("planar3").unwrap();
        let mut data = Data::new(&model);
        let z = [0.0; 3];
        let mut out = DMatrix::zeros(3, 3);
        let e = body_regressor(&model, &mut data, &z, &z, &[0.0, f64::NAN, 0.0], &z, &mut out).unwrap_err();
        assert!(e.to_string().contains("v_r[1]"), "{e}");
        let e = body_regressor(&model, &mut data, &z, &z, &z, &[0.0; 2], &mut out).unwrap_err();
        assert!(e.to_string().contains("a_r"), "{e}");
        let mut wrong = DMatrix::zeros(3, 4);
        let e = body_regressor(&model, &mut data, &z, &z, &z, &z, &mut wrong).unwrap_err();
        assert!(e.to_string().contains("out (columns)"), "{e}");
        let mut other = Data::new(&robots::load("iiwa14").unwrap());
        assert!(body_regressor(&model, &mut other, &z, &z, &z, &z, &mut out).is_err());
    }
}
