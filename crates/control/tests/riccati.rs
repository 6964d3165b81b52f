//! The Riccati solvers against SciPy (tests/fixtures/riccati.json, written by
//! tools/gen_riccati_fixtures.py), by hand, and on bad input.

use nalgebra::DMatrix;
use std::collections::BTreeMap;
use tdectl_control::riccati::{
    solve_care, solve_care_with, solve_dare, solve_dare_with, RiccatiError, RiccatiSettings, RiccatiSolution,
    MAX_STATES,
};

// ----------------------------------------------------------------------------- fixture access

use serde_json::Value as Json;

/// Typed access to the fixture's JSON (panics name the missing key: it is test data).
trait Fixture {
    fn key(&self, key: &str) -> &Json;
    fn str(&self) -> &str;
    fn arr(&self) -> &[Json];
    fn num(&self) -> f64;
    fn matrix(&self) -> DMatrix<f64>;
}

impl Fixture for Json {
    fn key(&self, key: &str) -> &Json {
        self.as_object().and_then(|o| o.get(key)).unwrap_or_else(|| panic!("no key {key}"))
    }
    fn str(&self) -> &str {
        self.as_str().unwrap_or_else(|| panic!("not a string: {self}"))
    }
    fn arr(&self) -> &[Json] {
        self.as_array().unwrap_or_else(|| panic!("not an array: {self}"))
    }
    fn num(&self) -> f64 {
        self.as_f64().unwrap_or_else(|| panic!("not a number: {self}"))
    }
    fn matrix(&self) -> DMatrix<f64> {
        let rows: Vec<Vec<f64>> =
            self.arr().iter().map(|r| r.arr().iter().map(Fixture::num).collect()).collect();
        let (nr, nc) = (rows.len(), rows.first().map_or(0, Vec::len));
        assert!(rows.iter().all(|r| r.len() == nc), "ragged matrix");
        DMatrix::from_fn(nr, nc, |i, j| rows[i][j])
    }
}

fn fixture() -> Json {
    serde_json::from_str(include_str!("fixtures/riccati.json")).expect("fixture is JSON")
}

// ----------------------------------------------------------------------------- helpers

fn rel(x: &DMatrix<f64>, reference: &DMatrix<f64>) -> f64 {
    (x - reference).norm() / reference.norm().max(f64::MIN_POSITIVE)
}

/// ln ρ(M) by Gelfand's formula ρ = lim ‖Mᵏ‖^(1/k), with k = 2⁶⁰ reached by repeated
/// normalized squaring. Independent of the solver (and of nalgebra's Schur form, which stalls
/// on the AISMC closed loops); accurate to ~1e-13 for the margins here.
fn log_spectral_radius(m: &DMatrix<f64>) -> f64 {
    let norm = m.norm();
    if norm == 0.0 {
        return f64::NEG_INFINITY;
    }
    let mut x = m / norm;
    let mut log_norm = norm.ln(); // ln ‖M^(2^j)‖
    let mut k = 1.0;
    for _ in 0..60 {
        let sq = &x * &x;
        let s = sq.norm();
        if s == 0.0 {
            return f64::NEG_INFINITY; // nilpotent
        }
        x = sq / s;
        log_norm = 2.0 * log_norm + s.ln();
        k *= 2.0;
    }
    log_norm / k
}

/// Closed-loop stability measure: ln ρ(A − BK) for the DARE; for the CARE ln ρ of the Cayley
/// transform (σI − A_cl)⁻¹(σI + A_cl), whose eigenvalues (σ + λ)/(σ − λ) are inside the unit
/// circle iff Re λ < 0. Negative means stable.
fn closed_loop_measure(discrete: bool, a: &DMatrix<f64>, b: &DMatrix<f64>, k: &DMatrix<f64>) -> f64 {
    let acl = a - b * k;
    if discrete {
        return log_spectral_radius(&acl);
    }
    let n = acl.nrows();
    let sigma = acl.norm().max(1e-300);
    let id = DMatrix::identity(n, n);
    match (&id * sigma - &acl).lu().solve(&(&id * sigma + &acl)) {
        Some(c) => log_spectral_radius(&c),
        None => f64::INFINITY,
    }
}

