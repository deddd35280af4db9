// What the learner sees and how it acts (solvers/ddpg/learner.hpp): the nearest-GT state with
// its sorting, masks and padding, the Cartesian action map, and the shaping potential.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "ddpg/learner.hpp"
#include "tdctm/scenario/load.hpp"

using namespace tdctm;

namespace {
struct World {
  scenario::Params p;
  city::City city;
  channel::ChannelModel model;
  World(scenario::Params pp, city::City c) : p(pp), city(std::move(c)), model(p, city) {}
};

scenario::Params los_only(int k) {
  auto p = scenario::load_scenario("");
  p.channel.fading = scenario::Fading::kLosOnly;
  p.gts.count = k;
  return p;
}

ddpg::LearnerOptions nearest(int m) {
  ddpg::LearnerOptions o;
  o.state = ddpg::StateKind::kNearest;
  o.nearest = m;
  return o;
}

// The UAV at (500, 500, 100); GTs at 300 m (east), 100 m (north), 700 m (west) and 100 m
// (south) horizontally: sorted 1, 3 (a tie broken by index), 0, 2.
World four_gts() {
  return World(los_only(4),
               city::City(1000.0, {}, {{800, 500}, {500, 600}, {-200 + 200, 500}, {500, 400}}));
}
}  // namespace

TEST(Learner, NearestStateSortsByDistanceWithTiesByIndexAndPadsWithZeros) {
  auto w = four_gts();
  env::Env e(w.p, w.city, w.model);
  e.reset({0, {500, 500, 100}, 1});
  const ddpg::Learner l(w.p, nearest(6));
  ASSERT_EQ(l.state_dim(4), 4 * 6 + 5);
  std::vector<float> s(l.state_dim(4), -9.0f);
  l.observe(e, s.data());
  const float D = 1000.0f;
  // slot: dx/D, dy/D, d/D, present
  const std::vector<std::vector<float>> want = {
      {0, 100 / D, 100 / D, 1}, {0, -100 / D, 100 / D, 1}, {300 / D, 0, 300 / D, 1},
      {-500 / D, 0, 500 / D, 1}, {0, 0, 0, 0}, {0, 0, 0, 0}};
  for (int i = 0; i < 6; ++i)
    for (int f = 0; f < 4; ++f) EXPECT_FLOAT_EQ(s[4 * i + f], want[i][f]) << "slot " << i << " f " << f;
  EXPECT_FLOAT_EQ(s[24], 0.5f);                  // x / D
  EXPECT_FLOAT_EQ(s[25], 0.5f);                  // y / D
  EXPECT_FLOAT_EQ(s[26], 25.0f / 50.0f);         // (z - z_min) / (z_max - z_min)
  EXPECT_FLOAT_EQ(s[27], 0.0f);                  // n / N_max
  EXPECT_FLOAT_EQ(s[28], 1.0f);                  // share unserved
}

TEST(Learner, NearestStateDropsServedGtsAndKeepsOnlyTheMNearest) {
  auto w = four_gts();
  env::Env e(w.p, w.city, w.model);
  e.reset({0, {500, 500, 100}, 1});
  // Hover: GTs 1 and 3 (100 m away horizontally, 141 m in all) wake in los_only; 0 and 2 not.
  const auto& st = e.step({0, 0, 0});
  ASSERT_EQ(st.woken.size(), 2u);
  ASSERT_TRUE(e.served(1) && e.served(3) && !e.served(0) && !e.served(2));
  const ddpg::Learner l(w.p, nearest(1));
  std::vector<float> s(l.state_dim(4));
  l.observe(e, s.data());
  EXPECT_FLOAT_EQ(s[0], 0.3f);  // GT 0, now the nearest unserved
  EXPECT_FLOAT_EQ(s[1], 0.0f);
  EXPECT_FLOAT_EQ(s[3], 1.0f);
  EXPECT_FLOAT_EQ(s[4 + 3], 1.0f / 200.0f);  // step 1 of 200
  EXPECT_FLOAT_EQ(s[4 + 4], 0.5f);           // 2 of 4 unserved
}

TEST(Learner, StallFeatureCountsStepsSinceTheLastServiceAndSaturates) {
  auto w = four_gts();
  env::Env e(w.p, w.city, w.model);
  e.reset({0, {500, 500, 100}, 1});
  auto o = nearest(2);
  o.stall = 4;
  const ddpg::Learner l(w.p, o);
  ASSERT_EQ(l.state_dim(4), 4 * 2 + 6);
  std::vector<float> s(l.state_dim(4), -9.0f);
  auto stall = [&] {
    l.observe(e, s.data());
    return s[4 * 2 + 5];
  };
  EXPECT_FLOAT_EQ(stall(), 0.0f);  // step 0
  // Hover: GTs 1 and 3 wake at step 1 (see above), so the count restarts there.
  ASSERT_EQ(e.step({0, 0, 0}).woken.size(), 2u);
  EXPECT_EQ(e.last_service_step(), 1);
  EXPECT_FLOAT_EQ(stall(), 0.0f);
  // Hovering on wakes nobody else (GTs 0 and 2 are 300 and 500 m away).
  e.step({0, 0, 0});
  EXPECT_FLOAT_EQ(stall(), 0.25f);
  e.step({0, 0, 0});
  EXPECT_FLOAT_EQ(stall(), 0.5f);
  for (int i = 0; i < 5; ++i) e.step({0, 0, 0});
  EXPECT_EQ(e.last_service_step(), 1);
  EXPECT_FLOAT_EQ(stall(), 1.0f);  // 7 steps / 4, capped at 1
  // The other five features are those of the state without it.
  o.stall = 0;
  const ddpg::Learner plain(w.p, o);
  std::vector<float> s0(plain.state_dim(4));
  plain.observe(e, s0.data());
  l.observe(e, s.data());
  for (size_t i = 0; i < s0.size(); ++i) EXPECT_EQ(s[i], s0[i]) << i;
  // A reset starts the count again.
  e.reset({0, {500, 500, 100}, 1});
  EXPECT_EQ(e.last_service_step(), 0);
  EXPECT_FLOAT_EQ(stall(), 0.0f);
}

