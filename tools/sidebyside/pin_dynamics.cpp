// Pinocchio's RNEA, CRBA, ABA and frame Jacobian over a file of states: the C++ side of the
// dynamics comparison (the Rust side is crates/model/examples/time_dynamics.rs, with the same
// arguments, the same states file and the same loop). Built and run by tools/sidebyside/run.sh.
//
//   pin_dynamics --urdf FILE --frame NAME --states FILE [--lock JOINT=VALUE]... [--reps R]
//                [--values FILE]
//
// Prints one JSON object: the movable joints in order and, per function, ns per call (min and
// median over R passes over all states). --values writes RNEA's tau, CRBA's M (full symmetric:
// Pinocchio fills the upper triangle, the lower is copied here, outside the timed loop), ABA's
// qdd and the 6 x n LOCAL_WORLD_ALIGNED frame Jacobian per state, as the Rust side does.
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

namespace pin = pinocchio;
using Vec = Eigen::VectorXd;

struct State {
  Vec q, v, a, tau;
};

template <class T> static inline void keep(T const &value) { asm volatile("" : : "g"(&value) : "memory"); }

template <class F> static std::pair<double, double> time_it(int reps, const std::vector<State> &states, F f) {
  for (const auto &s : states) f(s);  // warm-up pass
  std::vector<double> per_call;
  for (int r = 0; r < reps; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    for (const auto &s : states) f(s);
    auto t1 = std::chrono::steady_clock::now();
    per_call.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / states.size());
  }
  std::sort(per_call.begin(), per_call.end());
  return {per_call[0], per_call[reps / 2]};
}

int main(int argc, char **argv) {
  std::string urdf, frame, states_path, values_path;
  std::vector<std::pair<std::string, double>> locks;
  int reps = 20;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--urdf") urdf = next();
    else if (a == "--frame") frame = next();
    else if (a == "--states") states_path = next();
    else if (a == "--values") values_path = next();
    else if (a == "--reps") reps = std::stoi(next());
    else if (a == "--lock") {
      std::string v = next();
      auto eq = v.find('=');
      locks.emplace_back(v.substr(0, eq), std::stod(v.substr(eq + 1)));
    } else {
      std::cerr << "unknown argument " << a << "\n";
      return 2;
    }
  }
  pin::Model full;
  pin::urdf::buildModel(urdf, full);
  pin::Model model = full;
  if (!locks.empty()) {
    std::vector<pin::JointIndex> ids;
    Vec qref = pin::neutral(full);
    for (auto &[name, q] : locks) {
      if (!full.existJointName(name)) {
        std::cerr << "no joint " << name << "\n";
        return 2;
      }
      auto id = full.getJointId(name);
      ids.push_back(id);
      qref[full.joints[id].idx_q()] = q;
    }
    model = pin::buildReducedModel(full, ids, qref);
  }
  if (model.nq != model.nv) {
    std::cerr << "nq != nv (continuous joints are not handled here)\n";
    return 2;
  }
  if (!model.existFrame(frame)) {
    std::cerr << "no frame " << frame << "\n";
    return 2;
  }
  const auto fid = model.getFrameId(frame);
  const int n = model.nv;

  std::ifstream in(states_path);
  int nf = 0, count = 0;
  in >> nf >> count;
  if (nf != n) {
    std::cerr << states_path << ": states of " << nf << " joints, the model has " << n << "\n";
    return 2;
  }
  std::vector<State> states(count);
  for (auto &s : states) {
    for (Vec *p : {&s.q, &s.v, &s.a, &s.tau}) {
      p->resize(n);
      for (int k = 0; k < n; ++k) in >> (*p)[k];
    }
  }
  if (!in) {
    std::cerr << states_path << ": ends early\n";
    return 2;
  }

  pin::Data data(model);
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, n);

  if (!values_path.empty()) {
    FILE *out = std::fopen(values_path.c_str(), "w");
    auto line = [&](auto const &m, bool rowmajor_matrix) {
      bool first = true;
      if (rowmajor_matrix) {
        for (int r = 0; r < m.rows(); ++r)
          for (int c = 0; c < m.cols(); ++c) std::fprintf(out, first ? "%.17e" : " %.17e", m(r, c)), first = false;
      } else {
        for (int k = 0; k < m.size(); ++k) std::fprintf(out, first ? "%.17e" : " %.17e", m(k)), first = false;
      }
      std::fprintf(out, "\n");
    };
    for (const auto &s : states) {
      line(pin::rnea(model, data, s.q, s.v, s.a), false);
      pin::crba(model, data, s.q);
      Eigen::MatrixXd M = data.M;
      M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
      line(M, true);
      line(pin::aba(model, data, s.q, s.v, s.tau), false);
      J.setZero();
      pin::computeFrameJacobian(model, data, s.q, fid, pin::LOCAL_WORLD_ALIGNED, J);
      line(J, true);
    }
    std::fclose(out);
  }

  auto rnea_t = time_it(reps, states, [&](const State &s) { keep(pin::rnea(model, data, s.q, s.v, s.a)); });
  auto crba_t = time_it(reps, states, [&](const State &s) { keep(pin::crba(model, data, s.q)); });
  auto aba_t = time_it(reps, states, [&](const State &s) { keep(pin::aba(model, data, s.q, s.v, s.tau)); });
  auto jac_t = time_it(reps, states, [&](const State &s) {
    pin::computeFrameJacobian(model, data, s.q, fid, pin::LOCAL_WORLD_ALIGNED, J);
    keep(J);
  });
  // The same two algorithms in Pinocchio's other convention (Convention::WORLD: spatial
  // quantities in the world frame); the default above is Convention::LOCAL. Checked to give the
  // same M and qdd.
  double world_diff = 0;
  for (const auto &s : states) {
    Eigen::MatrixXd M = pin::crba(model, data, s.q);
    Vec qdd = pin::aba(model, data, s.q, s.v, s.tau);
    Eigen::MatrixXd Mw = pin::crba(model, data, s.q, pin::Convention::WORLD);
    Vec qddw = pin::aba(model, data, s.q, s.v, s.tau, pin::Convention::WORLD);
    world_diff = std::max({world_diff, (M - Mw).triangularView<Eigen::Upper>().toDenseMatrix().cwiseAbs().maxCoeff(),
                           (qdd - qddw).cwiseAbs().maxCoeff()});
  }
  auto crba_w = time_it(reps, states, [&](const State &s) { keep(pin::crba(model, data, s.q, pin::Convention::WORLD)); });
  auto aba_w =
      time_it(reps, states, [&](const State &s) { keep(pin::aba(model, data, s.q, s.v, s.tau, pin::Convention::WORLD)); });

  std::printf("{\"nv\": %d, \"states\": %d, \"reps\": %d, \"joints\": [", n, count, reps);
  for (pin::JointIndex j = 1; j < (pin::JointIndex)model.njoints; ++j)
    std::printf("%s\"%s\"", j == 1 ? "" : ", ", model.names[j].c_str());
  auto entry = [](const char *name, std::pair<double, double> t, bool last) {
    std::printf("\"%s\": {\"min\": %.2f, \"median\": %.2f}%s", name, t.first, t.second, last ? "" : ", ");
  };
  std::printf("], \"ns_per_call\": {");
  entry("rnea", rnea_t, false);
  entry("crba", crba_t, false);
  entry("aba", aba_t, false);
  entry("frame_jacobian", jac_t, false);
  entry("crba_world", crba_w, false);
  entry("aba_world", aba_w, true);
  std::printf("}, \"world_vs_local_max_abs_diff\": %.3e}\n", world_diff);
  return 0;
}
