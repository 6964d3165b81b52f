// Replays the QPs that `tdectl run --dump-qp` wrote (converted by sidebyside.py into a flat
// text file) in DAQP (C library, built from its PyPI sdist), qpOASES and proxsuite (dense), hot
// (one solver per QP name, updated with each step's data and warm-started from the previous
// step, as a 1 kHz loop would) and cold (set up and solved from scratch every step).
// Built and run by tools/sidebyside/run.sh; the problem is
//   min 1/2 x'Hx + f'x  s.t.  Aeq x = beq,  l <= C x <= u,  lb <= x <= ub.
//
//   qp_bench FILE --reps R [--only daqp|daqp-hiqp|qpoases|proxsuite] [--daqp-primal-tol T]
//            [--prox-eps E] [--prox-max-iter K] [--hierarchy 1] [--daqp-hiqp-rho-soft P]
//            [--mismatch-tol D]
//
// --hierarchy 1 (for a HIMPC dump: the QPs himpc_level1 .. himpc_level<r>) adds DAQP's
// hierarchical mode, all levels of a step in one call (see "DAQP's hierarchical mode" below),
// with DAQP's rho_soft = P (default: DAQP's own, 1e-6).
//
// proxsuite runs with eps_abs = E (default 1e-9), eps_rel = 0 and at most K (default 1000)
// iterations; qpOASES with its default options; DAQP with its default settings but primal_tol
// (--daqp-primal-tol, default 1e-10 as tdectl's).
//
// Prints one JSON object per solver and mode: the time of one controller step (all of that
// step's QPs, e.g. one per joint for IMPC, all levels for HIMPC) in µs, p50/p99/p99.9/max over
// all steps of all R repetitions, and the largest |x - x_tdectl| over the steps tdectl solved,
// overall and per QP name; `mismatched` counts the solved QPs with an entry of |x - x_tdectl|
// above D (default 1e-6), `failed` those the solver did not report solved.
#include "api.h"  // DAQP (csrc/include of its sdist)
#include "constants.h"
#include "types.h"
#include "utils.h"  // daqp_update_ldp

#include <proxsuite/proxqp/dense/dense.hpp>
#include <qpOASES.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

using Clock = std::chrono::steady_clock;
using Vec = std::vector<double>;
using EMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic>;
using EVec = Eigen::VectorXd;

static constexpr double DUMP_INF = 1e30;  // the converter writes ±1e30 for JSON's null
static constexpr double QPOASES_INF = 1e20;
static constexpr double PROX_INF = 1e20;

struct Name {
  std::string name;
  int n, meq, mc;
};

// One QP of one step, laid out for each solver when the file is read (not timed).
struct Record {
  int step, qp, iters;
  bool changed, solved;
  Vec H, A;         // row-major; A = [Aeq; C]; empty unless changed
  Vec f, x;         // x: tdectl's solution
  Vec bu, bl;       // DAQP: [ub; beq; u], [lb; beq; l], ±DAQP_INF
  Vec lb, ub, lbA, ubA;  // qpOASES: ±1e20
  EMat pH, pAeq, pC;     // proxsuite (column-major copies)
  EVec pf, pbeq, pl, pu, plb, pub;
  int mat;  // the record holding this QP's matrices (itself when changed)
};

struct Problem {
  std::vector<Name> names;
  std::vector<Record> recs;
  std::vector<std::pair<size_t, size_t>> steps;  // [begin, end) of each step's records
};