TEST(Learner, LosFlagMarksTheListedGtsTheUavSeesOnTheMap) {
  // The four GTs of four_gts(), and a 60 m tower between the UAV (500, 500, 100) and GT 0
  // (800, 500): the segment to GT 0 is at height 100 - 100 * (650 - 500) / 300 = 50 m where it
  // crosses the tower (x in [640, 660]), below its roof; the other three are in the open.
  World w(los_only(4), city::City(1000.0, {{640, 480, 660, 520, 60}},
                                  {{800, 500}, {500, 600}, {0, 500}, {500, 400}}));
  env::Env e(w.p, w.city, w.model);
  e.reset({0, {500, 500, 100}, 1});
  auto o = nearest(5);
  o.los = true;
  const ddpg::Learner l(w.p, o);
  ASSERT_EQ(l.state_dim(4), 5 * 5 + 5);
  std::vector<float> s(l.state_dim(4), -9.0f);
  l.observe(e, s.data());
  // Sorted 1, 3, 0, 2 (as without the flag); the fifth float of each slot is the flag, and
  // the padded slot is all zeros.
  const std::array<float, 5> flag = {1, 1, 0, 1, 0};
  for (int i = 0; i < 5; ++i) EXPECT_FLOAT_EQ(s[5 * i + 4], flag[i]) << "slot " << i;
  EXPECT_FLOAT_EQ(s[5 * 2 + 0], 0.3f);  // slot 2 is GT 0, 300 m east
  for (int j = 0; j < 5; ++j) EXPECT_FLOAT_EQ(s[5 * 4 + j], 0.0f);
  // The first four floats of each slot and the own facts are those of the state without it.
  o.los = false;
  const ddpg::Learner plain(w.p, o);
  std::vector<float> s0(plain.state_dim(4));
  plain.observe(e, s0.data());
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 4; ++j) EXPECT_EQ(s[5 * i + j], s0[4 * i + j]) << i << "," << j;
  for (int j = 0; j < 5; ++j) EXPECT_EQ(s[25 + j], s0[20 + j]) << j;
  // Above the tower's roof on the way to GT 0, the flag turns on.
  e.reset({0, {640, 500, 120}, 1});
  l.observe(e, s.data());
  int slot0 = -1;
  for (int i = 0; i < 4; ++i)
    if (std::abs(s[5 * i] - 0.16f) < 1e-6f && std::abs(s[5 * i + 1]) < 1e-6f) slot0 = i;
  ASSERT_GE(slot0, 0);
  EXPECT_TRUE(w.city.los({640, 500, 120}, {800, 500, 0}));
  EXPECT_FLOAT_EQ(s[5 * slot0 + 4], 1.0f);
}

TEST(Learner, StayInsideSlidesAlongTheBoxFaceInsteadOfBeingRefused) {
  auto w = four_gts();
  auto o = nearest(2);
  o.action = ddpg::ActionKind::kCartesian;
  const ddpg::Learner plain(w.p, o);
  o.stay_inside = true;
  const ddpg::Learner inside(w.p, o);
  env::Env e(w.p, w.city, w.model);
  // 5 m below the north face; one full step north-east would end 30 m outside the area.
  const float ne[3] = {1.0f, 1.0f, 0.0f};
  e.reset({0, {500, 995, 100}, 1});
  const auto& refused = e.step(plain.action(e, ne));
  EXPECT_FALSE(refused.moved);
  EXPECT_EQ(e.metrics().violations, 1);
  e.reset({0, {500, 995, 100}, 1});
  const auto& slid = e.step(inside.action(e, ne));
  EXPECT_TRUE(slid.moved);
  EXPECT_EQ(e.metrics().violations, 0);
  EXPECT_NEAR(e.position().x, 500 + 50 / std::sqrt(2.0), 1e-6);  // the eastward part, whole
  EXPECT_NEAR(e.position().y, 1000.0, 1e-6);                     // on the face
  EXPECT_NEAR(e.position().z, 100.0, 1e-9);
  // Inside the box the action is the plain map's: the same landing point.
  e.reset({0, {500, 500, 100}, 1});
  const float u[3] = {0.3f, -0.4f, 0.2f};
  const auto a = plain.action(e, u), b = inside.action(e, u);
  auto land = [](const env::Action& x) {
    const double m = 2.5 * x.v;
    return Vec3{m * std::sin(x.phi) * std::cos(x.theta), m * std::sin(x.phi) * std::sin(x.theta),
                m * std::cos(x.phi)};
  };
  EXPECT_NEAR(land(a).x, land(b).x, 1e-9);
  EXPECT_NEAR(land(a).y, land(b).y, 1e-9);
  EXPECT_NEAR(land(a).z, land(b).z, 1e-9);
  // Below z_min: cut back to the floor of the band.
  e.reset({0, {500, 500, 76}, 1});
  const float down[3] = {0.0f, 0.0f, -1.0f};
  e.step(inside.action(e, down));
  EXPECT_EQ(e.metrics().violations, 0);
  EXPECT_NEAR(e.position().z, w.p.uav.z_min_m, 1e-6);
  // Only with the Cartesian map.
  o.action = ddpg::ActionKind::kPolar;
  std::string err;
  EXPECT_FALSE(o.is_valid(&err));
  EXPECT_NE(err.find("stay_inside = true needs action=cartesian"), std::string::npos) << err;
}

