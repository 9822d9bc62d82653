// The 1,000 seeded random states of model/benches/support/states.rs, the same generator line by
// line (compiled with -ffp-contract=off so no multiply-add is fused and every value is the
// Rust one, bit for bit; `states_checksum` lets the report compare).
#pragma once
#include <array>
#include <cstdint>
#include <vector>

struct State {
  std::array<double, 7> q, qd, qdd, tau;
};

constexpr std::uint64_t kStatesSeed = 13;
constexpr std::size_t kStatesCount = 1000;

std::vector<State> shared_states();
// Sum of every value of every state, in generation order.
double states_checksum(const std::vector<State>& states);
