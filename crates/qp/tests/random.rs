//! ≥ 1000 random feasible problems against Clarabel, with KKT checks and warm starts.

use crate::common::{clarabel, kkt, random_feasible, random_vector, Qp};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tdectl_qp::{Settings, Solver, Status};

fn check(qp: &Qp, s: &Solver, what: &str) -> [f64; 4] {
    let r = kkt(qp, s);
    for (name, v) in ["stationarity", "primal", "dual", "complementarity"].iter().zip(r) {
        assert!(v <= 1e-8, "{what}: {name} residual {v:e}");
    }
    r
}

#[test]
fn random_feasible_problems_agree_with_clarabel() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut worst_x: f64 = 0.0;
    let mut worst_kkt = [0.0f64; 4];
    let mut solved = 0;
    let mut max_iter = 0;
    let count = 1100;
    for case in 0..count {
        let n = if case < 900 {
            rng.gen_range(1..=15)
        } else if case < 1080 {
            rng.gen_range(16..=60)
        } else {
            rng.gen_range(100..=150)
        };
        let me = rng.gen_range(0..=n / 3);
        let nb = rng.gen_range(0..=2 * n);
        let mg_max = if case < 1080 { 4 * n } else { 600 - nb };
        let mg = rng.gen_range(0..=mg_max);
        let qp = random_feasible(&mut rng, n, me, mg, nb);
        let mut s = Solver::new(&qp.h, &qp.a_eq, &qp.c, Settings::default()).unwrap();
        let st = s.solve(&qp.f, &qp.b_eq, &qp.l, &qp.u);
        assert_eq!(st, Status::Solved, "case {case}: n {n}, me {me}, m {}", nb + mg);
        let r = check(&qp, &s, &format!("case {case}"));
        for k in 0..4 {
            worst_kkt[k] = worst_kkt[k].max(r[k]);
        }
        max_iter = max_iter.max(s.iterations());
        if let Some(xr) = clarabel(&qp) {
            let err = (s.x() - &xr).amax() / (1.0 + xr.amax());
            assert!(err <= 1e-6, "case {case}: |x − x_clarabel| = {err:e}");
            worst_x = worst_x.max(err);
            solved += 1;
        }
        // Warm start on a drifted f agrees with a cold solve.
        let f2 = &qp.f + random_vector(&mut rng, n, 0.1);
        let qp2 = Qp { f: f2.clone(), ..qp.clone() };
        assert_eq!(s.solve(&f2, &qp.b_eq, &qp.l, &qp.u), Status::Solved, "case {case} warm");
        check(&qp2, &s, &format!("case {case} warm"));
        let mut cold = Solver::new(&qp.h, &qp.a_eq, &qp.c, Settings::default()).unwrap();
        assert_eq!(cold.solve(&f2, &qp.b_eq, &qp.l, &qp.u), Status::Solved);
        let d = (s.x() - cold.x()).amax() / (1.0 + cold.x().amax());
        assert!(d <= 1e-9, "case {case}: warm vs cold {d:e}");
    }
    assert!(solved >= count * 95 / 100, "Clarabel solved only {solved} of {count}");
    println!(
        "{count} problems, {solved} compared with Clarabel: worst x error {worst_x:e}; worst KKT \
         {worst_kkt:?}; most iterations {max_iter}"
    );
}
