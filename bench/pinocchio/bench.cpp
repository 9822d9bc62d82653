// Pinocchio's side of issue 13's table: FK + TCP Jacobian, RNEA, CRBA and ABA of our Panda URDF
// (datasets/robots/panda.urdf, fingers locked at half our opening as in our model) on the
// 1,000 shared states of model/benches/support/states.rs.
//
// Method: each work item runs `kReps` repetitions; one repetition times (steady_clock) `passes`
// sweeps over the 1,000 states, one call per state, with `passes` chosen so that a repetition
// lasts >= 20 ms; its figure is the elapsed time divided by the number of calls. After 3 warm-up
// repetitions, the program prints per item the median over the repetitions (the figure the
// report uses), the minimum and the maximum, in ns per call, one JSON object per line.
// Pinocchio is used header-only (no PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION), so its algorithms
// are compiled with this program's flags (see build).
//
// usage: bench URDF                      time Pinocchio on the URDF's model
//        bench --save-model URDF FILE    write the reduced model (boost text archive) and exit
//        bench --load-model FILE         time Pinocchio on a model saved by --save-model
// The -march=native build loads the model saved by the baseline one: the wheel's URDF parser is
// compiled for the x86-64 baseline, and a Model built by it and destroyed by AVX code crashes
// (Eigen's layout differs), so that build calls nothing of the wheel's libraries.

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#ifndef GRASPCUE_NO_URDF
#include <pinocchio/parsers/urdf.hpp>
#endif
#include <pinocchio/serialization.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "states.hpp"

namespace pin = pinocchio;

namespace {

constexpr int kReps = 41;
constexpr int kWarmup = 3;
constexpr double kMinRepSecs = 0.02;

volatile double g_sink = 0.0;

struct Result {
  double median_ns, min_ns, max_ns;
  long calls_per_rep;
};

// One call per state per pass: f(k) for k in 0..n.
template <class F>
Result time_it(std::size_t n, F&& f) {
  using clock = std::chrono::steady_clock;
  auto sweep = [&](long passes) {
    double acc = 0.0;
    auto t0 = clock::now();
    for (long p = 0; p < passes; ++p)
      for (std::size_t k = 0; k < n; ++k) acc += f(k);
    auto t1 = clock::now();
    g_sink = g_sink + acc;
    return std::chrono::duration<double>(t1 - t0).count();
  };
  long passes = 1;
  while (sweep(passes) < kMinRepSecs) passes *= 2;
  for (int i = 0; i < kWarmup; ++i) sweep(passes);
  std::vector<double> ns;
  for (int i = 0; i < kReps; ++i) ns.push_back(sweep(passes) * 1e9 / double(passes * long(n)));
  std::sort(ns.begin(), ns.end());
  return {ns[ns.size() / 2], ns.front(), ns.back(), passes * long(n)};
}

void report(const char* name, const char* what, const Result& r) {
  std::printf(
      "{\"name\": \"%s\", \"what\": \"%s\", \"median_ns\": %.2f, \"min_ns\": %.2f, "
      "\"max_ns\": %.2f, \"reps\": %d, \"calls_per_rep\": %ld}\n",
      name, what, r.median_ns, r.min_ns, r.max_ns, kReps, r.calls_per_rep);
  std::fflush(stdout);
}

}  // namespace

#ifndef GRASPCUE_NO_URDF
// The URDF's model with the fingers locked at half our opening (Model::finger_opening_m / 2).
bool reduced_from_urdf(const char* urdf, pin::Model& model) {
  pin::Model full;
  try {
    pin::urdf::buildModel(urdf, full);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench: cannot load %s: %s\n", urdf, e.what());
    return false;
  }
  if (full.nq != 9 || !full.existJointName("panda_finger_joint1") ||
      !full.existJointName("panda_finger_joint2")) {
    std::fprintf(stderr, "bench: %s is not the Panda with its two finger joints (nq %d)\n", urdf,
                 int(full.nq));
    return false;
  }
  Eigen::VectorXd q_lock = Eigen::VectorXd::Zero(full.nq);
  q_lock.tail(2).setConstant(0.02);
  std::vector<pin::JointIndex> lock = {full.getJointId("panda_finger_joint1"),
                                       full.getJointId("panda_finger_joint2")};
  pin::buildReducedModel(full, lock, q_lock, model);
  return true;
}
#endif

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  pin::Model model;
#ifndef GRASPCUE_NO_URDF
  if (mode == "--save-model" && argc == 4) {
    if (!reduced_from_urdf(argv[2], model)) return 1;
    model.saveToText(argv[3]);
    return 0;
  }
  if (argc == 2 && mode.rfind("--", 0) != 0) {
    if (!reduced_from_urdf(argv[1], model)) return 1;
  } else