static Problem read_problem(const std::string &path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::cerr << "cannot open " << path << "\n";
    std::exit(2);
  }
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  char *p = text.data();
  auto word = [&]() -> std::string {
    while (*p && std::isspace((unsigned char)*p)) ++p;
    char *s = p;
    while (*p && !std::isspace((unsigned char)*p)) ++p;
    return std::string(s, p);
  };
  auto num = [&]() -> double {
    char *end;
    double v = std::strtod(p, &end);
    if (end == p) {
      std::cerr << path << ": expected a number\n";
      std::exit(2);
    }
    p = end;
    return v;
  };
  auto vec = [&](size_t k) {
    Vec v(k);
    for (auto &x : v) x = num();
    return v;
  };
  Problem pr;
  if (word() != "QPSEQ1") {
    std::cerr << path << ": not a QPSEQ1 file\n";
    std::exit(2);
  }
  int k = (int)num();
  for (int i = 0; i < k; ++i) {
    Name nm;
    nm.name = word();
    nm.n = (int)num(), nm.meq = (int)num(), nm.mc = (int)num();
    pr.names.push_back(nm);
  }
  size_t r = (size_t)num();
  pr.recs.reserve(r);
  std::vector<int> last_mat(k, -1);
  for (size_t i = 0; i < r; ++i) {
    Record rec;
    rec.step = (int)num(), rec.qp = (int)num(), rec.changed = num() != 0, rec.solved = num() != 0;
    rec.iters = (int)num();
    const Name &nm = pr.names[rec.qp];
    int n = nm.n, meq = nm.meq, mc = nm.mc, m = meq + mc;
    if (rec.changed) {
      rec.H = vec((size_t)n * n);
      rec.A = vec((size_t)m * n);
      last_mat[rec.qp] = (int)i;
    }
    if (last_mat[rec.qp] < 0) {
      std::cerr << path << ": " << nm.name << " has no matrices before record " << i << "\n";
      std::exit(2);
    }
    rec.mat = last_mat[rec.qp];
    rec.f = vec(n);
    Vec beq = vec(meq), l = vec(mc), u = vec(mc), lb = vec(n), ub = vec(n);
    rec.x = vec(n);
    auto clip = [](double v, double inf) { return v >= DUMP_INF ? inf : (v <= -DUMP_INF ? -inf : v); };
    rec.bu.resize(n + m), rec.bl.resize(n + m);
    rec.lb.resize(n), rec.ub.resize(n), rec.lbA.resize(m), rec.ubA.resize(m);
    for (int j = 0; j < n; ++j) {
      rec.bu[j] = clip(ub[j], DAQP_INF), rec.bl[j] = clip(lb[j], DAQP_INF);
      rec.ub[j] = clip(ub[j], QPOASES_INF), rec.lb[j] = clip(lb[j], QPOASES_INF);
    }
    for (int j = 0; j < meq; ++j) {
      rec.bu[n + j] = rec.bl[n + j] = beq[j];
      rec.ubA[j] = rec.lbA[j] = beq[j];
    }
    for (int j = 0; j < mc; ++j) {
      rec.bu[n + meq + j] = clip(u[j], DAQP_INF), rec.bl[n + meq + j] = clip(l[j], DAQP_INF);
      rec.ubA[meq + j] = clip(u[j], QPOASES_INF), rec.lbA[meq + j] = clip(l[j], QPOASES_INF);
    }
    if (rec.changed) {
      rec.pH = Eigen::Map<const Eigen::Matrix<double, -1, -1, Eigen::RowMajor>>(rec.H.data(), n, n);
      rec.pAeq = Eigen::Map<const Eigen::Matrix<double, -1, -1, Eigen::RowMajor>>(rec.A.data(), meq, n);
      rec.pC = Eigen::Map<const Eigen::Matrix<double, -1, -1, Eigen::RowMajor>>(rec.A.data() + (size_t)meq * n, mc, n);
    }
    rec.pf = Eigen::Map<const EVec>(rec.f.data(), n);
    rec.pbeq = Eigen::Map<const EVec>(beq.data(), meq);
    rec.pl.resize(mc), rec.pu.resize(mc), rec.plb.resize(n), rec.pub.resize(n);
    for (int j = 0; j < mc; ++j) rec.pl[j] = clip(l[j], PROX_INF), rec.pu[j] = clip(u[j], PROX_INF);
    for (int j = 0; j < n; ++j) rec.plb[j] = clip(lb[j], PROX_INF), rec.pub[j] = clip(ub[j], PROX_INF);
    pr.recs.push_back(std::move(rec));
  }
  for (size_t i = 0; i < pr.recs.size();) {
    size_t j = i;
    while (j < pr.recs.size() && pr.recs[j].step == pr.recs[i].step) ++j;
    pr.steps.emplace_back(i, j);
    i = j;
  }
  return pr;
}

// ---------------------------------------------------------------- solvers
// Each solves record `r` into x and returns whether the solver says it solved it. `hot`
// instances keep their state across steps (one per QP name).

struct Solver {
  virtual ~Solver() = default;
  virtual bool solve(const Problem &pr, const Record &r, Vec &x) = 0;
};

// Solves all of one step's QPs, records [b, e), into xs (one x per QP name) and ok.
struct StepSolver {
  virtual ~StepSolver() = default;
  virtual void solve_step(const Problem &pr, size_t b, size_t e, std::vector<Vec> &xs, std::vector<char> &ok) = 0;
};

// DAQP's defaults but for primal_tol: DAQP accepts an absolute violation of 1e-6 by default;
// on IMPC's position rows (row norms down to 8e-5) that moves x by up to 1e-2 from the exact
// optimum, so it is set to tdectl's 1e-10 (tdectl: relative to 1 + |bound|). --daqp-primal-tol.
static double daqp_primal_tol = 1e-10;
static DAQPSettings daqp_settings() {
  DAQPSettings s;
  daqp_default_settings(&s);
  s.primal_tol = daqp_primal_tol;
  return s;
}

