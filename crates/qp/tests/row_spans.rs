//! `Solver::use_row_spans`: the products over the rows' nonzero spans give the default mode's
//! solutions (to rounding) on problems whose rows are triangular, as an MPC's prediction rows
//! are, and on dense ones, with and without simple bounds, over warm-started solves — without
//! allocating in a solve.

use crate::common::{random_feasible, random_vector};
use nalgebra::DVector;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tdectl_qp::{Settings, Solver, Status};

#[test]
fn row_spans_give_the_default_solutions() {
    let mut compared = 0;
    for seed in 0..30 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut qp = random_feasible(&mut rng, 12, 0, 24, 0);
        if seed % 2 == 0 {
            // Triangular rows: row k acts on the first k / 2 + 1 variables only.
            for k in 0..qp.c.nrows() {
                for j in (k / 2 + 1).min(12)..12 {
                    qp.c[(k, j)] = 0.0;
                }
            }
        }
        let (lb, ub) = (DVector::from_element(12, -1.5), DVector::from_element(12, 1.5));
        let mut plain = Solver::new(&qp.h, &qp.a_eq, &qp.c, Settings::default()).unwrap();
        let mut spans = plain.clone();
        spans.use_row_spans();
        for step in 0..8 {
            // A moving problem: f changes, the warm start carries over.
            let f = random_vector(&mut rng, 12, 2.0 + step as f64);
            let (l, u) = (&qp.l, &qp.u);
            let bounded = step % 2 == 1;
            let (a, b) = if bounded {
                (
                    plain.solve_with_bounds(&f, &qp.b_eq, l, u, &lb, &ub),
                    spans.solve_with_bounds(&f, &qp.b_eq, l, u, &lb, &ub),
                )
            } else {
                (plain.solve(&f, &qp.b_eq, l, u), spans.solve(&f, &qp.b_eq, l, u))
            };
            assert_eq!(a, b, "seed {seed} step {step}");
            if a == Status::Solved {
                let d = (plain.x() - spans.x()).amax();
                assert!(d <= 1e-9 * (1.0 + plain.x().amax()), "seed {seed} step {step}: {d}");
                compared += 1;
            }
        }
        let f = random_vector(&mut rng, 12, 3.0);
        let allocs = tdectl_testkit::allocations_in(|| {
            spans.solve_with_bounds(&f, &qp.b_eq, &qp.l, &qp.u, &lb, &ub);
        });
        assert_eq!(allocs, 0, "seed {seed}");
    }
    // Some bounded cases are infeasible (the random rows' point may lie outside ±1.5).
    assert!(compared > 100, "{compared} solved pairs");
}
