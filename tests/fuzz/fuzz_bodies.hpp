// The bodies of the fuzz targets, shared by the libFuzzer programs (scripts/fuzz) and the
// regression test that replays every corpus and crash file (tests/test_fuzz_regressions.cpp).
// Each must never crash, leak or hit undefined behaviour: bad input ends in the documented
// exception and nothing else.
#pragma once
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "ddpg/agent.hpp"
#include "ddpg/trainer.hpp"
#include "tdctm/env/actions.hpp"
#include "tdctm/scenario/load.hpp"
#include "tdctm/scenario/world_files.hpp"

namespace tdctm::fuzz {

inline int scenario_body(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto p = scenario::parse_scenario(text, "fuzz.toml");
    scenario::validate(p);  // a parsed scenario is always valid
    (void)scenario::scenario_hash(p);
  } catch (const scenario::ScenarioError&) {
  }
  return 0;
}

// The readers of the user's world files: the same bytes as a GT file and as a
// building file (CSV, the JSON of `tdctm city --json`, GeoJSON). What they return is checked.
inline int worldfile_body(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    for (const auto& g : scenario::parse_gts_file(text, "fuzz.csv"))
      if (!std::isfinite(g.x) || !std::isfinite(g.y) || !(g.file_size_bits >= 0)) __builtin_trap();
  } catch (const scenario::ScenarioError&) {
  }
  try {
    for (const auto& b : scenario::parse_buildings_file(text, "fuzz.csv"))
      if (!(b.x0 < b.x1) || !(b.y0 < b.y1) || !(b.h > 0)) __builtin_trap();
  } catch (const scenario::ScenarioError&) {
  }
  return 0;
}

inline int actions_body(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    for (const auto& a : env::parse_actions(text, "fuzz.csv"))
      if (!std::isfinite(a.v) || !std::isfinite(a.phi) || !std::isfinite(a.theta)) __builtin_trap();
  } catch (const env::ActionsError&) {
  }
  return 0;
}

inline int checkpoint_body(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  for (bool full : {true, false}) {
    try {
      (void)ddpg::parse_file_bytes(bytes, "fuzz.bin", full);
    } catch (const std::runtime_error&) {
    }
  }
  // The agent's own loaders on the raw bytes (a small agent: 6 state dims, 8 hidden units).
  static ddpg::DdpgAgent* agent = [] {
    ddpg::AgentOptions o;
    o.state_dim = 6;
    o.hidden = {8, 8};
    o.batch_size = 4;
    o.replay_capacity = 16;
    o.warmup = 4;
    return new ddpg::DdpgAgent(o);
  }();
  try {
    std::istringstream in(bytes);
    agent->load(in);
  } catch (const std::runtime_error&) {
  }
  try {
    std::istringstream in(bytes);
    agent->load_actor(in);
  } catch (const std::runtime_error&) {
  }
  return 0;
}

}  // namespace tdctm::fuzz