struct DaqpHot : Solver {
  DAQPProblem qp{};
  DAQPWorkspace work{};
  DAQPSettings settings = daqp_settings();
  std::vector<int> sense;
  Vec lam;
  bool set_up = false;
  ~DaqpHot() override {
    if (set_up) {
      work.settings = nullptr;  // ours, not DAQP's to free
      free_daqp_workspace(&work);
      free_daqp_ldp(&work);
    }
  }
  bool solve(const Problem &pr, const Record &r, Vec &x) override {
    const Name &nm = pr.names[r.qp];
    const Record &mr = pr.recs[r.mat];
    qp.f = const_cast<double *>(r.f.data());
    qp.bupper = const_cast<double *>(r.bu.data());
    qp.blower = const_cast<double *>(r.bl.data());
    if (!set_up) {
      qp.n = nm.n, qp.m = nm.n + nm.meq + nm.mc, qp.ms = nm.n;
      qp.H = const_cast<double *>(mr.H.data());
      qp.A = const_cast<double *>(mr.A.data());
      sense.assign(qp.m, 0);
      for (int j = 0; j < nm.meq; ++j) sense[nm.n + j] = DAQP_ACTIVE + DAQP_IMMUTABLE;
      qp.sense = sense.data();
      lam.resize(qp.m);
      work.settings = &settings;
      if (setup_daqp(&qp, &work, nullptr) < 0) return false;
      set_up = true;
    } else {
      int mask = DAQP_UPDATE_v + DAQP_UPDATE_d;
      if (r.changed) {
        qp.H = const_cast<double *>(mr.H.data());
        qp.A = const_cast<double *>(mr.A.data());
        qp.sense = work.sense;  // keep the working set (as the Python interface's update does)
        mask += DAQP_UPDATE_Rinv + DAQP_UPDATE_M + DAQP_UPDATE_sense;
      }
      if (daqp_update_ldp(mask, &work, &qp) < 0) return false;
    }
    DAQPResult res{};
    res.x = x.data();
    res.lam = lam.data();
    daqp_solve(&res, &work);
    return res.exitflag > 0;
  }
};

struct DaqpCold : Solver {
  bool solve(const Problem &pr, const Record &r, Vec &x) override {
    const Name &nm = pr.names[r.qp];
    const Record &mr = pr.recs[r.mat];
    DAQPProblem qp{};
    qp.n = nm.n, qp.m = nm.n + nm.meq + nm.mc, qp.ms = nm.n;
    qp.H = const_cast<double *>(mr.H.data());
    qp.A = const_cast<double *>(mr.A.data());
    qp.f = const_cast<double *>(r.f.data());
    qp.bupper = const_cast<double *>(r.bu.data());
    qp.blower = const_cast<double *>(r.bl.data());
    std::vector<int> sense(qp.m, 0);
    for (int j = 0; j < nm.meq; ++j) sense[nm.n + j] = DAQP_ACTIVE + DAQP_IMMUTABLE;
    qp.sense = sense.data();
    Vec lam(qp.m);
    DAQPWorkspace work{};
    DAQPSettings settings = daqp_settings();
    work.settings = &settings;
    if (setup_daqp(&qp, &work, nullptr) < 0) return false;
    DAQPResult res{};
    res.x = x.data();
    res.lam = lam.data();
    daqp_solve(&res, &work);
    work.settings = nullptr;
    free_daqp_workspace(&work);
    free_daqp_ldp(&work);
    return res.exitflag > 0;
  }
};

static qpOASES::Options qpoases_options() {
  qpOASES::Options o;  // the default options
  o.printLevel = qpOASES::PL_NONE;
  return o;
}
static constexpr int QPOASES_NWSR = 10000;

struct QpoasesHot : Solver {
  std::unique_ptr<qpOASES::SQProblem> qp;
  bool solve(const Problem &pr, const Record &r, Vec &x) override {
    const Name &nm = pr.names[r.qp];
    const Record &mr = pr.recs[r.mat];
    int nwsr = QPOASES_NWSR;
    qpOASES::returnValue rv;
    if (!qp) {
      qp = std::make_unique<qpOASES::SQProblem>(nm.n, nm.meq + nm.mc);
      qp->setOptions(qpoases_options());
      rv = qp->init(mr.H.data(), r.f.data(), mr.A.data(), r.lb.data(), r.ub.data(), r.lbA.data(), r.ubA.data(), nwsr);
    } else if (r.changed) {
      rv = qp->hotstart(mr.H.data(), r.f.data(), mr.A.data(), r.lb.data(), r.ub.data(), r.lbA.data(), r.ubA.data(), nwsr);
    } else {
      rv = qp->hotstart(r.f.data(), r.lb.data(), r.ub.data(), r.lbA.data(), r.ubA.data(), nwsr);
    }
    qp->getPrimalSolution(x.data());
    if (rv != qpOASES::SUCCESSFUL_RETURN) {
      qp.reset();  // start afresh next step, as a loop recovering from a failure would
      return false;
    }
    return true;
  }
};

struct QpoasesCold : Solver {
  bool solve(const Problem &pr, const Record &r, Vec &x) override {
    const Name &nm = pr.names[r.qp];
    const Record &mr = pr.recs[r.mat];
    int nwsr = QPOASES_NWSR;
    qpOASES::QProblem qp(nm.n, nm.meq + nm.mc);
    qp.setOptions(qpoases_options());
    auto rv = qp.init(mr.H.data(), r.f.data(), mr.A.data(), r.lb.data(), r.ub.data(), r.lbA.data(), r.ubA.data(), nwsr);
    qp.getPrimalSolution(x.data());
    return rv == qpOASES::SUCCESSFUL_RETURN;
  }
};

static double prox_eps = 1e-9;
static int prox_max_iter = 1000;

template <class O> static O opt_mat(const EMat &m, bool give) { return give && m.rows() > 0 ? O(m) : O(proxsuite::nullopt); }

static void prox_settings(proxsuite::proxqp::dense::QP<double> &qp, bool warm) {
  qp.settings.eps_abs = prox_eps;
  qp.settings.eps_rel = 0;
  qp.settings.verbose = false;
  qp.settings.max_iter = prox_max_iter;
  qp.settings.initial_guess = warm ? proxsuite::proxqp::InitialGuessStatus::WARM_START_WITH_PREVIOUS_RESULT
                                   : proxsuite::proxqp::InitialGuessStatus::NO_INITIAL_GUESS;
}

