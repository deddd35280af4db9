// path-rule, the network-free rule beside ddpg+path, and the names and records of the learned
// rows: what decided a row is in its name and its recorded options.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "ddpg/learner.hpp"
#include "ddpg/trainer.hpp"
#include "tdctm/env/world.hpp"
#include "tdctm/harness/solver.hpp"
#include "tdctm/plan/follower.hpp"
#include "tdctm/scenario/load.hpp"

namespace tdctm {
namespace {

scenario::Params paper(int k, std::uint64_t seed, const char* fading) {
  auto p = scenario::parse_scenario(std::string("[gts]\ncount = ") + std::to_string(k) +
                                        "\nseed = " + std::to_string(seed) +
                                        "\n[city]\nseed = " + std::to_string(seed) +
                                        "\n[channel]\nfading = \"" + fading + "\"\n",
                                    "test");
  return p;
}

// In los_only the rule is deterministic: two flights of a realization are the same step for
// step, and replaying the first flight's actions through the environment gives its metrics
// exactly. Each of its actions is the follower's step toward the learner's rule target (the
// first listed GT's approach point, or the GT once there), and it completes the mission.
TEST(PathRule, FliesTheObservationsTargetAndReplaysExactlyInLosOnly) {
  const env::World w(paper(10, 202, "los_only"));
  auto s = harness::registry().create({"path-rule", {}});
  const auto sum = s->prepare(w, harness::Budget());
  EXPECT_NE(sum.decided_by.find("no network"), std::string::npos) << sum.decided_by;
  EXPECT_TRUE(s->capabilities().uses_city_map);
  ddpg::LearnerOptions lo;
  lo.state = ddpg::StateKind::kNearest;
  lo.path = lo.approach = lo.lookahead = true;
  lo.path_exact = 14;
  lo.path_cover = 10;
  const ddpg::Learner learner(w.params, lo);
  for (int r = 0; r < 2; ++r) {
    const auto real = env::make_realization(w.params, w.city, r);
    env::Env e(w.params, w.city, w.model);
    std::vector<env::Action> actions;
    int checked = 0;
    auto policy = s->episode(w, real).policy;
    auto recording = [&](const env::Env& en) {
      const auto a = policy(en);
      const auto want = plan::step_toward(en, en.position(), learner.rule_target(en));
      EXPECT_DOUBLE_EQ(a.v, want.v);
      EXPECT_DOUBLE_EQ(a.phi, want.phi);
      EXPECT_DOUBLE_EQ(a.theta, want.theta);
      ++checked;
      actions.push_back(a);
      return a;
    };
    const auto first = env::rollout(e, real, recording);
    EXPECT_TRUE(first.metrics.success) << "realization " << r;
    EXPECT_GT(checked, 5);
    const auto second = env::rollout(e, real, s->episode(w, real).policy);
    ASSERT_EQ(first.trajectory.size(), second.trajectory.size());
    EXPECT_EQ(first.metrics.mission_time_s, second.metrics.mission_time_s);
    size_t i = 0;
    const auto replay = env::rollout(e, real, [&](const env::Env&) { return actions.at(i++); });
    EXPECT_EQ(replay.metrics.mission_time_s, first.metrics.mission_time_s);
    EXPECT_EQ(replay.metrics.steps, first.metrics.steps);
    EXPECT_EQ(replay.metrics.flight_distance_m, first.metrics.flight_distance_m);
  }
}

// The rule target is where the observation says to go: the first listed GT's approach point
// (the state's approach vector of the first listed GT, un-normalised), or the GT at the UAV's
// altitude when the UAV is at that point.
TEST(PathRule, TargetIsTheFirstListedApproachPointOfTheObservation) {
  const env::World w(paper(12, 303, "los_only"));
  ddpg::LearnerOptions lo;
  lo.state = ddpg::StateKind::kNearest;
  lo.action = ddpg::ActionKind::kCartesian;
  lo.path = lo.approach = true;
  const ddpg::Learner learner(w.params, lo);
  env::Env e(w.params, w.city, w.model);
  const auto real = env::make_realization(w.params, w.city, 0);
  e.reset(real);
  std::vector<float> x(static_cast<size_t>(learner.state_dim(12)));
  learner.observe(e, x.data());
  const double D = w.params.city.area_m;
  const Vec3 q = e.position();
  const Vec3 t = learner.rule_target(e);
  // Without rotate the first listed GT's approach vector is features 4..6.
  const double dz = w.params.uav.z_max_m - w.params.uav.z_min_m;
  const Vec3 a{q.x + x[4] * D, q.y + x[5] * D, q.z + x[6] * dz};
  if (norm(a - q) >= 1.0) {
    EXPECT_NEAR(t.x, a.x, 1e-3);
    EXPECT_NEAR(t.y, a.y, 1e-3);
    EXPECT_NEAR(t.z, a.z, 1e-3);
  } else {
    EXPECT_NEAR(t.x, q.x + x[0] * D, 1e-3);
    EXPECT_NEAR(t.y, q.y + x[1] * D, 1e-3);
    EXPECT_EQ(t.z, q.z);
  }
}

// The general actor shipped for ddpg+path: flown on a fresh world with the definition in its
// header, which the recorded options repeat field for field (the flight options path_exact and
// path_cover are the solver's own). ddpg refuses it by name.
TEST(LearnedRows, ShippedPathActorRecordsTheDefinitionInItsHeader) {
  const std::string models = std::string(TDCTM_SOURCE_DIR) + "/results/models";
  std::string file;
  for (const auto& f : std::filesystem::directory_iterator(models)) {
    const auto name = f.path().filename().string();
    if (name.rfind("general-", 0) != 0) continue;
    std::ifstream in(f.path(), std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    const auto h = ddpg::parse_file_bytes(ss.str(), f.path().string(), false).first;
    if (h.value("path", false)) file = f.path().string();
  }
  ASSERT_FALSE(file.empty()) << "no path-assisted general actor in " << models;
  std::ifstream in(file, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  const auto header = ddpg::parse_file_bytes(ss.str(), file, false).first;
  const env::World w(paper(10, 202, "rician"));
  auto s = harness::registry().create({"ddpg+path", {{"progress", "false"}, {"cache_dir", ""}}});
  const auto sum = s->prepare(w, harness::Budget());
  EXPECT_EQ(sum.iterations, 0) << sum.message;
  EXPECT_NE(sum.message.find(std::filesystem::path(file).filename().string()), std::string::npos)
      << sum.message;
  const auto flown = sum.extra.at("flown_options");
  for (const char* k : {"nearest", "stall", "los", "rotate", "path", "approach",
                        "lookahead", "stay_inside", "vertical_scale"}) {
    if (header.contains(k))
      EXPECT_EQ(flown.at(k), header.at(k)) << k;
  }
  EXPECT_EQ(flown.at("path_exact"), 14);
  EXPECT_EQ(flown.at("path_cover"), 10);
  EXPECT_EQ(flown.at("state"), header.value("state", std::string("?")));
  EXPECT_EQ(flown.at("action"), header.value("action", std::string("?")));
  EXPECT_EQ(sum.extra.at("uses_city_map"), true);
  auto plain = harness::registry().create({"ddpg", {{"checkpoint", file}}});
  EXPECT_NE(plain->preflight(w).find("ddpg+path"), std::string::npos);
}

}  // namespace
}  // namespace tdctm