#endif
      if (mode == "--load-model" && argc == 3) {
    try {
      model.loadFromText(argv[2]);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "bench: cannot load the model %s: %s\n", argv[2], e.what());
      return 1;
    }
  } else {
    std::fprintf(stderr, "usage: %s URDF | --save-model URDF FILE | --load-model FILE\n", argv[0]);
    return 2;
  }
  if (model.nq != 7 || !model.existFrame("panda_hand_tcp")) {
    std::fprintf(stderr, "bench: the model is not our 7-joint Panda (nq %d)\n", int(model.nq));
    return 1;
  }
  pin::Data data(model);
  const auto tcp = model.getFrameId("panda_hand_tcp");

  const auto states = shared_states();
  std::vector<Eigen::VectorXd> q, qd, qdd, tau;
  for (const auto& s : states) {
    q.push_back(Eigen::Map<const Eigen::VectorXd>(s.q.data(), 7));
    qd.push_back(Eigen::Map<const Eigen::VectorXd>(s.qd.data(), 7));
    qdd.push_back(Eigen::Map<const Eigen::VectorXd>(s.qdd.data(), 7));
    tau.push_back(Eigen::Map<const Eigen::VectorXd>(s.tau.data(), 7));
  }
  std::printf("{\"states\": %zu, \"states_checksum\": \"%a\", \"pinocchio\": \"%s\", \"nq\": %d}\n",
              states.size(), states_checksum(states), PINOCCHIO_VERSION, int(model.nq));
  const std::size_t n = states.size();
  pin::Data::Matrix6x jac(6, model.nv);
  jac.setZero();

  report("fk_jacobian", "computeJointJacobians + updateFramePlacements + getFrameJacobian(TCP, LOCAL_WORLD_ALIGNED)",
         time_it(n, [&](std::size_t k) {
           pin::computeJointJacobians(model, data, q[k]);
           pin::updateFramePlacements(model, data);
           pin::getFrameJacobian(model, data, tcp, pin::LOCAL_WORLD_ALIGNED, jac);
           return jac(0, 0) + data.oMf[tcp].translation()[0];
         }));
  report("fk_frame_jacobian", "computeFrameJacobian(TCP, LOCAL_WORLD_ALIGNED) (FK of the TCP's chain only)",
         time_it(n, [&](std::size_t k) {
           pin::computeFrameJacobian(model, data, q[k], tcp, pin::LOCAL_WORLD_ALIGNED, jac);
           return jac(0, 0);
         }));
  report("fk", "forwardKinematics + updateFramePlacements", time_it(n, [&](std::size_t k) {
           pin::forwardKinematics(model, data, q[k]);
           pin::updateFramePlacements(model, data);
           return data.oMf[tcp].translation()[0];
         }));
  report("rnea", "rnea(q, v, a)", time_it(n, [&](std::size_t k) {
           return pin::rnea(model, data, q[k], qd[k], qdd[k])[0];
         }));
  report("crba", "crba(q, Convention::LOCAL) (upper triangle)", time_it(n, [&](std::size_t k) {
           return pin::crba(model, data, q[k], pin::Convention::LOCAL)(0, 6);
         }));
  report("crba_world", "crba(q, Convention::WORLD) (upper triangle)", time_it(n, [&](std::size_t k) {
           return pin::crba(model, data, q[k], pin::Convention::WORLD)(0, 6);
         }));
  report("aba", "aba(q, v, tau, Convention::LOCAL)", time_it(n, [&](std::size_t k) {
           return pin::aba(model, data, q[k], qd[k], tau[k], pin::Convention::LOCAL)[0];
         }));
  report("aba_world", "aba(q, v, tau, Convention::WORLD)", time_it(n, [&](std::size_t k) {
           return pin::aba(model, data, q[k], qd[k], tau[k], pin::Convention::WORLD)[0];
         }));
  return 0;
}