using PMat = proxsuite::optional<proxsuite::proxqp::dense::MatRef<double>>;
using PVec = proxsuite::optional<proxsuite::proxqp::dense::VecRef<double>>;

static PVec opt_vec(const EVec &v) { return v.size() > 0 ? PVec(v) : PVec(proxsuite::nullopt); }

struct ProxHot : Solver {
  std::unique_ptr<proxsuite::proxqp::dense::QP<double>> qp;
  bool solve(const Problem &pr, const Record &r, Vec &x) override {
    const Name &nm = pr.names[r.qp];
    const Record &mr = pr.recs[r.mat];
    if (!qp) {
      qp = std::make_unique<proxsuite::proxqp::dense::QP<double>>(nm.n, nm.meq, nm.mc, true);
      prox_settings(*qp, true);
      qp->init(PMat(mr.pH), PVec(r.pf), opt_mat<PMat>(mr.pAeq, true), opt_vec(r.pbeq), opt_mat<PMat>(mr.pC, true),
               opt_vec(r.pl), opt_vec(r.pu), PVec(r.plb), PVec(r.pub));
    } else {
      bool c = r.changed;
      qp->update(c ? PMat(mr.pH) : PMat(proxsuite::nullopt), PVec(r.pf), opt_mat<PMat>(mr.pAeq, c), opt_vec(r.pbeq),
                 opt_mat<PMat>(mr.pC, c), opt_vec(r.pl), opt_vec(r.pu), PVec(r.plb), PVec(r.pub));
    }
    qp->solve();
    Eigen::Map<EVec>(x.data(), nm.n) = qp->results.x;
    return qp->results.info.status == proxsuite::proxqp::QPSolverOutput::PROXQP_SOLVED;
  }
};

struct ProxCold : Solver {
  bool solve(const Problem &pr, const Record &r, Vec &x) override {
    const Name &nm = pr.names[r.qp];
    const Record &mr = pr.recs[r.mat];
    proxsuite::proxqp::dense::QP<double> qp(nm.n, nm.meq, nm.mc, true);
    prox_settings(qp, false);
    qp.init(PMat(mr.pH), PVec(r.pf), opt_mat<PMat>(mr.pAeq, true), opt_vec(r.pbeq), opt_mat<PMat>(mr.pC, true),
            opt_vec(r.pl), opt_vec(r.pu), PVec(r.plb), PVec(r.pub));
    qp.solve();
    Eigen::Map<EVec>(x.data(), nm.n) = qp.results.x;
    return qp.results.info.status == proxsuite::proxqp::QPSolverOutput::PROXQP_SOLVED;
  }
};

// ---------------------------------------------------------------- DAQP's hierarchical mode
//
// HIMPC's level chain as one hierarchical QP (DAQP's `daqp_hiqp`: the constraints come in levels;
// level 0 is hard, and each level below minimises the least-squares violation of its (soft)
// constraints without increasing those of the levels above; a level's constraints are hard for
// the levels below it, its equalities and, after its proximal iterations converged, its violated
// and nonzero-multiplier constraints held at the values it reached). Level i of HIMPC is
//   U*_i = argmin 1/2 U'H_iU + f_i'U  s.t.  lb <= U <= ub,  l_i <= C U <= u_i,
//          Aeq_i U = Aeq_i U*_{i-1}   (the priority equalities (4.33g); none for i = 1),
// and H_i carries the level's input regularisation as well as its task rows. The level's cost is
// a least-squares term: 1/2 U'H_iU + f_i'U = ||L_i U - b_i||^2 - const with L_i'L_i = H_i/2
// (Cholesky) and b_i = -1/2 L_i^{-T} f_i. But a DAQP level holds *all* of its rows at their
// optimum for the levels below, and the regularisation rows would then fix U there, whereas HIMPC
// keeps only the task rows of the levels above (Aeq_i). So the chain is stacked: one copy U_i of
// the variables per level, x = [U_1; ...; U_r], in the levels
//   0 (hard):  lb <= U_1 <= ub (DAQP's simple bounds), l_1 <= C U_1 <= u_1, and
//              Aeq_i (U_i - U_{i-1}) = 0 for i = 2 .. r (equalities);
//   1:         L_1 U_1 = b_1;
//   then for i = 2 .. r, two levels:
//              lb <= U_i <= ub and l_i <= C U_i <= u_i (as rows; all can hold, U_i = U_{i-1} does);
//              Q_i'L_i U_i = Q_i'b_i, with Z_i a basis of null(Aeq_i) and L_i Z_i = Q_i R_i (thin
//              QR): the rows of L_i U_i = b_i that (4.33g) leaves free, whose least squares is
//              ||L_i U_i - b_i||^2 less a constant where Aeq_i U_i is fixed (padded with zero rows
//              to n, so that the sizes stay those of the first step).
// Level 1 fixes U_1 = U*_1 (its least squares is strictly convex), and the cost level of U_i then
// minimises HIMPC's cost of level i over U_i within its limits and Aeq_i U_i = Aeq_i U*_{i-1}:
// the same problems, in one call (with the same solutions in exact arithmetic; what DAQP returns
// does not always reach them, and those QPs are counted as mismatched). Why not simpler: with the limits of every copy in level 0,
// DAQP froze limits of U_2, U_3 that were active with a (degenerate) nonzero multiplier at level
// 1; with L_i uncompressed, its rows that (4.33g) makes dependent were not all recognised as such
// (DAQP's relative test 1e-10) and fixed U_3's freedom. H = blockdiag(H_1 .. H_r), f = 0: only the
// metric of DAQP's LDP, whose term the proximal iterations of each level remove; in it the rows
// of L_i are orthonormal/sqrt(2), so DAQP's uniform slack weight (on normalised rows) weighs
// them as the least squares above (with H = NULL the rows would need individual weights, and
// with them DAQP's least-distance problem cycled on rt4).
//
// The file's QPs must be the chain himpc_level1 .. himpc_level<r> (same n and C, meq growing) with
// every level in every step; the rows are formed when the file is read (not timed; their time,
// the Cholesky factors, SVDs of Aeq_i and QRs, is reported separately as `rows_us`).