TEST(Learner, PaperStateIsTheEnvironmentsObservation) {
  auto w = four_gts();
  env::Env e(w.p, w.city, w.model);
  e.reset({0, {500, 500, 100}, 1});
  e.step({0, 0, 0});
  const ddpg::Learner l(w.p, ddpg::LearnerOptions{});
  ASSERT_EQ(l.state_dim(4), e.state_dim());
  std::vector<float> s(l.state_dim(4));
  l.observe(e, s.data());
  const auto o = e.observation();
  for (size_t i = 0; i < s.size(); ++i) EXPECT_EQ(s[i], o[i]);
}

TEST(Learner, PolarActionIsTheSpecMap) {
  const auto p = los_only(1);
  const ddpg::Learner l(p, ddpg::LearnerOptions{});
  const float u[3] = {0.5f, -0.5f, 0.25f};
  const auto a = l.action(u);
  EXPECT_DOUBLE_EQ(a.v, 0.75 * 20);
  EXPECT_DOUBLE_EQ(a.phi, 0.25 * std::numbers::pi);
  EXPECT_DOUBLE_EQ(a.theta, 1.25 * std::numbers::pi);
}

TEST(Learner, CartesianActionFliesTheDisplacementCappedAtOneStep) {
  const auto p = los_only(1);
  auto o = ddpg::LearnerOptions{};
  o.action = ddpg::ActionKind::kCartesian;
  o.vertical_scale = 0.5;
  const ddpg::Learner l(p, o);
  auto landing = [&](const float* u) {
    const auto a = l.action(u);
    const double m = 2.5 * a.v;
    return Vec3{m * std::sin(a.phi) * std::cos(a.theta), m * std::sin(a.phi) * std::sin(a.theta),
                m * std::cos(a.phi)};
  };
  // Inside the unit ball: the displacement is u (dz halved) times one step (50 m).
  const float u1[3] = {0.3f, -0.4f, 0.2f};
  const auto d1 = landing(u1);
  EXPECT_NEAR(d1.x, 0.3f * 50.0, 1e-5);
  EXPECT_NEAR(d1.y, -0.4f * 50.0, 1e-5);
  EXPECT_NEAR(d1.z, 0.5 * 0.2f * 50.0, 1e-5);
  // Outside it: the direction of u, one full step (v = v_max).
  const float u2[3] = {1.0f, 1.0f, 0.0f};
  const auto a2 = l.action(u2);
  EXPECT_DOUBLE_EQ(a2.v, 20.0);
  EXPECT_NEAR(a2.theta, std::numbers::pi / 4, 1e-12);
  EXPECT_NEAR(a2.phi, std::numbers::pi / 2, 1e-12);
  // Zero: hover, and no NaN from the direction of a zero vector.
  const float u0[3] = {0, 0, 0};
  const auto a0 = l.action(u0);
  EXPECT_EQ(a0.v, 0.0);
  EXPECT_TRUE(std::isfinite(a0.phi) && std::isfinite(a0.theta));
}

TEST(Learner, PotentialRisesTowardTheNearestAndNeverFallsOnAService) {
  auto w = four_gts();
  env::Env e(w.p, w.city, w.model);
  auto o = nearest(4);
  o.shaping = 1;
  const ddpg::Learner l(w.p, o);
  const double diag = std::sqrt(2.0) * 1000.0;
  e.reset({0, {500, 520, 124}, 1});
  // No step yet: 4 unserved, the nearest (GT 1) 80 m away.
  EXPECT_NEAR(l.potential(e), -(4 + 80.0 / diag), 1e-12);

  // Every service raises Phi, even though the next nearest GT is much farther.
  double before = l.potential(e);
  for (int i = 0; i < 200 && !e.done(); ++i) {
    const int served_before = e.served_count();
    e.step({20.0, std::numbers::pi / 2, 0.0});  // east, full speed
    if (e.served_count() > served_before) {
      EXPECT_GT(l.potential(e), before) << "step " << i;
    }
    before = l.potential(e);
  }
  // The shaped reward: r + w (gamma Phi' - Phi), and Phi' = 0 after the terminal step.
  EXPECT_DOUBLE_EQ(l.shaped(1.0, -10.0, -8.0, false, 0.9), 1.0 + (0.9 * -8.0 + 10.0));
  EXPECT_DOUBLE_EQ(l.shaped(1.0, -10.0, -8.0, true, 0.9), 1.0 + 10.0);
  const ddpg::Learner off(w.p, nearest(4));
  EXPECT_DOUBLE_EQ(off.shaped(1.0, -10.0, -8.0, false, 0.9), 1.0);
}

TEST(Learner, TimeRewardIsMinusTheStepsDurationInFlightSteps) {
  auto w = four_gts();
  env::Env e(w.p, w.city, w.model);
  e.reset({0, {500, 500, 100}, 1});
  auto o = nearest(4);
  o.reward = ddpg::RewardKind::kTime;
  const ddpg::Learner l(w.p, o);
  const auto& s = e.step({0, 0, 0});  // GTs 1 and 3 served, with some hover time
  ASSERT_EQ(s.woken.size(), 2u);
  ASSERT_GT(s.hover_s, 0);
  EXPECT_DOUBLE_EQ(l.train_reward(s, -1, -1, 0.95), -(2.5 + s.hover_s) / 2.5);
  const auto& s2 = e.step({20.0, std::numbers::pi / 2, std::numbers::pi / 2});  // north, nothing new
  ASSERT_EQ(s2.woken.size(), 0u);
  EXPECT_DOUBLE_EQ(l.train_reward(s2, -1, -1, 0.95), -1.0);
  // The paper reward is the environment's.
  const ddpg::Learner p(w.p, nearest(4));
  EXPECT_DOUBLE_EQ(p.train_reward(s2, -1, -1, 0.95), s2.reward);
}

TEST(Learner, PotentialIsZeroOnceEveryGtIsServed) {
  World w(los_only(1), city::City(1000.0, {}, {{500, 500}}));
  env::Env e(w.p, w.city, w.model);
  e.reset({0, {500, 500, 100}, 1});
  const ddpg::Learner l(w.p, nearest(2));
  EXPECT_LT(l.potential(e), 0);
  e.step({0, 0, 0});
  ASSERT_TRUE(e.metrics().success);
  EXPECT_EQ(l.potential(e), 0.0);
}

