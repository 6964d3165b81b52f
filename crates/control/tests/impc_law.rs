//! IMPC's unconstrained receding-horizon law and the LQR beside it, against NumPy/SciPy
//! (tests/fixtures/impc_law.json, written by tools/gen_impc_law_fixtures.py) and against a dense
//! least-squares solution built here from the prediction of (3.2).

#![allow(clippy::needless_range_loop)] // indices mirror the fixture's arrays

use nalgebra::{DMatrix, DVector, Matrix4, Vector4};
use serde_json::Value as Json;
use tdectl_control::impc::{lqr_law, unconstrained_law, FeedbackLaw};

fn fixture() -> Json {
    serde_json::from_str(include_str!("fixtures/impc_law.json")).expect("fixture is JSON")
}

fn num(v: &Json) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn nums(v: &Json) -> Vec<f64> {
    v.as_array().unwrap_or_else(|| panic!("not an array: {v}")).iter().map(num).collect()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

/// K, the poles (as a set: conjugates share a modulus) and the time constants of `law` against
/// the fixture's.
fn check_feedback(name: &str, law: &FeedbackLaw, want: &Json, tol: f64) {
    let k = nums(&want["k"]);
    for c in 0..4 {
        assert!(close(law.state_gain[c], k[c], tol), "{name}: K[{c}] = {} vs {}", law.state_gain[c], k[c]);
    }
    for p in want["poles"].as_array().unwrap() {
        let (re, im) = (num(&p[0]), num(&p[1]));
        let d = law
            .poles
            .iter()
            .map(|z| ((z.re - re).powi(2) + (z.im - im).powi(2)).sqrt())
            .fold(f64::MAX, f64::min);
        assert!(d <= 1e-8, "{name}: pole {re}{im:+}i not among {:?}", law.poles);
    }
    let tc = nums(&want["time_constants"]);
    let got = law.time_constants();
    for i in 0..4 {
        // The pole at 0 (τ = 0) comes out of the Schur form as |z| ~ 1e-11, τ ≈ T_s/25.
        let tol = if tc[i] == 0.0 { 0.1 * law.sample_time } else { 1e-6 * tc[i] };
        assert!((got[i] - tc[i]).abs() <= tol, "{name}: τ[{i}] = {} vs {}", got[i], tc[i]);
    }
    assert_eq!(law.slowest_time_constant(), got[0]);
}

#[test]
fn the_unconstrained_law_and_the_lqr_are_scipys() {
    let f = fixture();
    let cases = f["cases"].as_array().unwrap();
    assert!(cases.len() >= 9);
    for c in cases {
        let name = c["name"].as_str().unwrap();
        let (g, dt, n, r) = (
            num(&c["g_bar"]),
            num(&c["sample_time"]),
            c["horizon"].as_u64().unwrap() as usize,
            num(&c["input_weight"]),
        );
        let w = nums(&c["state_weight"]);
        let qw = [w[0], w[1], w[2], w[3]];
        let law = unconstrained_law(g, dt, n, qw, r).unwrap();
        check_feedback(name, &law.feedback, &c["law"], 1e-8);
        let (k_rho, k_d) = (nums(&c["law"]["k_rho"]), nums(&c["law"]["k_d"]));
        assert_eq!((law.reference_gain.len(), law.increment_gain.len()), (2 * n, n));
        for i in 0..2 * n {
            assert!(
                close(law.reference_gain[i], k_rho[i], 1e-8),
                "{name}: k_ρ[{i}] {} vs {}",
                law.reference_gain[i],
                k_rho[i]
            );
        }
        for i in 0..n {
            assert!(
                close(law.increment_gain[i], k_d[i], 1e-8),
                "{name}: k_d[{i}] {} vs {}",
                law.increment_gain[i],
                k_d[i]
            );
        }
        assert!((law.previous_input_gain - 1.0).abs() < 1e-10, "{name}: c = {}", law.previous_input_gain);
        check_feedback(name, &lqr_law(g, dt, qw, r).unwrap(), &c["lqr"], 1e-7);
    }
}

/// The dissertation's numbers for joint 1 as the documentation states them (Sec. 3.4.1, N = 15).
#[test]
fn at_n15_the_position_gain_is_a_twenty_seventh_of_the_lqrs() {
    let (qw, r) = ([500.0, 10.0, 50.0, 1.0], 5.0);
    let law = unconstrained_law(14.0, 1e-3, 15, qw, r).unwrap();
    let lqr = lqr_law(14.0, 1e-3, qw, r).unwrap();
    assert!((law.feedback.position_gain() - 0.3541).abs() < 1e-4, "{}", law.feedback.position_gain());
    assert!((lqr.position_gain() - 9.438).abs() < 1e-3, "{}", lqr.position_gain());
    assert!((law.feedback.slowest_time_constant() - 3.811).abs() < 1e-3);
    assert!((lqr.slowest_time_constant() - 0.1414).abs() < 1e-4);
    // Longer horizons approach the LQR.
    let k = |n| unconstrained_law(14.0, 1e-3, n, qw, r).unwrap().feedback.position_gain();
    assert!(k(8) < k(12) && k(12) < k(15) && k(15) < k(60) && k(60) < k(200) && k(200) < lqr.position_gain());
}

/// The law from a dense least-squares problem over the increments Δu(0 … N−1), the predicted
/// states simulated with (3.2) (not the condensed maps the controller uses).
#[test]
fn the_unconstrained_law_is_the_dense_least_squares_first_move() {
    let (g, dt, n, qw, r) = (32.0, 1e-3, 10usize, [500.0, 10.0, 50.0, 1.0], 5.0);
    let law = unconstrained_law(g, dt, n, qw, r).unwrap();
    // One step of (3.2) on X = (q, q̇, q(k−1), q̇(k−1)).
    let step = |x: Vector4<f64>, du: f64| {
        Vector4::new(x[0] + dt * x[1], 2.0 * x[1] - x[3] + g * dt * du, x[0], x[1])
    };
    // Stacked residuals √Q(Xᵢ − X_ref,i), i = 1 … N−1, and √r(Δuᵢ − Δû_ref,i), i = 0 … N−1, for
    // given X, ρ, Δû_ref, as an affine function of Δu: residual = M·Δu − b.
    let rows = 4 * (n - 1) + n;
    let residual = |x0: Vector4<f64>, rho: &[f64], d: &[f64], du: &DVector<f64>| {
        let mut out = DVector::zeros(rows);
        let mut x = x0;
        for i in 0..n {
            if i >= 1 {
                let xr = Vector4::new(rho[i], rho[n + i], rho[i - 1], rho[n + i - 1]);
                for c in 0..4 {
                    out[4 * (i - 1) + c] = qw[c].sqrt() * (x[c] - xr[c]);
                }
            }
            out[4 * (n - 1) + i] = r.sqrt() * (du[i] - d[i]);
            x = step(x, du[i]);
        }
        out
    };
    let x0 = Vector4::new(0.03, -0.4, 0.0305, -0.39);
    let rho: Vec<f64> =
        (0..2 * n).map(|i| if i < n { 0.01 * i as f64 } else { 0.2 + 0.01 * (i - n) as f64 }).collect();
    let d: Vec<f64> = (0..n).map(|i| 1e-4 * (i as f64 - 3.0)).collect();
    let zero = DVector::zeros(n);
    let b = -residual(x0, &rho, &d, &zero);
    let m = DMatrix::from_fn(rows, n, |row, col| {
        let mut e = DVector::zeros(n);
        e[col] = 1.0;
        residual(x0, &rho, &d, &e)[row] + b[row]
    });
    let du = m.svd(true, true).solve(&b, 1e-14).unwrap();
    let want = du[0];
    let got = law.increment(&x0, &rho, &d);
    assert!((got - want).abs() < 1e-9 * want.abs().max(1.0), "{got} vs {want}");
    // And the closed loop of K on the nominal model has the poles reported.
    let a = Matrix4::new(1.0, dt, 0.0, 0.0, 0.0, 2.0, 0.0, -1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
    let bm = Vector4::new(0.0, g * dt, 0.0, 0.0);
    let cl = a - bm * law.feedback.state_gain.transpose();
    for z in law.feedback.poles {
        let det = (cl.map(nalgebra::Complex::from)
            - Matrix4::identity().map(|v: f64| nalgebra::Complex::from(v)) * z)
            .determinant();
        assert!(det.norm() < 1e-9, "det(A − BK − zI) = {det} at {z}");
    }
}

#[test]
fn bad_law_parameters_are_named() {
    let qw = [500.0, 10.0, 50.0, 1.0];
    let err = |e: tdectl_control::ControlError| e.to_string();
    assert!(err(unconstrained_law(0.0, 1e-3, 15, qw, 5.0).unwrap_err()).contains("g_bar"));
    assert!(err(unconstrained_law(14.0, 1e-3, 1, qw, 5.0).unwrap_err()).contains("horizon = 1"));
    assert!(err(unconstrained_law(14.0, 1e-3, 15, [500.0, 0.0, 50.0, 1.0], 5.0).unwrap_err())
        .contains("state_weight"));
    assert!(err(lqr_law(14.0, f64::NAN, qw, 5.0).unwrap_err()).contains("sample_time"));
    assert!(err(lqr_law(14.0, 1e-3, qw, -1.0).unwrap_err()).contains("input_weight"));
}

#[test]
fn with_the_terminal_cost_the_receding_horizon_law_is_the_lqrs() {
    // P of the DARE on the last state of the sum makes the finite horizon's first input the
    // infinite horizon's: the gains agree, whatever N.
    let (qw, r) = ([500.0, 10.0, 50.0, 1.0], 5.0);
    for (g, n) in [(14.0, 15), (32.0, 15), (80.0, 5), (14.0, 2)] {
        let lqr = tdectl_control::impc::lqr_law(g, 1e-3, qw, r).unwrap();
        let law = tdectl_control::impc::unconstrained_law_with(g, 1e-3, n, qw, r, true).unwrap();
        let literal = unconstrained_law(g, 1e-3, n, qw, r).unwrap();
        for c in 0..4 {
            let (a, b) = (law.feedback.state_gain[c], lqr.state_gain[c]);
            assert!((a - b).abs() <= 1e-8 * b.abs().max(1.0), "ḡ {g}, N {n}, gain {c}: {a} vs LQR {b}");
        }
        assert!(literal.feedback.position_gain() < 0.2 * lqr.position_gain() || n == 2);
    }
}
