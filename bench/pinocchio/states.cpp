#include "states.hpp"

namespace {
struct SplitMix64 {
  std::uint64_t x;
  std::uint64_t next() {
    x += 0x9E3779B97F4A7C15ull;
    std::uint64_t z = x;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double unit() { return double(next() >> 11) * (1.0 / double(std::uint64_t(1) << 53)); }
};

constexpr double kQMin[7] = {-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973};
constexpr double kQMax[7] = {2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973};
constexpr double kDqMax[7] = {2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61};
constexpr double kDdqMax[7] = {15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0};
constexpr double kTauMax[7] = {87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0};
}  // namespace

std::vector<State> shared_states() {
  SplitMix64 rng{kStatesSeed};
  std::vector<State> out(kStatesCount);
  for (auto& s : out) {
    for (int j = 0; j < 7; ++j) s.q[j] = kQMin[j] + rng.unit() * (kQMax[j] - kQMin[j]);
    for (int j = 0; j < 7; ++j) s.qd[j] = (2.0 * rng.unit() - 1.0) * kDqMax[j];
    for (int j = 0; j < 7; ++j) s.qdd[j] = (2.0 * rng.unit() - 1.0) * kDdqMax[j];
    for (int j = 0; j < 7; ++j) s.tau[j] = (2.0 * rng.unit() - 1.0) * kTauMax[j];
  }
  return out;
}

double states_checksum(const std::vector<State>& states) {
  double sum = 0.0;
  for (const auto& s : states) {
    for (double v : s.q) sum += v;
    for (double v : s.qd) sum += v;
    for (double v : s.qdd) sum += v;
    for (double v : s.tau) sum += v;
  }
  return sum;
}