TEST(Learner, OptionsOutOfRangeAreRefusedByName) {
  const auto p = los_only(1);
  auto o = nearest(0);
  std::string err;
  EXPECT_FALSE(o.is_valid(&err));
  EXPECT_NE(err.find("nearest = 0"), std::string::npos) << err;
  EXPECT_THROW(ddpg::Learner(p, o), std::invalid_argument);
  o = nearest(4);
  o.shaping = std::nan("");
  EXPECT_FALSE(o.is_valid(&err));
  EXPECT_NE(err.find("shaping"), std::string::npos) << err;
  o = nearest(4);
  o.stall = -1;
  EXPECT_FALSE(o.is_valid(&err));
  EXPECT_NE(err.find("stall = -1"), std::string::npos) << err;
  ddpg::LearnerOptions paper;
  paper.stall = 10;
  EXPECT_FALSE(paper.is_valid(&err));
  EXPECT_NE(err.find("needs state=nearest"), std::string::npos) << err;
  paper = ddpg::LearnerOptions{};
  paper.los = true;
  EXPECT_FALSE(paper.is_valid(&err));
  EXPECT_NE(err.find("los = true needs state=nearest"), std::string::npos) << err;
}

// rotate: the listed GTs are written in the frame turned toward the nearest unserved GT (it lies
// on +x), cos and sin of the turn are appended, and u = (1, 0, 0) flies one full step straight
// at the nearest GT whatever its direction.
TEST(Learner, RotateTurnsTheStateAndTheActionTowardTheNearestGt) {
  // GTs north-west (nearest, 100 m) and east (300 m) of the UAV at (500, 500, 100).
  const auto p = los_only(2);
  const World w(p, city::City(1000.0, {}, {{500 - 100 / std::sqrt(2.0), 500 + 100 / std::sqrt(2.0)}, {800, 500}}));
  auto o = nearest(3);
  o.action = ddpg::ActionKind::kCartesian;
  o.rotate = true;
  const ddpg::Learner l(w.p, o);
  ASSERT_EQ(l.state_dim(2), 4 * 3 + 5 + 2);
  env::Env e(w.p, w.city, w.model);
  e.reset({0, {500, 500, 100}, 1});
  std::vector<float> s(l.state_dim(2), -9.0f);
  l.observe(e, s.data());
  const double alpha = 3 * std::numbers::pi / 4;
  EXPECT_NEAR(l.frame_angle(e), alpha, 1e-12);
  EXPECT_NEAR(s[0], 0.1, 1e-6);  // the nearest on +x
  EXPECT_NEAR(s[1], 0.0, 1e-6);
  EXPECT_NEAR(s[2], 0.1, 1e-6);
  // The east GT (0.3, 0) turned by -135 degrees.
  EXPECT_NEAR(s[4], 0.3 * std::cos(-alpha), 1e-6);
  EXPECT_NEAR(s[5], 0.3 * std::sin(-alpha), 1e-6);
  EXPECT_NEAR(s[6], 0.3, 1e-6);
  EXPECT_FLOAT_EQ(s[8], 0.0f);  // the third slot is padding
  EXPECT_NEAR(s[17], std::cos(alpha), 1e-6);
  EXPECT_NEAR(s[18], std::sin(alpha), 1e-6);
  // Without rotate the same state, unturned, and two floats shorter.
  auto plain = o;
  plain.rotate = false;
  const ddpg::Learner l0(w.p, plain);
  std::vector<float> s0(l0.state_dim(2));
  l0.observe(e, s0.data());
  EXPECT_NEAR(s0[0], -0.1 / std::sqrt(2.0), 1e-6);
  EXPECT_NEAR(s0[1], 0.1 / std::sqrt(2.0), 1e-6);
  for (int i = 12; i < 17; ++i) EXPECT_FLOAT_EQ(s0[i], s[i]) << i;  // the own facts
  // Straight at the nearest: a full 50 m step north-west.
  const float ahead[3] = {1.0f, 0.0f, 0.0f};
  const auto a = l.action(e, ahead);
  e.step(a);
  EXPECT_NEAR(e.position().x, 500 - 50 / std::sqrt(2.0), 1e-6);
  EXPECT_NEAR(e.position().y, 500 + 50 / std::sqrt(2.0), 1e-6);
  EXPECT_NEAR(e.position().z, 100, 1e-9);
  // Only with the nearest state and the Cartesian map.
  o.action = ddpg::ActionKind::kPolar;
  std::string err;
  EXPECT_FALSE(o.is_valid(&err));
  EXPECT_NE(err.find("rotate = true needs state=nearest and action=cartesian"), std::string::npos);
}

