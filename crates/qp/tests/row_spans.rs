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

/// In the row-span mode the rows of M are formed when a constraint first enters the working set,
/// not at each update: with H, Aₑ and C moving every step (a task-space MPC), with equalities,
/// duplicated rows (the null-direction path) and with and without simple bounds, the solutions,
/// statuses and active sets stay the default mode's, and an update plus a solve allocates nothing.
#[test]
fn row_spans_form_the_working_rows_on_demand_after_updates() {
    let mut compared = 0;
    for seed in 0..40 {
        let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
        let (n, me, mg, nb) = (10, (seed % 3) as usize, 20, 4);
        let qp = random_feasible(&mut rng, n, me, mg, nb);
        let m = mg + nb;
        let (lb, ub) = (DVector::from_element(n, -1.2), DVector::from_element(n, 1.2));
        let mut plain = Solver::new(&qp.h, &qp.a_eq, &qp.c, Settings::default()).unwrap();
        let mut spans = plain.clone();
        spans.use_row_spans();
        for step in 0..10 {
            let moved = random_feasible(&mut rng, n, me, mg, nb);
            let mut c = moved.c.clone();
            // A duplicated row: it can enter only through the null direction.
            let first = c.row(0).clone_owned();
            c.row_mut(m - 1).copy_from(&first);
            match step % 3 {
                0 => {
                    plain.update(&moved.h, &moved.a_eq, &c).unwrap();
                    spans.update(&moved.h, &moved.a_eq, &c).unwrap();
                }
                1 => {
                    plain.update_hessian(&moved.h).unwrap();
                    spans.update_hessian(&moved.h).unwrap();
                }
                _ => {
                    plain.update_constraints(&moved.a_eq, &c).unwrap();
                    spans.update_constraints(&moved.a_eq, &c).unwrap();
                }
            }
            let (mut l, mut u) = (moved.l.clone(), moved.u.clone());
            (l[m - 1], u[m - 1]) = (l[0], u[0]);
            let f = random_vector(&mut rng, n, 3.0);
            let (a, b) = if step % 2 == 1 {
                (
                    plain.solve_with_bounds(&f, &moved.b_eq, &l, &u, &lb, &ub),
                    spans.solve_with_bounds(&f, &moved.b_eq, &l, &u, &lb, &ub),
                )
            } else {
                (plain.solve(&f, &moved.b_eq, &l, &u), spans.solve(&f, &moved.b_eq, &l, &u))
            };
            assert_eq!(a, b, "seed {seed} step {step}");
            if a == Status::Solved {
                let d = (plain.x() - spans.x()).amax();
                assert!(d <= 1e-9 * (1.0 + plain.x().amax()), "seed {seed} step {step}: {d}");
                assert_eq!(plain.active_set(), spans.active_set(), "seed {seed} step {step}");
                compared += 1;
            }
        }
        let h2 = &qp.h * 2.0;
        let f = random_vector(&mut rng, n, 3.0);
        let allocs = tdectl_testkit::allocations_in(|| {
            spans.update(&h2, &qp.a_eq, &qp.c).unwrap();
            spans.solve_with_bounds(&f, &qp.b_eq, &qp.l, &qp.u, &lb, &ub);
        });
        assert_eq!(allocs, 0, "seed {seed}");
    }
    assert!(compared > 200, "{compared} solved pairs");
}