fn solve(
    eq: &str,
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<RiccatiSolution, RiccatiError> {
    match eq {
        "care" => solve_care(a, b, q, r),
        "dare" => solve_dare(a, b, q, r),
        other => panic!("unknown equation {other}"),
    }
}

fn m(rows: &[&[f64]]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

// ----------------------------------------------------------------------------- fixtures

#[test]
fn fixtures_match_scipy() {
    let doc = fixture();
    let cases = doc.key("cases").arr();
    assert!(cases.len() >= 40, "only {} fixture cases", cases.len());
    // family → (cases, worst P error, worst K error, worst residual, most iterations)
    let mut worst: BTreeMap<String, (usize, f64, f64, f64, usize)> = BTreeMap::new();
    let mut failures = Vec::new();
    for case in cases {
        let name = case.key("name").str();
        let family = case.key("family").str().to_string();
        let eq = case.key("equation").str();
        let (a, b, q, r) =
            (case.key("a").matrix(), case.key("b").matrix(), case.key("q").matrix(), case.key("r").matrix());
        let result = solve(eq, &a, &b, &q, &r);
        let entry = worst.entry(family).or_insert((0, 0.0, 0.0, 0.0, 0));
        entry.0 += 1;
        match case.key("expect").str() {
            "ok" => {
                let sol = match result {
                    Ok(sol) => sol,
                    Err(e) => {
                        failures.push(format!("{name}: {e}"));
                        continue;
                    }
                };
                let (p_ref, k_ref) = (case.key("p").matrix(), case.key("k").matrix());
                let (ep, ek) = (rel(&sol.p, &p_ref), rel(&sol.k, &k_ref));
                let measure = closed_loop_measure(eq == "dare", &a, &b, &sol.k);
                let stable = measure < 0.0;
                if !(ep <= 1e-8 && ek <= 1e-8 && sol.residual <= 1e-9 && stable) {
                    failures.push(format!(
                        "{name}: P error {ep:.2e}, K error {ek:.2e}, residual {:.2e}, closed loop ln ρ {measure:.2e}",
                        sol.residual
                    ));
                }
                assert_eq!(sol.p, sol.p.transpose(), "{name}: P not symmetric");
                entry.1 = entry.1.max(ep);
                entry.2 = entry.2.max(ek);
                entry.3 = entry.3.max(sol.residual);
                entry.4 = entry.4.max(sol.iterations);
            }
            "no_stabilizing_solution" => match result {
                Err(RiccatiError::NoStabilizingSolution { .. } | RiccatiError::NotConverged { .. }) => {}
                other => failures.push(format!("{name}: expected no stabilizing solution, got {other:?}")),
            },
            other => panic!("{name}: unknown expectation {other}"),
        }
    }
    println!("family          cases  max P error  max K error  max residual  max iterations");
    for (family, (n, ep, ek, res, it)) in &worst {
        println!("{family:15} {n:5}  {ep:11.2e}  {ek:11.2e}  {res:12.2e}  {it:14}");
    }
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn no_solution_reasons_are_specific() {
    let doc = fixture();
    for case in doc.key("cases").arr() {
        if case.key("expect").str() != "no_stabilizing_solution" {
            continue;
        }
        let name = case.key("name").str();
        let (a, b, q, r) =
            (case.key("a").matrix(), case.key("b").matrix(), case.key("q").matrix(), case.key("r").matrix());
        let e = solve(case.key("equation").str(), &a, &b, &q, &r).unwrap_err();
        println!("{name}: {e}");
        // Every no-solution fixture is recognised as such (not merely as a convergence failure).
        assert!(matches!(e, RiccatiError::NoStabilizingSolution { .. }), "{name}: {e:?}");
    }
}

// ----------------------------------------------------------------------------- by hand

#[test]
fn scalar_care_by_hand() {
    // 2p − p² + 1 = 0 → p = 1 + √2, k = p.
    let one = DMatrix::from_element(1, 1, 1.0);
    let sol = solve_care(&one, &one, &one, &one).unwrap();
    let expected = 1.0 + 2f64.sqrt();
    assert!((sol.p[(0, 0)] - expected).abs() <= 1e-14 * expected, "{}", sol.p);
    assert!((sol.k[(0, 0)] - expected).abs() <= 1e-14 * expected);
    assert!(sol.residual <= 1e-15);
}

#[test]
fn scalar_dare_by_hand() {
    // p − p − p²/(1 + p) + 1 = 0 → p² − p − 1 = 0 → p = φ, k = p/(1 + p) = φ − 1.
    let one = DMatrix::from_element(1, 1, 1.0);
    let sol = solve_dare(&one, &one, &one, &one).unwrap();
    let phi = 0.5 * (1.0 + 5f64.sqrt());
    assert!((sol.p[(0, 0)] - phi).abs() <= 1e-14 * phi, "{}", sol.p);
    assert!((sol.k[(0, 0)] - (phi - 1.0)).abs() <= 1e-14);
}

#[test]
fn scalar_general_closed_form() {
    // CARE: 2ap − b²p²/r + q = 0 → p = r(a + √(a² + b²q/r))/b².
    for &(a, b, q, r) in
        &[(1.0, 1.0, 1.0, 1.0), (-3.0, 0.5, 2.0, 0.1), (5.0, 100.0, 1e-3, 10.0), (0.0, 1.0, 1.0, 1.0)]
    {
        let sol = solve_care(
            &DMatrix::from_element(1, 1, a),
            &DMatrix::from_element(1, 1, b),
            &DMatrix::from_element(1, 1, q),
            &DMatrix::from_element(1, 1, r),
        )
        .unwrap();
        let p = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
        assert!((sol.p[(0, 0)] - p).abs() <= 1e-13 * p, "a={a} b={b} q={q} r={r}: {} vs {p}", sol.p[(0, 0)]);
    }
}

#[test]
fn decoupled_aismc_blocks_agree_with_the_full_problem() {
    // The AISMC structure decouples into one 2×2 problem per joint; the 14-state solution must
    // agree with the seven 2-state ones (a check that does not depend on SciPy).
    let gbar = [10.0, 1.0 / 0.21, 1.0 / 0.033, 1.0 / 0.042, 1000.0, 1000.0, 1.0 / 0.0003];
    let (n, k1, k2) = (7, 8.0, 8.0);
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    let mut b = DMatrix::zeros(2 * n, n);
    for i in 0..n {
        a[(i, i)] = -k1;
        a[(i, n + i)] = 1.0;
        a[(n + i, n + i)] = -k2;
        b[(n + i, i)] = gbar[i];
    }
    let full =
        solve_care(&a, &b, &(DMatrix::identity(2 * n, 2 * n) * 20.0), &DMatrix::identity(n, n)).unwrap();
    let full_d = solve_dare(
        &(DMatrix::identity(2 * n, 2 * n) + &a * 1e-3),
        &(&b * 1e-3),
        &(DMatrix::identity(2 * n, 2 * n) * 20.0),
        &DMatrix::identity(n, n),
    )
    .unwrap();
    for (i, &g) in gbar.iter().enumerate() {
        let ai = m(&[&[-k1, 1.0], &[0.0, -k2]]);
        let bi = m(&[&[0.0], &[g]]);
        let q = DMatrix::identity(2, 2) * 20.0;
        let one = DMatrix::identity(1, 1);
        let block = solve_care(&ai, &bi, &q, &one).unwrap();
        let block_d = solve_dare(&(DMatrix::identity(2, 2) + &ai * 1e-3), &(&bi * 1e-3), &q, &one).unwrap();
        for (sol, blk) in [(&full, &block), (&full_d, &block_d)] {
            let idx = [i, n + i];
            for (r, &ri) in idx.iter().enumerate() {
                for (c, &ci) in idx.iter().enumerate() {
                    let (x, y) = (sol.p[(ri, ci)], blk.p[(r, c)]);
                    assert!((x - y).abs() <= 1e-10 * blk.p.norm(), "joint {i}: {x} vs {y}");
                }
                assert!((sol.k[(i, ri)] - blk.k[(0, r)]).abs() <= 1e-10 * blk.k.norm());
            }
        }
    }
}

#[test]
fn zero_q_with_stable_a_gives_zero_p() {
    let a = m(&[&[-1.0, 2.0], &[0.0, -3.0]]);
    let b = m(&[&[0.0], &[1.0]]);
    let z = DMatrix::zeros(2, 2);
    let one = DMatrix::identity(1, 1);
    let sol = solve_care(&a, &b, &z, &one).unwrap();
    assert!(sol.p.norm() <= 1e-14, "{}", sol.p);
    let ad = m(&[&[0.5, 0.2], &[0.0, -0.3]]);
    let sol = solve_dare(&ad, &b, &z, &one).unwrap();
    assert!(sol.p.norm() <= 1e-14, "{}", sol.p);
}

#[test]
fn zero_q_with_unstable_a_mirrors_the_unstable_poles() {
    // Minimum-energy stabilization: the closed loop mirrors a = 2 to −2, so p = 4r/b².
    let sol = solve_care(
        &DMatrix::from_element(1, 1, 2.0),
        &DMatrix::from_element(1, 1, 1.0),
        &DMatrix::zeros(1, 1),
        &DMatrix::from_element(1, 1, 1.0),
    )
    .unwrap();
    assert!((sol.p[(0, 0)] - 4.0).abs() <= 1e-13);
    // Discrete: a = 2 mirrors to 1/2: p = a² − 1 = 3 with b = r = 1.
    let sol = solve_dare(
        &DMatrix::from_element(1, 1, 2.0),
        &DMatrix::from_element(1, 1, 1.0),
        &DMatrix::zeros(1, 1),
        &DMatrix::from_element(1, 1, 1.0),
    )
    .unwrap();
    assert!((sol.p[(0, 0)] - 3.0).abs() <= 1e-13, "{}", sol.p);
}

// ----------------------------------------------------------------------------- bad input

fn good() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    (m(&[&[0.0, 1.0], &[2.0, -1.0]]), m(&[&[0.0], &[1.0]]), DMatrix::identity(2, 2), DMatrix::identity(1, 1))
}

type Solver =
    fn(&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>) -> Result<RiccatiSolution, RiccatiError>;
const SOLVERS: [(&str, Solver); 2] = [("care", solve_care), ("dare", solve_dare)];

fn dimension_field(e: RiccatiError) -> &'static str {
    match e {
        RiccatiError::Dimension { field, .. } => field,
        other => panic!("expected a Dimension error, got {other:?}"),
    }
}

#[test]
fn wrong_sizes_name_the_argument() {
    let (a, b, q, r) = good();
    for (name, solve) in SOLVERS {
        assert_eq!(dimension_field(solve(&DMatrix::zeros(2, 3), &b, &q, &r).unwrap_err()), "a", "{name}");
        assert_eq!(
            dimension_field(
                solve(&DMatrix::zeros(0, 0), &DMatrix::zeros(0, 1), &DMatrix::zeros(0, 0), &r).unwrap_err()
            ),
            "a"
        );
        let big = MAX_STATES + 1;
        let e =
            solve(&DMatrix::identity(big, big), &DMatrix::zeros(big, 1), &DMatrix::identity(big, big), &r)
                .unwrap_err();
        assert_eq!(dimension_field(e), "a");
        assert_eq!(dimension_field(solve(&a, &DMatrix::zeros(3, 1), &q, &r).unwrap_err()), "b");
        assert_eq!(
            dimension_field(solve(&a, &DMatrix::zeros(2, 0), &q, &DMatrix::zeros(0, 0)).unwrap_err()),
            "b"
        );
        assert_eq!(dimension_field(solve(&a, &b, &DMatrix::identity(3, 3), &r).unwrap_err()), "q");
        assert_eq!(dimension_field(solve(&a, &b, &DMatrix::zeros(2, 1), &r).unwrap_err()), "q");
        let e = solve(&a, &b, &q, &DMatrix::identity(2, 2)).unwrap_err();
        assert_eq!(e.to_string(), "r: expected 1×1 (B has 1 columns), found 2×2");
    }
}

#[test]
fn non_finite_entries_name_the_argument_and_position() {
    let (a, b, q, r) = good();
    for (name, solve) in SOLVERS {
        for (field, value) in
            [("a", f64::NAN), ("b", f64::INFINITY), ("q", f64::NEG_INFINITY), ("r", f64::NAN)]
        {
            let (mut a, mut b, mut q, mut r) = (a.clone(), b.clone(), q.clone(), r.clone());
            let (row, col) = match field {
                "a" => {
                    a[(1, 0)] = value;
                    (1, 0)
                }
                "b" => {
                    b[(1, 0)] = value;
                    (1, 0)
                }
                "q" => {
                    q[(0, 1)] = value;
                    q[(1, 0)] = value;
                    (0, 1)
                }
                _ => {
                    r[(0, 0)] = value;
                    (0, 0)
                }
            };
            let e = solve(&a, &b, &q, &r).unwrap_err();
            assert_eq!(e, RiccatiError::NonFinite { field, row, col }, "{name}");
            assert_eq!(e.to_string(), format!("{field}[{row}, {col}] is not finite"));
        }
    }
}

#[test]
fn non_symmetric_and_indefinite_weights_are_rejected() {
    let (a, b, q, r) = good();
    for (name, solve) in SOLVERS {
        let q_ns = m(&[&[1.0, 0.5], &[0.4, 1.0]]);
        assert_eq!(
            solve(&a, &b, &q_ns, &r).unwrap_err(),
            RiccatiError::NotSymmetric { field: "q" },
            "{name}"
        );
        let b2 = m(&[&[0.0, 1.0], &[1.0, 0.0]]);
        let r_ns = m(&[&[1.0, 0.1], &[0.0, 1.0]]);
        assert_eq!(solve(&a, &b2, &q, &r_ns).unwrap_err(), RiccatiError::NotSymmetric { field: "r" });
        // R indefinite, singular, negative, zero.
        for r_bad in [
            m(&[&[1.0, 2.0], &[2.0, 1.0]]),
            m(&[&[1.0, 1.0], &[1.0, 1.0]]),
            -DMatrix::identity(2, 2),
            DMatrix::zeros(2, 2),
        ] {
            let e = solve(&a, &b2, &q, &r_bad).unwrap_err();
            assert_eq!(e, RiccatiError::NotPositiveDefinite { field: "r" }, "{r_bad}");
        }
        // Q indefinite or negative; a PSD singular Q is fine.
        for q_bad in [m(&[&[1.0, 2.0], &[2.0, 1.0]]), m(&[&[-1e-3, 0.0], &[0.0, 1.0]])] {
            assert_eq!(
                solve(&a, &b, &q_bad, &r).unwrap_err(),
                RiccatiError::NotPositiveDefinite { field: "q" }
            );
        }
        let q_psd = m(&[&[1.0, 1.0], &[1.0, 1.0]]);
        solve(&a, &b, &q_psd, &r).unwrap();
        // Symmetric to rounding is accepted.
        let q_round = m(&[&[1.0, 0.3], &[0.3 + 1e-15, 1.0]]);
        solve(&a, &b, &q_round, &r).unwrap();
    }
    assert_eq!(
        RiccatiError::NotPositiveDefinite { field: "q" }.to_string(),
        "q is not positive semi-definite"
    );
    assert_eq!(RiccatiError::NotPositiveDefinite { field: "r" }.to_string(), "r is not positive definite");
}

#[test]
fn bad_settings_are_rejected() {
    let (a, b, q, r) = good();
    let zero_it = RiccatiSettings { max_iterations: 0, ..Default::default() };
    assert!(matches!(
        solve_care_with(&a, &b, &q, &r, &zero_it),
        Err(RiccatiError::InvalidSetting { field: "max_iterations", .. })
    ));
    for tol in [0.0, -1.0, f64::NAN, 1.5] {
        let s = RiccatiSettings { tolerance: tol, ..Default::default() };
        assert!(matches!(
            solve_dare_with(&a, &b, &q, &r, &s),
            Err(RiccatiError::InvalidSetting { field: "tolerance", .. })
        ));
    }
}

#[test]
fn iteration_limit_gives_not_converged() {
    let (a, b, q, r) = good();
    let s = RiccatiSettings { max_iterations: 1, ..Default::default() };
    let e = solve_care_with(&a, &b, &q, &r, &s).unwrap_err();
    assert!(matches!(e, RiccatiError::NotConverged { iterations: 1, .. }), "{e:?}");
    let ad = m(&[&[1.0, 0.1], &[0.0, 1.0]]);
    let bd = m(&[&[0.005], &[0.1]]);
    let e = solve_dare_with(&ad, &bd, &q, &r, &s).unwrap_err();
    assert!(matches!(e, RiccatiError::NotConverged { iterations: 1, .. }), "{e:?}");
    // A tolerance tighter than rounding cannot be met either.
    let strict = RiccatiSettings { tolerance: 1e-300, ..Default::default() };
    let e = solve_care_with(&a, &b, &q, &r, &strict).unwrap_err();
    assert!(matches!(e, RiccatiError::NotConverged { .. }), "{e:?}");
}

// ----------------------------------------------------------------------------- no panics

/// xorshift64*: deterministic, no dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64) / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn matrix(&mut self, r: usize, c: usize, scale: f64) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |_, _| self.next() * scale)
    }
}