// Rank of Aeq_k: its singular values above this times the largest (DAQP's own test for an
// eliminated row implied by the ones before it is 1e-10 relative, DAQP_HQ_DEPENDENT).
static constexpr double HIQP_RANK_TOL = 1e-10;

struct Chain {
  int r = 0, nv = 0, nt = 0, mc = 0, ms = 0, mg = 0, m = 0;  // levels, variables per level, all; rows
  std::vector<int> break_points;
  std::vector<int> sense0;           // initial sense (the coupling rows are equalities)
  std::vector<Vec> H, A, bu, bl;     // per step: blockdiag(H_i), general rows (row-major, mg x nt), bounds (m)
  std::vector<double> rows_us;       // per step: forming L_i, b_i of all levels
  std::string error;                 // why the file is not a chain (empty if it is)
};

static Chain make_chain(const Problem &pr) {
  Chain ch;
  int r = (int)pr.names.size();
  if (r < 2) {
    ch.error = "fewer than 2 QP names";
    return ch;
  }
  for (int k = 0; k < r; ++k) {
    const Name &nm = pr.names[k];
    if (nm.name != "himpc_level" + std::to_string(k + 1)) {
      ch.error = "QP " + nm.name + " is not level " + std::to_string(k + 1) + " of a HIMPC chain";
      return ch;
    }
    if (nm.n != pr.names[0].n || nm.mc != pr.names[0].mc || (k == 0 ? nm.meq != 0 : nm.meq <= pr.names[k - 1].meq)) {
      ch.error = nm.name + ": sizes are not those of a chain";
      return ch;
    }
  }
  for (auto [b, e] : pr.steps) {
    bool full = e - b == (size_t)r;
    for (size_t i = b; full && i < e; ++i) full = pr.recs[i].qp == (int)(i - b);
    if (!full) {
      ch.error = "step " + std::to_string(pr.recs[b].step) + " does not have every level once";
      return ch;
    }
  }
  const int nv = pr.names[0].n, mc = pr.names[0].mc, nt = r * nv;
  int meq_sum = 0;
  for (int k = 1; k < r; ++k) meq_sum += pr.names[k].meq;
  ch.r = r, ch.nv = nv, ch.nt = nt, ch.mc = mc, ch.ms = nv;
  ch.mg = mc + meq_sum + nv + (r - 1) * (nv + mc + nv);
  ch.m = ch.ms + ch.mg;
  ch.break_points.push_back(nv + mc + meq_sum);
  ch.break_points.push_back(ch.break_points.back() + nv);
  for (int k = 1; k < r; ++k) {
    ch.break_points.push_back(ch.break_points.back() + nv + mc);
    ch.break_points.push_back(ch.break_points.back() + nv);
  }
  ch.sense0.assign(ch.m, 0);
  for (int j = 0; j < meq_sum; ++j) ch.sense0[nv + mc + j] = DAQP_ACTIVE + DAQP_IMMUTABLE;
  for (auto [b, e] : pr.steps) {
    Vec H((size_t)nt * nt, 0.0), A((size_t)ch.mg * nt, 0.0), bu(ch.m), bl(ch.m);
    int row = 0;  // general row; constraint nv + row
    auto bounds_of = [&](int k, bool simple) {  // lb <= U_k <= ub
      const Record &rec = pr.recs[b + k];
      for (int j = 0; j < nv; ++j) {
        int c = simple ? j : nv + row;
        if (!simple) A[(size_t)row * nt + k * nv + j] = 1.0, ++row;
        bu[c] = rec.bu[j], bl[c] = rec.bl[j];
      }
    };
    auto rows_of = [&](int k) {  // l_k <= C U_k <= u_k
      const Record &rec = pr.recs[b + k];
      const Record &mr = pr.recs[rec.mat];
      int meq = pr.names[k].meq;
      for (int i = 0; i < mc; ++i, ++row) {
        for (int j = 0; j < nv; ++j) A[(size_t)row * nt + k * nv + j] = mr.A[(size_t)(meq + i) * nv + j];
        bu[nv + row] = rec.bu[nv + meq + i], bl[nv + row] = rec.bl[nv + meq + i];
      }
    };
    double forming_us = 0;
    auto cost_of = [&](int k) -> bool {  // L_k U_k = b_k, L_k'L_k = H_k/2, b_k = -1/2 L_k^{-T} f_k
      auto t0 = Clock::now();
      const Record &rec = pr.recs[b + k];
      const Record &mr = pr.recs[rec.mat];
      EMat h = Eigen::Map<const Eigen::Matrix<double, -1, -1, Eigen::RowMajor>>(mr.H.data(), nv, nv);
      for (int i = 0; i < nv; ++i)
        for (int j = 0; j < nv; ++j) H[(size_t)(k * nv + i) * nt + k * nv + j] = mr.H[(size_t)i * nv + j];
      Eigen::LLT<EMat> llt(0.5 * h);  // lower G, G G' = H/2; L = G'
      if (llt.info() != Eigen::Success) {
        ch.error = "H of " + pr.names[k].name + " at step " + std::to_string(rec.step) + " is not positive definite";
        return false;
      }
      EMat lk = EMat(llt.matrixL()).transpose();  // L_k (upper)
      EVec bk = -0.5 * llt.matrixL().solve(rec.pf);
      int meq = pr.names[k].meq, p = nv;
      if (meq > 0) {
        // Compressed to the directions that (4.33g) leaves free: Z = a basis of null(Aeq_k),
        // L_k Z = Q1 R; the rows Q1'L_k U_k = Q1'b_k (rank(L_k Z) of them) have the same least
        // squares as L_k U_k = b_k, up to a constant, wherever Aeq_k U_k is fixed.
        EMat aeq = Eigen::Map<const Eigen::Matrix<double, -1, -1, Eigen::RowMajor>>(mr.A.data(), meq, nv);
        Eigen::JacobiSVD<EMat> svd(aeq, Eigen::ComputeFullV);
        const auto &sv = svd.singularValues();
        int rank = 0;
        for (int i = 0; i < sv.size(); ++i) rank += sv[i] > 0 && sv[i] > HIQP_RANK_TOL * sv[0];
        p = nv - rank;
        EMat z = svd.matrixV().rightCols(p);
        Eigen::HouseholderQR<EMat> qr(lk * z);
        EMat q1 = qr.householderQ() * EMat::Identity(nv, p);
        lk = (q1.transpose() * lk).eval();
        bk = (q1.transpose() * bk).eval();
      }
      for (int i = 0; i < nv; ++i, ++row) {  // (rows past p are zero, bounds 0)
        for (int j = 0; j < nv; ++j) A[(size_t)row * nt + k * nv + j] = i < p ? lk(i, j) : 0.0;
        bu[nv + row] = bl[nv + row] = i < p ? bk[i] : 0.0;
      }
      forming_us += std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
      return true;
    };
    bounds_of(0, true);
    rows_of(0);
    for (int k = 1; k < r; ++k) {  // Aeq_k (U_k - U_{k-1}) = 0
      const Record &mr = pr.recs[pr.recs[b + k].mat];
      for (int i = 0; i < pr.names[k].meq; ++i, ++row) {
        for (int j = 0; j < nv; ++j) {
          double a = mr.A[(size_t)i * nv + j];
          A[(size_t)row * nt + k * nv + j] = a;
          A[(size_t)row * nt + (k - 1) * nv + j] = -a;
        }
        bu[nv + row] = bl[nv + row] = 0.0;
      }
    }
    if (!cost_of(0)) return ch;
    for (int k = 1; k < r; ++k) {
      bounds_of(k, false);
      rows_of(k);
      if (!cost_of(k)) return ch;
    }
    if (row != ch.mg) {
      ch.error = "internal: rows laid out wrong";
      return ch;
    }
    ch.rows_us.push_back(forming_us);
    ch.H.push_back(std::move(H));
    ch.A.push_back(std::move(A));
    ch.bu.push_back(std::move(bu));
    ch.bl.push_back(std::move(bl));
  }
  return ch;
}