TEST(Learner, PathListsTheGtsInTheOrderOfAShortOpenPathAndTurnsTowardItsFirst) {
  // The UAV at (500, 500, 100); GTs at x = 440 (60 m west, the nearest), 570 (70 m east), 100
  // and 50 (far west), all at y = 500. Nearest first lists 0, 1, 2, 3 (a path of 60 + 130 + 470
  // + 50 = 710 m, what nearest neighbour flies); the 2-opt path goes east first: 1, 0, 2, 3
  // (70 + 130 + 340 + 50 = 590 m).
  const auto p = los_only(4);
  const World w(p, city::City(1000.0, {}, {{440, 500}, {570, 500}, {100, 500}, {50, 500}}));
  env::Env e(w.p, w.city, w.model);
  e.reset({0, {500, 500, 100}, 1});
  auto o = nearest(3);
  o.action = ddpg::ActionKind::kCartesian;
  o.rotate = true;
  o.path = true;
  const ddpg::Learner l(w.p, o);
  ASSERT_EQ(l.state_dim(4), 4 * 3 + 5 + 2);  // the same size as without path
  std::array<int, 8> order{};
  ASSERT_EQ(l.path_order(e, order.data(), 8), 4);
  EXPECT_EQ(order[0], 1);
  EXPECT_EQ(order[1], 0);
  EXPECT_EQ(order[2], 2);
  EXPECT_EQ(order[3], 3);
  ASSERT_EQ(l.path_order(e, order.data(), 2), 2);  // only the first m
  // The frame turns toward the path's first GT (east: alpha = 0), not the nearest (west).
  EXPECT_NEAR(l.frame_angle(e), 0.0, 1e-12);
  std::vector<float> s(l.state_dim(4), -9.0f);
  l.observe(e, s.data());
  const std::vector<std::vector<float>> want = {
      {0.07f, 0, 0.07f, 1}, {-0.06f, 0, 0.06f, 1}, {-0.4f, 0, 0.4f, 1}};
  for (int i = 0; i < 3; ++i)
    for (int f = 0; f < 4; ++f) EXPECT_NEAR(s[4 * i + f], want[i][f], 1e-6) << i << " " << f;
  EXPECT_NEAR(s[17], 1.0, 1e-6);  // cos alpha
  EXPECT_NEAR(s[18], 0.0, 1e-6);  // sin alpha
  auto plain = o;
  plain.path = false;
  EXPECT_NEAR(ddpg::Learner(w.p, plain).frame_angle(e), std::numbers::pi, 1e-12);
  // Served GTs leave the path: with GT 1 served it starts at GT 0.
  std::vector<unsigned char> served = {0, 1, 0, 0};
  e.reset({0, {500, 500, 100}, 1}, served, 0);
  ASSERT_EQ(l.path_order(e, order.data(), 8), 3);
  EXPECT_EQ(order[0], 0);
  EXPECT_EQ(order[1], 2);
  EXPECT_EQ(order[2], 3);
  // Only with the nearest state.
  o.state = ddpg::StateKind::kPaper;
  o.rotate = false;
  std::string err;
  EXPECT_FALSE(o.is_valid(&err));
  EXPECT_NE(err.find("path = true needs state=nearest"), std::string::npos) << err;
}

TEST(Learner, PathExactIsTheShortestOpenPathAndKeepsItsFirstGtWhileTheUavFliesToIt) {
  // Random layouts of 7 GTs in the 1 km area: with path_exact >= 7 the path is as short as the
  // best of all 5 040 orders (enumerated), never longer than nearest neighbour + 2-opt, and
  // shorter in some layouts; with path_exact = 6 (< 7 unserved) it is the 2-opt path; with a
  // GT served it is the shortest over the 6 left.
  const int n = 7;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1000);
  auto length = [](const Vec3& q, const std::vector<Vec3>& g, const int* ord) {
    double len = 0;
    Vec3 at = q;
    for (int i = 0; i < static_cast<int>(g.size()); ++i) {
      len += std::hypot(g[ord[i]].x - at.x, g[ord[i]].y - at.y);
      at = g[ord[i]];
    }
    return len;
  };
  int shorter = 0;
  for (int trial = 0; trial < 60; ++trial) {
    std::vector<Vec2> gts;
    std::vector<Vec3> g;
    for (int k = 0; k < n; ++k) {
      gts.push_back({u(rng), u(rng)});
    }
    const World w(los_only(n), city::City(1000.0, {}, gts));
    for (int k = 0; k < n; ++k) g.push_back(w.city.gt(k));
    env::Env e(w.p, w.city, w.model);
    const Vec3 q{u(rng), u(rng), 100};
    e.reset({0, q, 1});
    auto o = nearest(3);
    o.path = true;
    o.path_exact = n;
    const ddpg::Learner exact(w.p, o);
    o.path_exact = 0;
    const ddpg::Learner two_opt(w.p, o);
    o.path_exact = n - 1;
    const ddpg::Learner below(w.p, o);
    std::array<int, n> a{}, b{}, c{}, perm{};
    ASSERT_EQ(exact.path_order(e, a.data(), n), n);
    ASSERT_EQ(two_opt.path_order(e, b.data(), n), n);
    ASSERT_EQ(below.path_order(e, c.data(), n), n);
    EXPECT_EQ(b, c) << trial;
    for (int k = 0; k < n; ++k) perm[k] = k;
    double best = std::numeric_limits<double>::infinity();
    do best = std::min(best, length(q, g, perm.data()));
    while (std::next_permutation(perm.begin(), perm.end()));
    const double la = length(q, g, a.data()), lb = length(q, g, b.data());
    EXPECT_NEAR(la, best, 1e-9) << trial;
    EXPECT_LE(la, lb + 1e-9) << trial;
    if (la < lb - 1e-6) ++shorter;
    // Flown 50 m toward the path's first GT (or onto it), the UAV still has it first.
    const Vec3 f = g[a[0]];
    const double d = std::hypot(f.x - q.x, f.y - q.y), t = std::min(1.0, 50.0 / d);
    e.reset({0, {q.x + t * (f.x - q.x), q.y + t * (f.y - q.y), 100}, 1});
    std::array<int, n> a2{};
    ASSERT_EQ(exact.path_order(e, a2.data(), n), n);
    EXPECT_EQ(a2[0], a[0]) << trial;
    // With one GT served (read from the table of all 7, which holds every subset), the path is
    // the best of the 720 orders of the 6 left.
    std::vector<unsigned char> served(n, 0);
    const int gone = trial % n;
    served[gone] = 1;
    e.reset({0, q, 1}, served, 0);
    std::array<int, n> a3{};
    ASSERT_EQ(exact.path_order(e, a3.data(), n), n - 1);
    std::vector<Vec3> left;
    std::vector<int> rest;
    for (int k = 0; k < n; ++k)
      if (k != gone) rest.push_back(k);
    for (int k : rest) left.push_back(g[k]);
    std::vector<int> p6(n - 1);
    for (int k = 0; k < n - 1; ++k) p6[k] = k;
    double best6 = std::numeric_limits<double>::infinity();
    do best6 = std::min(best6, length(q, left, p6.data()));
    while (std::next_permutation(p6.begin(), p6.end()));
    std::vector<int> mine(n - 1);
    for (int k = 0; k < n - 1; ++k)
      mine[k] = static_cast<int>(std::find(rest.begin(), rest.end(), a3[k]) - rest.begin());
    EXPECT_NEAR(length(q, left, mine.data()), best6, 1e-9) << trial;
  }
  EXPECT_GT(shorter, 0);
  // Out of range, or without path: refused by name.
  auto o = nearest(3);
  o.path = true;
  o.path_exact = ddpg::LearnerOptions::kMaxPathExact + 1;
  std::string err;
  EXPECT_FALSE(o.is_valid(&err));
  EXPECT_NE(err.find("path_exact = 15, allowed: [0, 14]"), std::string::npos) << err;
  o.path_exact = 5;
  o.path = false;
  EXPECT_FALSE(o.is_valid(&err));
  EXPECT_NE(err.find("path_exact > 0 needs path = true"), std::string::npos) << err;
}

