//! `Solver::update_hessian`: a solver moved to a new H solves as a fresh one does (warm start
//! kept), rejects a bad H until a good one comes, and allocates nothing.

use crate::common::{random_feasible, random_spd};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tdectl_qp::{InputError, Settings, Solver, Status};
use tdectl_testkit::allocations_in;

#[test]
fn a_new_hessian_solves_like_a_fresh_solver() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    for case in 0..200 {
        let n = rng.gen_range(1..=20);
        let (me, mg) = (rng.gen_range(0..=n / 3), rng.gen_range(0..=3 * n));
        let qp = random_feasible(&mut rng, n, me, mg, n);
        let mut moved = Solver::new(&random_spd(&mut rng, n), &qp.a_eq, &qp.c, Settings::default()).unwrap();
        // Warm it up on the old H, then move it.
        let _ = moved.solve(&qp.f, &qp.b_eq, &qp.l, &qp.u);
        moved.update_hessian(&qp.h).unwrap();
        let mut fresh = Solver::new(&qp.h, &qp.a_eq, &qp.c, Settings::default()).unwrap();
        let (a, b) = (moved.solve(&qp.f, &qp.b_eq, &qp.l, &qp.u), fresh.solve(&qp.f, &qp.b_eq, &qp.l, &qp.u));
        assert_eq!(a, b, "case {case}");
        if a == Status::Solved {
            let d = (moved.x() - fresh.x()).amax() / (1.0 + fresh.x().amax());
            assert!(d < 1e-8, "case {case}: {d:e}");
        }
    }
}

#[test]
fn a_bad_hessian_is_refused_until_a_good_one_comes() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let qp = random_feasible(&mut rng, 6, 1, 8, 3);
    let mut s = Solver::new(&qp.h, &qp.a_eq, &qp.c, Settings::default()).unwrap();
    assert_eq!(s.solve(&qp.f, &qp.b_eq, &qp.l, &qp.u), Status::Solved);
    let x = s.x().clone();
    let mut singular = qp.h.clone();
    singular.row_mut(2).fill(0.0);
    singular.column_mut(2).fill(0.0);
    assert_eq!(s.update_hessian(&singular), Err(InputError::NotPositiveDefinite { row: 2 }));
    assert!(matches!(s.solve(&qp.f, &qp.b_eq, &qp.l, &qp.u), Status::InvalidInput(_)));
    assert!(s.update_hessian(&DMatrix::zeros(5, 5)).is_err());
    s.update_hessian(&qp.h).unwrap();
    assert_eq!(s.solve(&qp.f, &qp.b_eq, &qp.l, &qp.u), Status::Solved);
    assert!((s.x() - x).amax() < 1e-10);
    let h2 = &qp.h * 2.0;
    let n = allocations_in(|| {
        s.update_hessian(&h2).unwrap();
        let _ = s.solve(&qp.f, &qp.b_eq, &qp.l, &qp.u);
    });
    assert_eq!(n, 0);
}