static double daqp_hiqp_rho_soft = -1;  // --daqp-hiqp-rho-soft (< 0: DAQP's default)
static DAQPSettings daqp_hiqp_settings() {
  DAQPSettings s = daqp_settings();
  if (daqp_hiqp_rho_soft > 0) s.rho_soft = daqp_hiqp_rho_soft;
  return s;
}

static bool daqp_hiqp_ok(int exitflag) { return exitflag == DAQP_EXIT_OPTIMAL || exitflag == DAQP_EXIT_SOFT_OPTIMAL; }

// hot: one workspace; each step updates the rows and bounds (keeping the working set as sense)
// and solves from the previous working set. cold: setup + solve + free every step.
struct DaqpHiqp : StepSolver {
  const Chain &ch;
  bool hot;
  DAQPProblem qp{};
  DAQPWorkspace work{};
  DAQPSettings settings = daqp_hiqp_settings();
  std::vector<int> sense, bp;
  Vec x, lam;
  bool set_up = false;
  size_t step = 0;
  DaqpHiqp(const Chain &c, bool h) : ch(c), hot(h), x(c.nt), lam(c.m) {}
  ~DaqpHiqp() override { release(); }
  void release() {
    if (set_up) {
      work.settings = nullptr;  // ours, not DAQP's to free
      free_daqp_workspace(&work);
      free_daqp_ldp(&work);
      work = DAQPWorkspace{};
      set_up = false;
    }
  }
  int setup(size_t s) {
    qp = DAQPProblem{};
    qp.n = ch.nt, qp.m = ch.m, qp.ms = ch.ms;
    qp.H = const_cast<double *>(ch.H[s].data()), qp.f = nullptr;
    qp.A = const_cast<double *>(ch.A[s].data());
    qp.bupper = const_cast<double *>(ch.bu[s].data());
    qp.blower = const_cast<double *>(ch.bl[s].data());
    sense = ch.sense0;
    qp.sense = sense.data();
    bp = ch.break_points;
    qp.break_points = bp.data();
    qp.nh = (int)bp.size();
    work.settings = &settings;
    int flag = setup_daqp(&qp, &work, nullptr);
    if (flag < 0) return flag;
    set_up = true;
    return 1;
  }
  void solve_step(const Problem &pr, size_t b, size_t e, std::vector<Vec> &xs, std::vector<char> &ok) override {
    size_t s = step++;
    int flag;
    if (!hot || !set_up) {
      release();
      flag = setup(s);
    } else {
      qp.H = const_cast<double *>(ch.H[s].data());
      qp.A = const_cast<double *>(ch.A[s].data());
      qp.bupper = const_cast<double *>(ch.bu[s].data());
      qp.blower = const_cast<double *>(ch.bl[s].data());
      qp.sense = work.sense;  // keep the working set
      flag = daqp_update_ldp(DAQP_UPDATE_Rinv + DAQP_UPDATE_M + DAQP_UPDATE_d + DAQP_UPDATE_sense, &work, &qp);
    }
    if (flag >= 0) {
      DAQPResult res{};
      res.x = x.data();
      res.lam = lam.data();
      daqp_solve(&res, &work);
      flag = res.exitflag;
    }
    bool good = flag >= 0 && daqp_hiqp_ok(flag);
    for (size_t i = b; i < e; ++i) {
      int k = pr.recs[i].qp;
      std::copy(x.begin() + (size_t)k * ch.nv, x.begin() + (size_t)(k + 1) * ch.nv, xs[k].begin());
      ok[i] = good;
    }
    if (!hot) release();
    else if (!good) release();  // start afresh next step, as a loop recovering from a failure would
  }
};