TEST(Learner, PathCoverIsTheShortestTourOverSpotsThatServeEveryGt) {
  // Random layouts of 3 GTs (no buildings): the spot tour's length (UAV -> the distinct spots
  // of the listed GTs, in order) equals the least over every sequence of spots of the pool
  // (each GT's spots, Learner::spots) in which each spot serves a GT not served before, every
  // listed GT is served by its spot, and with a GT served the tour is the least over the GTs
  // left and their spots (a table of its own: the answer does not depend on the tables before).
  const int n = 3;
  const auto p = los_only(n);
  const double range = channel::ChannelModel(p, city::City(1000.0, {}, {{500, 500}})).los_range_m() *
                       std::pow(10.0, -ddpg::kApproachMarginDb / 20.0);
  auto serves = [&](const Vec3& s, const Vec3& g) {
    return std::hypot(s.x - g.x, s.y - g.y) <= 0.95 * std::sqrt(range * range - s.z * s.z) + 1e-6;
  };
  auto dist = [](const Vec3& a, const Vec3& b) {
    return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z));
  };
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1000);
  int joint = 0;  // tours in which one spot serves two GTs
  for (int trial = 0; trial < 12; ++trial) {
    std::vector<Vec2> gts;
    for (int k = 0; k < n; ++k) gts.push_back({u(rng), u(rng)});
    if (trial % 3 == 0) gts[1] = {gts[0].x + 40, gts[0].y};  // a pair one spot can serve
    const World w(p, city::City(1000.0, {}, gts));
    env::Env e(w.p, w.city, w.model);
    const Vec3 q{u(rng), u(rng), 100};
    e.reset({0, q, 1});
    auto o = nearest(n);
    o.path = true;
    o.path_cover = n;
    const ddpg::Learner l(w.p, o);
    std::vector<Vec3> pool;
    std::vector<unsigned> cov;
    auto fill = [&](unsigned served) {
      pool.clear();
      cov.clear();
      for (int k = 0; k < n; ++k) {
        if (served >> k & 1u) continue;
        for (const Vec3& s : l.spots(e, k)) {
          unsigned c = 0;
          for (int j = 0; j < n; ++j)
            if (serves(s, w.city.gt(j))) c |= 1u << j;
          pool.push_back(s);
          cov.push_back(c);
        }
      }
    };
    // The least tour from `from` serving every GT not in S (depth at most n).
    std::function<double(const Vec3&, unsigned)> least = [&](const Vec3& from, unsigned S) {
      if (S == (1u << n) - 1) return 0.0;
      double best = std::numeric_limits<double>::infinity();
      for (size_t i = 0; i < pool.size(); ++i)
        if (cov[i] & ~S) best = std::min(best, dist(from, pool[i]) + least(pool[i], S | cov[i]));
      return best;
    };
    auto tour = [&](unsigned served) {
      std::array<int, n> order{};
      std::array<Vec3, n> at{};
      bool covered = false;
      const int c = l.path_order(e, order.data(), n, at.data(), &covered);
      EXPECT_TRUE(covered) << trial;
      EXPECT_EQ(c, n - std::popcount(served)) << trial;
      double len = 0;
      Vec3 from = q;
      for (int i = 0; i < c; ++i) {
        EXPECT_FALSE(served >> order[i] & 1u) << trial;
        EXPECT_TRUE(serves(at[i], w.city.gt(order[i]))) << trial << " GT " << order[i];
        if (i > 0 && at[i].x == at[i - 1].x && at[i].y == at[i - 1].y && at[i].z == at[i - 1].z) {
          ++joint;
          EXPECT_LT(order[i - 1], order[i]) << trial;  // one spot: lower index first
          continue;
        }
        len += dist(from, at[i]);
        from = at[i];
      }
      return len;
    };
    fill(0);
    EXPECT_NEAR(tour(0), least(q, 0), 1e-2) << trial;
    std::vector<unsigned char> served(n, 0);
    served[trial % n] = 1;
    e.reset({0, q, 1}, served, 0);
    fill(1u << (trial % n));
    EXPECT_NEAR(tour(1u << (trial % n)), least(q, 1u << (trial % n)), 1e-2) << trial;
  }
  EXPECT_GT(joint, 0);
  // Out of range, or without path: refused by name.
  auto o = nearest(3);
  o.path = true;
  o.path_cover = ddpg::LearnerOptions::kMaxPathCover + 1;
  std::string err;
  EXPECT_FALSE(o.is_valid(&err));
  EXPECT_NE(err.find("path_cover = 13, allowed: [0, 12]"), std::string::npos) << err;
  o.path_cover = 5;
  o.path = false;
  EXPECT_FALSE(o.is_valid(&err));
  EXPECT_NE(err.find("path_cover > 0 needs path = true"), std::string::npos) << err;
}