/// Ok results are always checked; anything else must be an error, not a panic.
fn check_outcome(
    discrete: bool,
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    res: &Result<RiccatiSolution, RiccatiError>,
) {
    if let Ok(sol) = res {
        assert!(sol.residual <= 1e-9);
        assert!(sol.p.iter().chain(sol.k.iter()).all(|v| v.is_finite()));
        let measure = closed_loop_measure(discrete, a, b, &sol.k);
        assert!(measure < 0.0, "closed loop: ln ρ = {measure}");
    }
}

#[test]
fn extreme_and_degenerate_inputs_do_not_panic() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut outcomes = [0usize; 2];
    for trial in 0..300 {
        let n = 1 + trial % 7;
        let mm = 1 + trial % 3;
        let scale_a = [1e-300, 1e-8, 1.0, 1e8, 1e150, 1e300][trial % 6];
        let scale_b = [1.0, 1e-200, 1e200, 0.0, 1e-5][trial % 5];
        let a = rng.matrix(n, n, scale_a);
        let mut b = rng.matrix(n, mm, scale_b);
        if trial % 11 == 0 {
            b.row_mut(0).fill(0.0); // often unstabilizable
        }
        let c = rng.matrix(n, n, [1.0, 1e-150, 1e150, 0.0][trial % 4]);
        let q = c.transpose() * &c;
        let q = (&q + q.transpose()) * 0.5;
        let rr = rng.matrix(mm, mm, 1.0);
        let r = &rr * rr.transpose() + DMatrix::identity(mm, mm) * [1.0, 1e-12, 1e12][trial % 3];
        let r = (&r + r.transpose()) * 0.5;
        for (discrete, solve) in [(false, solve_care as Solver), (true, solve_dare as Solver)] {
            let res = solve(&a, &b, &q, &r);
            check_outcome(discrete, &a, &b, &res);
            outcomes[res.is_ok() as usize] += 1;
        }
    }
    // Zero matrices and marginal systems.
    let z = DMatrix::zeros(3, 3);
    for (discrete, solve) in [(false, solve_care as Solver), (true, solve_dare as Solver)] {
        for a in [z.clone(), DMatrix::identity(3, 3), -DMatrix::identity(3, 3)] {
            for b in [DMatrix::zeros(3, 2), DMatrix::from_element(3, 2, 1.0)] {
                for q in [z.clone(), DMatrix::identity(3, 3)] {
                    let res = solve(&a, &b, &q, &DMatrix::identity(2, 2));
                    check_outcome(discrete, &a, &b, &res);
                }
            }
        }
    }
    println!("random extreme inputs: {} errors, {} solved", outcomes[0], outcomes[1]);
}

#[test]
fn random_well_posed_problems_solve_and_check_out() {
    // Controllable random systems of every size up to 16 states: always solved, residual tiny.
    let mut rng = Rng(42);
    for n in 1usize..=16 {
        // Single-input systems only up to 8 states: beyond that random ones are hopelessly
        // ill-conditioned (n = 15: ‖P‖ ≈ 6e11, SciPy's own relative residual 6e-5).
        let inputs = if n <= 8 { vec![1, n.div_ceil(2), n] } else { vec![n.div_ceil(2), n] };
        for mm in inputs {
            let a = rng.matrix(n, n, 1.0);
            let b = rng.matrix(n, mm, 1.0);
            let q = DMatrix::identity(n, n);
            let r = DMatrix::identity(mm, mm);
            let sol = solve_care(&a, &b, &q, &r).unwrap_or_else(|e| panic!("care n={n} m={mm}: {e}"));
            check_outcome(false, &a, &b, &Ok(sol.clone()));
            let ad = &a * (1.2 / n as f64).sqrt();
            let sol = solve_dare(&ad, &b, &q, &r).unwrap_or_else(|e| panic!("dare n={n} m={mm}: {e}"));
            check_outcome(true, &ad, &b, &Ok(sol));
        }
    }
}
