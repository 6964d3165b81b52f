// Replays the QPs that `tdectl run --dump-qp` wrote (converted by sidebyside.py into a flat
// text file) in DAQP (C library, built from its PyPI sdist), qpOASES and proxsuite (dense), hot
// (one solver per QP name, updated with each step's data and warm-started from the previous
// step, as a 1 kHz loop would) and cold (set up and solved from scratch every step).
// Built and run by tools/sidebyside/run.sh; the problem is
//   min 1/2 x'Hx + f'x  s.t.  Aeq x = beq,  l <= C x <= u,  lb <= x <= ub.
//
//   qp_bench FILE --reps R [--only daqp|qpoases|proxsuite] [--daqp-primal-tol T] [--prox-eps E]
//            [--prox-max-iter K]
//
// proxsuite runs with eps_abs = E (default 1e-9), eps_rel = 0 and at most K (default 1000)
// iterations; qpOASES with its default options; DAQP with its default settings but primal_tol
// (--daqp-primal-tol, default 1e-10 as tdectl's).
//
// Prints one JSON object per solver and mode: the time of one controller step (all of that
// step's QPs, e.g. one per joint for IMPC, all levels for HIMPC) in µs, p50/p99/p99.9/max over
// all steps of all R repetitions, and the largest |x - x_tdectl| over the steps tdectl solved.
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

// ---------------------------------------------------------------- the loop

static double pct(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  size_t i = (size_t)std::ceil(p / 100.0 * v.size());
  return v[i == 0 ? 0 : std::min(i - 1, v.size() - 1)];
}

template <class MakeSolver> static void bench(const Problem &pr, const char *solver, const char *mode, int reps, MakeSolver make) {
  std::vector<double> times;
  times.reserve(pr.steps.size() * reps);
  double max_dx = 0;
  size_t failed = 0, compared = 0, worst = 0;
  size_t nqp = pr.names.size();
  std::vector<Vec> xs(nqp);
  for (size_t k = 0; k < nqp; ++k) xs[k].assign(pr.names[k].n, 0.0);
  std::vector<char> ok(pr.recs.size());
  for (int rep = 0; rep < reps; ++rep) {
    std::vector<std::unique_ptr<Solver>> solvers(nqp);
    for (auto &s : solvers) s = make();
    for (auto [b, e] : pr.steps) {
      auto t0 = Clock::now();
      for (size_t i = b; i < e; ++i) {
        const Record &r = pr.recs[i];
        ok[i] = solvers[r.qp]->solve(pr, r, xs[r.qp]);
      }
      auto t1 = Clock::now();
      times.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      if (rep == 0) {
        for (size_t i = b; i < e; ++i) {
          const Record &r = pr.recs[i];
          if (!ok[i]) ++failed;
          if (!r.solved || !ok[i]) continue;
          ++compared;
          for (int j = 0; j < pr.names[r.qp].n; ++j) {
            double d = std::abs(xs[r.qp][j] - r.x[j]);
            if (d > max_dx) max_dx = d, worst = i;
          }
        }
      }
    }
  }
  std::printf(
      "{\"solver\": \"%s\", \"mode\": \"%s\", \"steps\": %zu, \"reps\": %d, \"qps\": %zu, \"failed\": %zu, "
      "\"compared\": %zu, \"max_abs_dx\": %.3e, \"worst_step\": %d, \"worst_qp\": \"%s\", \"step_time_us\": {\"p50\": %.3f, \"p99\": %.3f, \"p999\": %.3f, "
      "\"max\": %.3f}}\n",
      solver, mode, pr.steps.size(), reps, pr.recs.size(), failed, compared, max_dx, pr.recs[worst].step,
      pr.names[pr.recs[worst].qp].name.c_str(), pct(times, 50), pct(times, 99),
      pct(times, 99.9), pct(times, 100));
  std::fflush(stdout);
}

int main(int argc, char **argv) {
  if (argc < 2) {
    std::cerr << "usage: qp_bench FILE [--reps R] [--only SOLVER] [--daqp-primal-tol T] [--prox-eps E] "
                 "[--prox-max-iter K]\n";
    return 2;
  }
  std::string path = argv[1], only;
  int reps = 5;
  for (int i = 2; i + 1 < argc; i += 2) {
    std::string a = argv[i];
    if (a == "--reps") reps = std::atoi(argv[i + 1]);
    else if (a == "--only") only = argv[i + 1];
    else if (a == "--prox-eps") prox_eps = std::atof(argv[i + 1]);
    else if (a == "--daqp-primal-tol") daqp_primal_tol = std::atof(argv[i + 1]);
    else if (a == "--prox-max-iter") prox_max_iter = std::atoi(argv[i + 1]);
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