TEST(Learner, PathCoverGivesEachListedGtItsSpotAsApproachPointAndFrame) {
  // GTs 0 and 1 40 m apart, GT 2 far: with approach, the state's approach vectors of the first
  // two listed GTs point at the one spot the tour serves both from, and the frame turns toward
  // it; once the UAV is at that spot, the approach point is the UAV's own position.
  const auto p = los_only(3);
  const World w(p, city::City(1000.0, {}, {{300, 300}, {340, 300}, {900, 900}}));
  env::Env e(w.p, w.city, w.model);
  const Vec3 q{50, 50, 100};
  e.reset({0, q, 1});
  auto o = nearest(3);
  o.action = ddpg::ActionKind::kCartesian;
  o.path = true;
  o.approach = true;
  o.rotate = true;
  o.path_cover = 3;
  const ddpg::Learner l(w.p, o);
  std::array<int, 3> order{};
  std::array<Vec3, 3> at{};
  bool covered = false;
  ASSERT_EQ(l.path_order(e, order.data(), 3, at.data(), &covered), 3);
  ASSERT_TRUE(covered);
  EXPECT_EQ(order[0], 0);
  EXPECT_EQ(order[1], 1);
  EXPECT_EQ(order[2], 2);
  EXPECT_EQ(at[0].x, at[1].x);
  EXPECT_EQ(at[0].y, at[1].y);
  EXPECT_EQ(at[0].z, at[1].z);
  const double alpha = l.frame_angle(e);
  EXPECT_NEAR(alpha, std::atan2(at[0].y - q.y, at[0].x - q.x), 1e-12);
  std::vector<float> s(l.state_dim(3));
  l.observe(e, s.data());
  // Slot layout with approach: dx, dy, d, present, then the approach vector (turned by -alpha),
  // dz; the first slot's approach vector lies along the frame's x axis.
  const int nf = static_cast<int>(s.size() - 5 - 2) / 3;
  const double D = w.p.city.area_m, ca = std::cos(alpha), sa = std::sin(alpha);
  for (int i = 0; i < 2; ++i) {
    const double ax = (at[0].x - q.x) / D, ay = (at[0].y - q.y) / D;
    EXPECT_NEAR(s[static_cast<size_t>(i * nf + 4)], ca * ax + sa * ay, 1e-6) << i;
    EXPECT_NEAR(s[static_cast<size_t>(i * nf + 5)], -sa * ax + ca * ay, 1e-6) << i;
  }
  e.reset({0, at[0], 1});
  l.observe(e, s.data());
  EXPECT_NEAR(s[4], 0.0, 1e-6);
  EXPECT_NEAR(s[5], 0.0, 1e-6);
}

