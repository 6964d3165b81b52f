//! Test support for the tdectl crates.
//!
//! [`clarabel_solve`] is the trusted reference for every QP test: Clarabel (an interior-point
//! solver no one here wrote) on the same problem.
//!
//! [`CountingAllocator`] proves "no allocation in a control or simulation step": install it in a
//! test binary and wrap the calls in [`allocations_in`].
//!
//! ```
//! #[global_allocator]
//! static ALLOC: tdectl_testkit::CountingAllocator = tdectl_testkit::CountingAllocator;
//!
//! fn main() {
//!     let mut buffer: Vec<f64> = Vec::with_capacity(8);
//!     // A step that writes into preallocated buffers allocates nothing…
//!     assert_eq!(tdectl_testkit::allocations_in(|| buffer.push(1.0)), 0);
//!     // …and one that allocates is counted.
//!     let n = tdectl_testkit::allocations_in(|| drop(std::hint::black_box(vec![0.0f64; 64])));
//!     assert!(n >= 1);
//! }
//! ```

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    // Per thread, so the test harness's other threads do not count.
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

/// The system allocator, counting allocations and reallocations of the calling thread.
pub struct CountingAllocator;

// SAFETY: forwards every call unchanged to `System`; the counter is a const-initialised
// thread-local `Cell`, which itself never allocates.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// How many allocations `f` made on this thread (meaningful only with [`CountingAllocator`]
/// installed as the global allocator).
pub fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCS.with(Cell::get);
    f();
    ALLOCS.with(Cell::get) - before
}

/// A QP as the tdectl solver takes it: min ½xᵀHx + fᵀx s.t. Aₑx = bₑ, l ≤ Cx ≤ u, lb ≤ x ≤ ub
/// (infinite bounds allowed; `lb`/`ub` may be empty for none).
#[derive(Clone, Copy, Debug)]
pub struct QpRef<'a> {
    /// Hessian (symmetric).
    pub h: &'a nalgebra::DMatrix<f64>,
    /// Linear term.
    pub f: &'a nalgebra::DVector<f64>,
    /// Equality rows.
    pub a_eq: &'a nalgebra::DMatrix<f64>,
    /// Equality right-hand side.
    pub b_eq: &'a nalgebra::DVector<f64>,
    /// Inequality rows.
    pub c: &'a nalgebra::DMatrix<f64>,
    /// Lower row bounds.
    pub l: &'a nalgebra::DVector<f64>,
    /// Upper row bounds.
    pub u: &'a nalgebra::DVector<f64>,
    /// Lower variable bounds (empty: none).
    pub lb: &'a nalgebra::DVector<f64>,
    /// Upper variable bounds (empty: none).
    pub ub: &'a nalgebra::DVector<f64>,
}

/// Clarabel's solution at tight tolerances, or `None` if it does not report (almost) solved.
pub fn clarabel_solve(qp: QpRef<'_>) -> Option<nalgebra::DVector<f64>> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
    let n = qp.h.nrows();
    let mut rows_eq: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut rows_in: Vec<(Vec<f64>, f64)> = Vec::new();
    for i in 0..qp.a_eq.nrows() {
        rows_eq.push((qp.a_eq.row(i).iter().copied().collect(), qp.b_eq[i]));
    }
    let mut add = |r: Vec<f64>, lo: f64, hi: f64| {
        if lo == hi {
            rows_eq.push((r, hi));
            return;
        }
        if hi.is_finite() {
            rows_in.push((r.clone(), hi));
        }
        if lo.is_finite() {
            rows_in.push((r.iter().map(|v| -v).collect(), -lo));
        }
    };
    for i in 0..qp.c.nrows() {
        add(qp.c.row(i).iter().copied().collect(), qp.l[i], qp.u[i]);
    }
    if !qp.lb.is_empty() {
        for i in 0..n {
            let mut r = vec![0.0; n];
            r[i] = 1.0;
            add(r, qp.lb[i], qp.ub[i]);
        }
    }
    let (ne, ni) = (rows_eq.len(), rows_in.len());
    let a_rows: Vec<Vec<f64>> = rows_eq.iter().chain(rows_in.iter()).map(|(r, _)| r.clone()).collect();
    let b: Vec<f64> = rows_eq.iter().chain(rows_in.iter()).map(|(_, b)| *b).collect();
    let p_upper: Vec<Vec<f64>> =
        (0..n).map(|i| (0..n).map(|j| if j >= i { qp.h[(i, j)] } else { 0.0 }).collect()).collect();
    let p = CscMatrix::from(&p_upper);
    let am = if ne + ni > 0 { CscMatrix::from(&a_rows) } else { CscMatrix::zeros((0, n)) };
    let mut cones = Vec::new();
    if ne > 0 {
        cones.push(SupportedConeT::ZeroConeT(ne));
    }
    if ni > 0 {
        cones.push(SupportedConeT::NonnegativeConeT(ni));
    }
    // Tight tolerances first; badly scaled problems (MPC rows with 1e-4 coefficients) can stall
    // there, so retry at Clarabel's usual 1e-8.
    for (tol, kt) in [(1e-11, 1e-9), (1e-8, 1e-6)] {
        let settings = DefaultSettings {
            verbose: false,
            tol_gap_abs: tol,
            tol_gap_rel: tol,
            tol_feas: tol,
            tol_ktratio: kt,
            max_iter: 400,
            ..DefaultSettings::default()
        };
        let q: Vec<f64> = qp.f.iter().copied().collect();
        let mut solver = DefaultSolver::new(&p, &q, &am, &b, &cones, settings).ok()?;
        solver.solve();
        if matches!(solver.solution.status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
            return Some(nalgebra::DVector::from_vec(solver.solution.x.clone()));
        }
    }
    None
}

/// Asserts that every test file of a crate is compiled into its one integration-test binary.
///
/// Each crate builds its `tests/*.rs` as modules of `tests/main.rs` (one link instead of one per
/// file), with `autotests = false` so cargo does not also build each file alone. A file in
/// `tests/` (or a folder with a `mod.rs`) that `main.rs` does not declare with `mod name;` would
/// never run; a test in `main.rs` calls this with `env!("CARGO_MANIFEST_DIR")` and
/// `include_str!("main.rs")`.
#[track_caller]
pub fn assert_every_test_file_is_a_module(manifest_dir: &str, main_rs: &str) {
    let dir = std::path::Path::new(manifest_dir).join("tests");
    let declared: Vec<&str> =
        main_rs.lines().filter_map(|l| l.trim().strip_prefix("mod ")?.strip_suffix(';')).collect();
    let mut missing = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.expect("a readable tests/ entry").path();
        let name = if path.is_dir() && path.join("mod.rs").is_file() {
            path.file_name()
        } else if path.extension().is_some_and(|e| e == "rs") {
            path.file_stem()
        } else {
            None
        };
        if let Some(name) = name.and_then(|n| n.to_str()) {
            if name != "main" && !declared.contains(&name) {
                missing.push(name.to_string());
            }
        }
    }
    missing.sort();
    assert!(
        missing.is_empty(),
        "{}: not declared in tests/main.rs, so never run: {missing:?}",
        dir.display()
    );
}