// ---------------------------------------------------------------- the loop

static double pct(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  size_t i = (size_t)std::ceil(p / 100.0 * v.size());
  return v[i == 0 ? 0 : std::min(i - 1, v.size() - 1)];
}

// One Solver per QP name, each solving its record of the step.
struct PerQp : StepSolver {
  std::vector<std::unique_ptr<Solver>> solvers;
  template <class Make> PerQp(size_t nqp, Make make) : solvers(nqp) {
    for (auto &s : solvers) s = make();
  }
  void solve_step(const Problem &pr, size_t b, size_t e, std::vector<Vec> &xs, std::vector<char> &ok) override {
    for (size_t i = b; i < e; ++i) {
      const Record &r = pr.recs[i];
      ok[i] = solvers[r.qp]->solve(pr, r, xs[r.qp]);
    }
  }
};

// A solved QP whose x differs from tdectl's by more than this (any entry) counts as mismatched.
static double mismatch_tol = 1e-6;  // --mismatch-tol

static void print_json_string(const std::string &s) {
  std::printf("\"");
  for (char c : s) {
    if (c == '"' || c == '\\') std::printf("\\%c", c);
    else std::printf("%c", c);
  }
  std::printf("\"");
}

// Times every step, compares each solution with tdectl's (overall and per QP name) and prints
// one JSON line; `extra` is appended to it (a JSON fragment starting with ", " or empty).
template <class MakeStepSolver>
static void bench_steps(const Problem &pr, const char *solver, const char *mode, int reps, MakeStepSolver make,
                        const std::string &extra = "") {
  std::vector<double> times;
  times.reserve(pr.steps.size() * reps);
  double max_dx = 0;
  size_t failed = 0, compared = 0, worst = 0;
  size_t nqp = pr.names.size();
  std::vector<double> max_dx_qp(nqp, 0.0);
  std::vector<size_t> failed_qp(nqp, 0), mismatched_qp(nqp, 0);
  size_t mismatched = 0;
  std::vector<Vec> xs(nqp);
  for (size_t k = 0; k < nqp; ++k) xs[k].assign(pr.names[k].n, 0.0);
  std::vector<char> ok(pr.recs.size());
  for (int rep = 0; rep < reps; ++rep) {
    std::unique_ptr<StepSolver> s = make();
    for (auto [b, e] : pr.steps) {
      auto t0 = Clock::now();
      s->solve_step(pr, b, e, xs, ok);
      auto t1 = Clock::now();
      times.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      if (rep == 0) {
        for (size_t i = b; i < e; ++i) {
          const Record &r = pr.recs[i];
          if (!ok[i]) ++failed, ++failed_qp[r.qp];
          if (!r.solved || !ok[i]) continue;
          ++compared;
          double dq = 0;
          for (int j = 0; j < pr.names[r.qp].n; ++j) {
            double d = std::abs(xs[r.qp][j] - r.x[j]);
            if (!(d <= max_dx)) max_dx = d, worst = i;  // (a NaN counts as the worst)
            if (!(d <= max_dx_qp[r.qp])) max_dx_qp[r.qp] = d;
            if (!(d <= dq)) dq = d;
          }
          if (!(dq <= mismatch_tol)) ++mismatched, ++mismatched_qp[r.qp];

        }
      }
    }
  }
  std::printf(
      "{\"solver\": \"%s\", \"mode\": \"%s\", \"steps\": %zu, \"reps\": %d, \"qps\": %zu, \"failed\": %zu, "
      "\"compared\": %zu, \"mismatched\": %zu, \"mismatch_tol\": %.1e, \"max_abs_dx\": %.3e, \"worst_step\": %d, \"worst_qp\": \"%s\", \"step_time_us\": {\"p50\": %.3f, \"p99\": %.3f, \"p999\": %.3f, "
      "\"max\": %.3f}, \"per_qp\": {",
      solver, mode, pr.steps.size(), reps, pr.recs.size(), failed, compared, mismatched, mismatch_tol, max_dx, pr.recs[worst].step,
      pr.names[pr.recs[worst].qp].name.c_str(), pct(times, 50), pct(times, 99),
      pct(times, 99.9), pct(times, 100));
  for (size_t k = 0; k < nqp; ++k) {
    if (k) std::printf(", ");
    print_json_string(pr.names[k].name);
    std::printf(": {\"max_abs_dx\": %.3e, \"failed\": %zu, \"mismatched\": %zu}", max_dx_qp[k], failed_qp[k], mismatched_qp[k]);
  }
  std::printf("}%s}\n", extra.c_str());
  std::fflush(stdout);
}