TEST(Learner, ApproachPointIsTheNearestSpotInRangeThatSeesTheGt) {
  // One GT at (500, 500) and the UAV 200 m west of it at z = 100 (out of its wake range: the
  // LoS range with the 1 dB margin is about 187 m in 3D, about 150 m horizontally at z = 100
  // after the 0.95 factor).
  const auto p = los_only(1);
  auto o = nearest(1);
  o.action = ddpg::ActionKind::kCartesian;
  o.approach = true;
  const double range =
      channel::ChannelModel(p, city::City(1000.0, {}, {{500, 500}})).los_range_m() *
      std::pow(10.0, -ddpg::kApproachMarginDb / 20.0);
  const double r100 = 0.95 * std::sqrt(range * range - 100.0 * 100.0);
  ASSERT_GT(r100, 100.0);
  ASSERT_LT(r100, 200.0);
  {
    // No building: the point of the disk toward the UAV, at its altitude.
    const World w(p, city::City(1000.0, {}, {{500, 500}}));
    env::Env e(w.p, w.city, w.model);
    e.reset({0, {300, 500, 100}, 1});
    const ddpg::Learner l(w.p, o);
    const Vec3 a = l.approach_point(e, 0);
    EXPECT_NEAR(a.x, 500 - r100, 1e-9);
    EXPECT_NEAR(a.y, 500, 1e-9);
    EXPECT_NEAR(a.z, 100, 1e-9);
    // In range and in sight: the UAV's own position.
    e.reset({0, {400, 500, 100}, 1});
    const Vec3 b = l.approach_point(e, 0);
    EXPECT_EQ(b.x, 400);
    EXPECT_EQ(b.y, 500);
    EXPECT_EQ(b.z, 100);
  }
  // A wall 10 m west of the GT, 10 m wide (y in [495, 505]), 50 m tall: the straight way in
  // from the west is shadowed, and so is the point 150 m west of the GT.
  const World w(p, city::City(1000.0, {{470, 495, 490, 505, 50}}, {{500, 500}}));
  env::Env e(w.p, w.city, w.model);
  const Vec3 q{300, 520, 100};
  e.reset({0, q, 1});
  const ddpg::Learner l(w.p, o);
  const Vec3 g = w.city.gt(0);
  const double dq = std::hypot(q.x - g.x, q.y - g.y);
  const Vec3 straight{g.x + r100 * (q.x - g.x) / dq, g.y + r100 * (q.y - g.y) / dq, 100};
  ASSERT_FALSE(w.city.los(straight, g));
  ASSERT_FALSE(w.city.los(q, g));
  const Vec3 a = l.approach_point(e, 0);
  EXPECT_TRUE(w.city.los(a, g)) << a.x << " " << a.y << " " << a.z;
  EXPECT_NEAR(a.z, 100, 1e-9);  // at the UAV's altitude: z_max would be farther
  EXPECT_LE(std::hypot(a.x - g.x, a.y - g.y), r100 + 1e-9);
  const double da = std::hypot(a.x - q.x, a.y - q.y);
  // Nearer than the point above the GT (which always sees it), and north of the wall (the
  // UAV is 20 m north of the GT's row).
  EXPECT_LT(da, dq);
  EXPECT_GT(a.y, 505);
  // Every candidate of the documented set (at z = 100 and z_max: above the GT, 16 points at
  // r / 2, 32 at r, the point at r toward q) nearer to q than a is shadowed.
  const double da3 = std::hypot(da, a.z - q.z);
  int nearer = 0;
  for (const double z : {100.0, p.uav.z_max_m}) {
    const double r = 0.95 * std::sqrt(range * range - z * z);
    std::vector<Vec3> c = {{g.x, g.y, z},
                           {g.x + r * (q.x - g.x) / dq, g.y + r * (q.y - g.y) / dq, z}};
    for (int j = 0; j < 16; ++j)
      c.push_back({g.x + r / 2 * std::cos(j * std::numbers::pi / 8),
                   g.y + r / 2 * std::sin(j * std::numbers::pi / 8), z});
    for (int j = 0; j < 32; ++j)
      c.push_back({g.x + r * std::cos(j * std::numbers::pi / 16),
                   g.y + r * std::sin(j * std::numbers::pi / 16), z});
    for (const Vec3& v : c)
      if (std::hypot(v.x - q.x, v.y - q.y, v.z - q.z) < da3 - 1e-9) {
        ++nearer;
        EXPECT_FALSE(w.city.los(v, g)) << v.x << " " << v.y << " " << v.z;
      }
  }
  EXPECT_GT(nearer, 3);  // the wall did push the approach point out
  // The state: the GT's vector, then (with approach) the vector to a; with rotate the frame
  // turns toward a, not toward the GT.
  std::vector<float> s(l.state_dim(1), -9.0f);
  ASSERT_EQ(l.state_dim(1), 4 + 3 + 5);
  l.observe(e, s.data());
  EXPECT_NEAR(s[0], (g.x - q.x) / 1000, 1e-6);
  EXPECT_NEAR(s[4], (a.x - q.x) / 1000, 1e-6);
  EXPECT_NEAR(s[5], (a.y - q.y) / 1000, 1e-6);
  EXPECT_NEAR(s[6], 0.0, 1e-6);
  auto turned = o;
  turned.rotate = true;
  const ddpg::Learner lr(w.p, turned);
  EXPECT_NEAR(lr.frame_angle(e), std::atan2(a.y - q.y, a.x - q.x), 1e-12);
  EXPECT_GT(std::abs(lr.frame_angle(e) - std::atan2(g.y - q.y, g.x - q.x)), 0.05);
  s.assign(lr.state_dim(1), -9.0f);  // two more: cos and sin of the turn
  lr.observe(e, s.data());
  EXPECT_NEAR(s[4], da / 1000, 1e-6);  // a lies along the turned frame's +x
  EXPECT_NEAR(s[5], 0.0, 1e-6);
  // Once at the approach point (a metre or less away), the frame turns toward the GT again.
  e.reset({0, a, 1});
  EXPECT_NEAR(lr.frame_angle(e), std::atan2(g.y - a.y, g.x - a.x), 1e-12);
  // Only with the nearest state.
  o.state = ddpg::StateKind::kPaper;
  o.rotate = false;
  o.path = false;
  o.lookahead = false;
  std::string err;
  EXPECT_FALSE(o.is_valid(&err));
  EXPECT_NE(err.find("approach = true needs state=nearest"), std::string::npos) << err;
}

TEST(Learner, LookaheadPutsTheApproachPointOnTheWayToTheNextListedGt) {
  // GT 0 at (500, 500), GT 1 at (500, 900), the UAV at (300, 500, 100), no building: the path
  // lists 0 then 1. Without lookahead GT 0's approach point is its disk's point toward the UAV;
  // with it, the candidate with the least way UAV -> point -> GT 1, which is shorter that way
  // and lies north of the row; GT 1 (the last listed) keeps its nearest point.
  const auto p = los_only(2);
  const World w(p, city::City(1000.0, {}, {{500, 500}, {500, 900}}));
  env::Env e(w.p, w.city, w.model);
  const Vec3 q{300, 500, 100};
  e.reset({0, q, 1});
  auto o = nearest(2);
  o.action = ddpg::ActionKind::kCartesian;
  o.approach = o.path = o.rotate = true;
  const ddpg::Learner plain(w.p, o);
  o.lookahead = true;
  const ddpg::Learner look(w.p, o);
  const Vec3 g1 = w.city.gt(1);
  const Vec3 a = plain.approach_point(e, 0), b = look.approach_point(e, 0, &g1);
  auto way = [&](const Vec3& c) {
    return std::hypot(c.x - q.x, c.y - q.y, c.z - q.z) + std::hypot(g1.x - c.x, g1.y - c.y);
  };
  EXPECT_LT(way(b), way(a) - 10);
  EXPECT_GT(b.y, 500 + 10);
  EXPECT_TRUE(w.city.los(b, w.city.gt(0)));
  // The frame turns toward b; GT 1's own approach point is the same with or without it.
  EXPECT_NEAR(look.frame_angle(e), std::atan2(b.y - q.y, b.x - q.x), 1e-12);
  EXPECT_NEAR(plain.frame_angle(e), std::atan2(a.y - q.y, a.x - q.x), 1e-12);
  std::vector<float> s1(look.state_dim(2)), s0(plain.state_dim(2));
  look.observe(e, s1.data());
  plain.observe(e, s0.data());
  const int nf = look.nearest_features();
  // GT 1's approach vector (in each one's own frame) has the same length.
  EXPECT_NEAR(std::hypot(s1[nf + 4], s1[nf + 5]), std::hypot(s0[nf + 4], s0[nf + 5]), 1e-6);
  // Only with approach and path.
  o.path = false;
  std::string err;
  EXPECT_FALSE(o.is_valid(&err));
  EXPECT_NE(err.find("lookahead = true needs approach = true and path = true"), std::string::npos)
      << err;
}