template <class MakeSolver> static void bench(const Problem &pr, const char *solver, const char *mode, int reps, MakeSolver make) {
  size_t nqp = pr.names.size();
  bench_steps(pr, solver, mode, reps, [&] { return std::make_unique<PerQp>(nqp, make); });
}

int main(int argc, char **argv) {
  if (argc < 2) {
    std::cerr << "usage: qp_bench FILE [--reps R] [--only SOLVER] [--daqp-primal-tol T] [--prox-eps E] "
                 "[--prox-max-iter K] [--hierarchy 1]\n";
    return 2;
  }
  std::string path = argv[1], only;
  int reps = 5;
  bool chain = false;
  for (int i = 2; i + 1 < argc; i += 2) {
    std::string a = argv[i];
    if (a == "--reps") reps = std::atoi(argv[i + 1]);
    else if (a == "--only") only = argv[i + 1];
    else if (a == "--prox-eps") prox_eps = std::atof(argv[i + 1]);
    else if (a == "--daqp-primal-tol") daqp_primal_tol = std::atof(argv[i + 1]);
    else if (a == "--prox-max-iter") prox_max_iter = std::atoi(argv[i + 1]);
    else if (a == "--mismatch-tol") mismatch_tol = std::atof(argv[i + 1]);
    else if (a == "--daqp-hiqp-rho-soft") daqp_hiqp_rho_soft = std::atof(argv[i + 1]);
    else if (a == "--hierarchy") chain = std::string(argv[i + 1]) == "1";
    else {
      std::cerr << "unknown argument " << a << "\n";
      return 2;
    }
  }
  Problem pr = read_problem(path);
  auto want = [&](const char *s) { return only.empty() || only == s; };
  if (want("daqp")) {
    bench(pr, "daqp", "hot", reps, [] { return std::make_unique<DaqpHot>(); });
    bench(pr, "daqp", "cold", reps, [] { return std::make_unique<DaqpCold>(); });
  }
  if (chain && want("daqp-hiqp")) {
    Chain ch = make_chain(pr);
    if (!ch.error.empty()) {
      std::printf("{\"solver\": \"daqp-hiqp\", \"skipped\": ");
      print_json_string(ch.error);
      std::printf("}\n");
    } else {
      char extra[200];
      std::snprintf(extra, sizeof extra, ", \"levels\": %d, \"variables\": %d, \"rows\": %d, \"rows_us\": {\"p50\": %.3f, \"p99\": %.3f}",
                    ch.r, ch.nt, ch.mg, pct(ch.rows_us, 50), pct(ch.rows_us, 99));
      bench_steps(pr, "daqp-hiqp", "hot", reps, [&] { return std::make_unique<DaqpHiqp>(ch, true); }, extra);
      bench_steps(pr, "daqp-hiqp", "cold", reps, [&] { return std::make_unique<DaqpHiqp>(ch, false); }, extra);
    }
  }
  if (want("qpoases")) {
    bench(pr, "qpoases", "hot", reps, [] { return std::make_unique<QpoasesHot>(); });
    bench(pr, "qpoases", "cold", reps, [] { return std::make_unique<QpoasesCold>(); });
  }
  if (want("proxsuite")) {
    bench(pr, "proxsuite", "hot", reps, [] { return std::make_unique<ProxHot>(); });
    bench(pr, "proxsuite", "cold", reps, [] { return std::make_unique<ProxCold>(); });
  }
  return 0;
}
