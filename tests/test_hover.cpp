#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "tdctm/env/env.hpp"
#include "tdctm/plan/hover.hpp"
#include "tdctm/scenario/load.hpp"

using namespace tdctm;
using namespace tdctm::plan;

namespace {

scenario::Params params(const char* preset = "paper", int K = 25, std::uint64_t seed = 1) {
  auto p = scenario::load_scenario("");
  scenario::apply_preset(p, preset);
  p.gts.count = K;
  p.gts.seed = seed;
  p.city.seed = seed;
  return p;
}

CoverageOptions coverage_options(double clearance = 0) {
  CoverageOptions o;
  o.margin_db = 1.0;
  o.cell_m = 10.0;  // the tests' grid: coarser than the solver's 5 m, four times faster
  o.clearance_m = clearance;
  return o;
}

// Every GT appears in exactly one point's set, and that point serves it (exact query).
void expect_covers(const Coverage& cov, const std::vector<HoverPoint>& pts, int K,
                   const std::string& what) {
  std::vector<int> owner(K, -1);
  for (int i = 0; i < static_cast<int>(pts.size()); ++i)
    for (int k : pts[i].gts) {
      EXPECT_EQ(owner[k], -1) << what << ": GT " << k << " in two points";
      owner[k] = i;
      EXPECT_TRUE(cov.serves(k, pts[i].position)) << what << ": point " << i << ", GT " << k;
    }
  for (int k = 0; k < K; ++k) EXPECT_GE(owner[k], 0) << what << ": GT " << k << " not covered";
}

Route route_of(const HoverPlan& plan) {
  Route r;
  for (const auto& h : plan.points) r.push_back({h.position, h.gts});
  return r;
}

double path_length(const Vec3& start, const std::vector<Vec3>& pts) {
  double len = 0;
  Vec3 prev = start;
  for (const auto& q : pts) len += dist(prev, q), prev = q;
  return len;
}

}  // namespace

TEST(Hover, CoverServesEveryGt) {
  for (const char* preset : {"paper", "high-rise"}) {
    const auto p = params(preset);
    const env::World w(p);
    const Coverage cov(w, coverage_options(std::string(preset) == "paper" ? 0.0 : 2.0));
    const HoverPlanner hp(w, cov);
    ASSERT_TRUE(hp.uncovered().empty()) << preset;
    expect_covers(cov, hp.cover(), p.gts.count, std::string(preset) + " cover");
    EXPECT_LT(hp.cover().size(), 16u) << preset;
    for (int r = 0; r < 4; ++r) {
      const auto real = env::make_realization(p, w.city, r);
      const auto plan = hp.plan(real.start);
      expect_covers(cov, plan.points, p.gts.count, std::string(preset) + " plan");
      EXPECT_LE(plan.cost_s(), hp.ordered_cover(real.start).cost_s() + 1e-9);
    }
  }
}

TEST(Hover, FlightFromAStateUnderWayIsTheRestOfTheWholeFlight) {
  auto p = params("paper", 25, 1);
  p.channel.fading = scenario::Fading::kLosOnly;
  const env::World w(p);
  const Coverage cov(w, coverage_options());
  const HoverPlanner hp(w, cov);
  const auto real = env::make_realization(p, w.city, 0);
  const Route route = route_of(hp.plan(real.start, 0));
  ASSERT_GE(route.size(), 4u);
  const auto whole = fly_los_only(w, real.start, route);
  ASSERT_EQ(whole.served_by_step.size(), static_cast<size_t>(whole.steps));
  EXPECT_EQ(whole.served_by_step.back(), p.gts.count);
  EXPECT_TRUE(std::is_sorted(whole.served_by_step.begin(), whole.served_by_step.end()));
  const int stop = static_cast<int>(route.size()) / 2;
  const auto part = fly_los_only(w, real.start, route, stop);
  ASSERT_TRUE(part.stopped);
  const LosStart from{part.position, part.served, part.steps};
  const Route rest(route.begin() + stop + 1, route.end());
  const auto tail = fly_los_only(w, from, rest);
  EXPECT_EQ(part.steps + tail.steps, whole.steps);
  EXPECT_NEAR(part.mission_time_s + tail.mission_time_s, whole.mission_time_s, 1e-9);
  EXPECT_EQ(tail.served_count, p.gts.count);
  EXPECT_EQ(tail.served_by_step.front() >= part.served_count, true);
  // In the los_only mode every sampled flight is the los_only flight.
  const auto mean = mean_flight(w, from, rest, 3, 7);
  EXPECT_NEAR(mean.time_s, tail.mission_time_s, 1e-9);
  EXPECT_NEAR(mean.energy_j, tail.energy_j, 1e-6);
}

TEST(Hover, PlanFromAStateUnderWayCoversTheUnservedGtsOnly) {
  auto p = params("paper", 25, 2);
  p.channel.fading = scenario::Fading::kLosOnly;
  const env::World w(p);
  const Coverage cov(w, coverage_options());
  HoverOptions o;
  o.ils_iterations = 40;
  const HoverPlanner hp(w, cov, o);
  const auto real = env::make_realization(p, w.city, 1);
  LosStart from{real.start, std::vector<char>(p.gts.count, 0), 30};
  for (int k = 0; k < p.gts.count; k += 2) from.served[k] = 1;  // every other GT served
  const auto plan = hp.plan(from);
  std::vector<int> owner(p.gts.count, -1);
  for (size_t i = 0; i < plan.points.size(); ++i)
    for (int k : plan.points[i].gts) {
      EXPECT_FALSE(from.served[k]) << "served GT " << k << " planned again";
      EXPECT_EQ(owner[k], -1) << k;
      owner[k] = static_cast<int>(i);
      EXPECT_TRUE(cov.serves(k, plan.points[i].position)) << k;
    }
  for (int k = 1; k < p.gts.count; k += 2) EXPECT_GE(owner[k], 0) << "GT " << k << " not planned";
  // Fewer GTs, a shorter plan than the whole mission's from the same start.
  EXPECT_LT(plan.cost_s(), hp.plan(real.start, 40).cost_s());
  const auto f = fly_los_only(w, from, route_of(plan));
  EXPECT_EQ(f.served_count, p.gts.count);
  EXPECT_TRUE(f.done);
  EXPECT_LE(f.steps, p.mission.max_steps - 30);
}

TEST(Hover, LosOnlyRolloutOfThePlanServesEveryGt) {
  // The hover points flown by the shared follower through the real environment in the
  // los_only mode: every GT is served before the route ends (no fallback needed), and
  // fly_los_only reports exactly what the environment did.
  for (std::uint64_t seed : {1, 2, 3}) {
    auto p = params("paper", 25, seed);
    p.channel.fading = scenario::Fading::kLosOnly;
    const env::World w(p);
    const Coverage cov(w, coverage_options());
    const HoverPlanner hp(w, cov);
    env::Env e(w.params, w.city, w.model);
    for (int r = 0; r < 3; ++r) {
      const auto real = env::make_realization(p, w.city, r);
      const auto plan = hp.plan(real.start);
      const Route route = route_of(plan);
      const auto res = env::rollout(e, real, follow_route(route));
      ASSERT_TRUE(res.metrics.success) << "seed " << seed << " realization " << r;
      EXPECT_EQ(res.metrics.violations, 0);
      // Served before the route's end: the flight is no longer than the route.
      EXPECT_LE(res.metrics.flight_distance_m, plan::route_length(real.start, route) + 1e-6);
      const auto f = fly_los_only(w, real.start, route);
      EXPECT_EQ(f.steps, res.metrics.steps);
      EXPECT_DOUBLE_EQ(f.mission_time_s, res.metrics.mission_time_s);
      EXPECT_EQ(f.served_count, p.gts.count);
      // The greedy cover itself, ordered but not improved, serves everyone too.
      const auto cover = hp.ordered_cover(real.start);
      const Route cover_route = route_of(cover);
      const auto rc = env::rollout(e, real, follow_route(cover_route));
      EXPECT_TRUE(rc.metrics.success);
      EXPECT_LE(rc.metrics.flight_distance_m, plan::route_length(real.start, cover_route) + 1e-6);
    }
  }
}

// The shared follower flies around a tower taller than the flight band that stands between
// it and its waypoint: no step is cancelled (the follower checks each flight first) and the GT
// behind it is served.
TEST(Follower, GoesAroundATowerInItsWay) {
  auto p = params("paper", 1);
  p.channel.fading = scenario::Fading::kLosOnly;
  const city::City c(1000.0, {{500, 300, 520, 700, 300}}, {{700, 500}});
  const channel::ChannelModel m(p, c);
  env::Env e(p, c, m);
  env::Realization real;
  real.start = {300, 500, 100};
  const Route route{{{700, 500, 100}, {0}}};
  const auto res = env::rollout(e, real, follow_route(route));
  ASSERT_TRUE(res.metrics.success);
  EXPECT_EQ(res.metrics.violations, 0);
  // It went around an end of the tower (the only way to see the GT behind it).
  const bool around = std::any_of(res.trajectory.begin(), res.trajectory.end(), [](const auto& t) {
    return t.position.y > 700 || t.position.y < 300;
  });
  EXPECT_TRUE(around);
}

// A waypoint on a face of the flight box (a scan lane's end at x = 0, a flight at z_max) is
// reached in the fewest steps: no step toward it lands outside the box by a rounding error
// (which used to send the follower zig-zagging, 22 s per Scan mission at K = 25).
TEST(Follower, ReachesWaypointsOnTheFlightBoxInTheFewestSteps) {
  auto p = params("paper", 1);
  p.channel.fading = scenario::Fading::kLosOnly;
  const city::City c(1000.0, {}, {{999, 999}});  // far away: never served before the end
  const channel::ChannelModel m(p, c);
  env::Env e(p, c, m);
  const double step = p.uav.max_speed_mps * p.uav.flight_time_s;
  int tried = 0;
  for (const Vec3 goal : {Vec3{0, 700, 125}, Vec3{0, 300, 90}, Vec3{400, 0, 125}, Vec3{1000, 650, 80}}) {
    for (int i = 0; i < 8; ++i) {
      const double a = 0.3 + 0.17 * i, r = 73.0 + 11.0 * i;
      const Vec3 start{goal.x + r * std::cos(a) * (goal.x > 500 ? -1 : 1),
                       goal.y + r * std::sin(a) * (goal.y > 500 ? -1 : 1),
                       std::clamp(goal.z - 10.0 + i, 75.0, 125.0)};
      env::Realization real;
      real.start = start;
      e.reset(real);
      const Route route{{goal, {}}, {{goal.x, goal.y, 100}, {}}};
      auto pol = follow_route(route);
      const int fewest = static_cast<int>(std::ceil(dist(start, goal) / step - 1e-9));
      int n = 0;
      while (dist(e.position(), goal) > 1e-6 && n < 50) e.step(pol(e)), ++n;
      EXPECT_EQ(n, fewest) << "goal " << goal.x << "," << goal.y << "," << goal.z << " start " << i;
      EXPECT_EQ(e.metrics().violations, 0);
      ++tried;
    }
  }
  EXPECT_EQ(tried, 32);
}

TEST(Hover, TourIsNeverWorseThanTheStartingOrderAndExactForFewPoints) {
  int compared = 0;
  for (int K = 3; K <= 9; ++K)
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      const auto p = params("paper", K, 10 * K + seed);
      const env::World w(p);
      const Coverage cov(w, coverage_options());
      const HoverPlanner hp(w, cov);
      const auto real = env::make_realization(p, w.city, static_cast<int>(seed));
      // The cover as built (greedy order) is the tour's starting order.
      std::vector<Vec3> built;
      for (const auto& h : hp.cover()) built.push_back(h.position);
      const auto ordered = hp.ordered_cover(real.start);
      EXPECT_LE(ordered.flight_m, path_length(real.start, built) + 1e-9);
      // Brute force over every order of the ordered cover's points and of the plan's points.
      for (const auto& plan : {ordered, hp.plan(real.start)}) {
        std::vector<Vec3> pts;
        for (const auto& h : plan.points) pts.push_back(h.position);
        if (pts.size() > 8) continue;
        std::vector<int> perm(pts.size());
        std::iota(perm.begin(), perm.end(), 0);
        double best = std::numeric_limits<double>::infinity();
        do {
          std::vector<Vec3> q;
          for (int i : perm) q.push_back(pts[i]);
          best = std::min(best, path_length(real.start, q));
        } while (std::next_permutation(perm.begin(), perm.end()));
        EXPECT_NEAR(plan.flight_m, best, 1e-6) << "K " << K << " seed " << seed;
        ++compared;
      }
    }
  EXPECT_GT(compared, 30);
}

TEST(Hover, HoverTimeIsTheEnvironmentsAndCountsGroups) {
  // Five GTs close together and N_t = 2: one point serves all five, in at least three
  // zero-forcing groups. The planner's hover time is what the environment charges there.
  auto p = params("paper", 5);
  p.channel.antennas = 2;
  p.channel.fading = scenario::Fading::kLosOnly;
  const env::World w(
      p, city::City(1000.0, {}, {{500, 500}, {520, 505}, {490, 530}, {470, 480}, {530, 470}}));
  const Coverage cov(w, coverage_options());
  const HoverPlanner hp(w, cov);
  ASSERT_EQ(hp.cover().size(), 1u);
  const auto& h = hp.cover()[0];
  EXPECT_EQ(h.gts.size(), 5u);
  env::Env e(w.params, w.city, w.model);
  env::Realization real;
  real.start = h.position;
  e.reset(real);
  const auto& s = e.step({0, 0, 0});
  ASSERT_EQ(s.woken.size(), 5u);
  EXPECT_GE(s.groups, 3);
  EXPECT_NEAR(h.hover_s, s.hover_s, 1e-9 * s.hover_s);
  EXPECT_NEAR(hp.hover_time_s(h.position, h.gts), s.hover_s, 1e-9 * s.hover_s);
  // A lone GT: the closed form equals the environment's too.
  real.start = {800, 800, 100};
  auto p1 = params("paper", 1);
  p1.channel.fading = scenario::Fading::kLosOnly;
  const env::World w1(p1, city::City(1000.0, {}, {{850, 760}}));
  const Coverage cov1(w1, coverage_options());
  const HoverPlanner hp1(w1, cov1);
  env::Env e1(w1.params, w1.city, w1.model);
  e1.reset(real);
  const auto& s1 = e1.step({0, 0, 0});
  ASSERT_EQ(s1.woken.size(), 1u);
  EXPECT_NEAR(hp1.hover_time_s(real.start, {0}), s1.hover_s, 1e-9 * s1.hover_s);
}

TEST(Hover, PlanIsShorterThanTheOrderedCover) {
  // The improvement rounds (merge, relocate, reorder) pay off on the default scenario.
  const auto p = params();
  const env::World w(p);
  const Coverage cov(w, coverage_options());
  const HoverPlanner hp(w, cov);
  double before = 0, after = 0;
  for (int r = 0; r < 5; ++r) {
    const auto real = env::make_realization(p, w.city, r);
    before += hp.ordered_cover(real.start).cost_s();
    after += hp.plan(real.start).cost_s();
  }
  EXPECT_LT(after, 0.95 * before);
}

TEST(Hover, SearchIsNeverWorseThanTheRoundsAloneAndRepeatable) {
  // The iterated local search keeps a perturbed plan only when it scores better, so it never
  // loses to the rounds alone (ils_iterations = 0) by its own score: the model cost
  // (ils_flown = false) or the los_only flight of the plan's route (ils_flown = true); on the
  // default scenario it gains; the plan is a pure function of the world, the start and the seed.
  const auto p = params();
  const env::World w(p);
  const Coverage cov(w, coverage_options());
  for (bool flown : {false, true}) {
    HoverOptions o;
    o.ils_iterations = 100;
    o.ils_flown = flown;
    const HoverPlanner hp(w, cov, o);
    auto score = [&](const HoverPlan& plan, const Vec3& start) {
      return flown ? fly_los_only(w, start, route_of(plan)).mission_time_s : plan.cost_s();
    };
    double rounds = 0, searched = 0;
    for (int r = 0; r < 4; ++r) {
      const auto real = env::make_realization(p, w.city, r);
      const auto a = hp.plan(real.start, 0), b = hp.plan(real.start);
      expect_covers(cov, b.points, p.gts.count, "searched plan");
      EXPECT_TRUE(fly_los_only(w, real.start, route_of(b)).done);
      EXPECT_LE(score(b, real.start), score(a, real.start) + 1e-9) << flown << " " << r;
      EXPECT_EQ(b.cost_s(), hp.plan(real.start).cost_s()) << r;
      rounds += score(a, real.start);
      searched += score(b, real.start);
    }
    EXPECT_LT(searched, 0.97 * rounds) << flown;
  }
}

TEST(Hover, SearchOptionsAreChecked) {
  HoverOptions o;
  o.ils_remove_max = 0;
  EXPECT_NE(o.validate().find("ils_remove_max = 0"), std::string::npos) << o.validate();
  o = {};
  o.ils_iterations = -1;
  EXPECT_NE(o.validate().find("ils_iterations"), std::string::npos) << o.validate();
}

namespace {
// Every order of pts, each GT given to the first point of the order serving it (points left
// with none dropped), priced by step_cost_s: the least over all orders.
double best_order_step_cost(const HoverPlanner& hp, const Coverage& cov, const Vec3& start,
                            std::vector<HoverPoint> pts, int K) {
  std::vector<int> idx(pts.size());
  std::iota(idx.begin(), idx.end(), 0);
  double best = std::numeric_limits<double>::infinity();
  do {
    std::vector<char> done(K, 0);
    std::vector<HoverPoint> seq;
    for (int i : idx) {
      HoverPoint h = pts[i];
      h.gts.clear();
      for (int k = 0; k < K; ++k)
        if (!done[k] && cov.serves(k, h.position)) h.gts.push_back(k), done[k] = 1;
      if (h.gts.empty()) continue;
      h.hover_s = hp.hover_time_s(h.position, h.gts);
      seq.push_back(h);
    }
    if (std::all_of(done.begin(), done.end(), [](char c) { return c != 0; }))
      best = std::min(best, hp.step_cost_s(start, seq));
  } while (std::next_permutation(idx.begin(), idx.end()));
  return best;
}
}  // namespace

// The exact search: its plan serves every GT (in the plan and in a los_only rollout), and no
// order of its seed's points (which join its pool) costs less in its own whole-step cost.
TEST(Hover, ExactSearchIsNoWorseThanAnyOrderOfItsSeedAndServesEveryGt) {
  for (std::uint64_t seed : {1u, 2u}) {
    const auto p = params("paper", 7, seed);
    const env::World world(p);
    const Coverage cov(world, coverage_options());
    HoverOptions o;
    o.ils_iterations = 50;
    const HoverPlanner hp(world, cov, o);
    const Vec3 start = env::make_realization(p, world.city, 0).start;
    const auto searched = hp.plan(start);
    ASSERT_LE(searched.points.size(), 8u);
    const auto ex = hp.exact_plan(LosStart{start, {}, 0}, searched.points);
    ASSERT_FALSE(ex.points.empty()) << "seed " << seed;
    expect_covers(cov, ex.points, 7, "exact plan");
    const double exact = hp.step_cost_s(start, ex.points);
    const double orders = best_order_step_cost(hp, cov, start, searched.points, 7);
    EXPECT_LE(exact, orders + 1e-4) << "seed " << seed;
    EXPECT_LE(exact, hp.step_cost_s(start, searched.points) + 1e-4) << "seed " << seed;
    const auto f = fly_los_only(world, start, route_of(ex));
    EXPECT_EQ(f.served_count, 7) << "seed " << seed;
  }
}

// A mission under way: the exact plan covers only the GTs still unserved.
TEST(Hover, ExactSearchFromAStateUnderWayPlansTheUnservedGtsOnly) {
  const env::World world(params("paper", 10, 3));
  const Coverage cov(world, coverage_options());
  const HoverPlanner hp(world, cov);
  LosStart from{Vec3{500, 500, 100}, std::vector<char>(10, 0), 7};
  for (int k : {0, 3, 4, 8}) from.served[k] = 1;
  const auto ex = hp.exact_plan(from);
  ASSERT_FALSE(ex.points.empty());
  std::vector<int> got;
  for (const auto& h : ex.points) got.insert(got.end(), h.gts.begin(), h.gts.end());
  std::sort(got.begin(), got.end());
  EXPECT_EQ(got, (std::vector<int>{1, 2, 5, 6, 7, 9}));
}

// plan() with the exact search keeps it only when its flight is faster: never slower than the
// same search without it; and the option is range-checked.
TEST(Hover, PlanWithTheExactSearchNeverFliesSlower) {
  const env::World world(params("paper", 10, 1));
  const Coverage cov(world, coverage_options());
  HoverOptions o;
  o.ils_iterations = 30;
  const HoverPlanner off(world, cov, o);
  o.exact_max_gts = 12;
  const HoverPlanner on(world, cov, o);
  int gained = 0;
  for (const Vec3 start : {Vec3{0, 0, 100}, Vec3{1000, 0, 75}, Vec3{500, 900, 125}}) {
    const auto a = fly_los_only(world, start, route_of(off.plan(start)));
    const auto pb = on.plan(start);
    const auto b = fly_los_only(world, start, route_of(pb));
    ASSERT_EQ(b.served_count, 10);
    EXPECT_LE(b.mission_time_s, a.mission_time_s + 1e-9);
    EXPECT_FALSE(std::isnan(pb.exact_gain_s));
    gained += b.mission_time_s < a.mission_time_s - 1e-9;
  }
  RecordProperty("starts_gained", gained);
  EXPECT_GT(gained, 0) << "the exact search gained at no start: it does nothing on this world";
  o.exact_max_gts = 17;
  EXPECT_NE(o.validate().find("exact_max_gts = 17"), std::string::npos) << o.validate();
}

// The windows of exact_window_gts (K above exact_max_gts): kept only when the flight is faster,
// so never slower than the same search without them; the plan still serves every GT.
TEST(Hover, ExactWindowsNeverFlySlower) {
  const env::World world(params("paper", 25, 2));
  const Coverage cov(world, coverage_options());
  HoverOptions o;
  o.ils_iterations = 20;
  o.exact_max_gts = 12;
  const HoverPlanner off(world, cov, o);
  o.exact_window_gts = 6;
  const HoverPlanner on(world, cov, o);
  int accepted = 0;
  for (const Vec3 start : {Vec3{0, 0, 100}, Vec3{1000, 1000, 75}}) {
    const auto a = fly_los_only(world, start, route_of(off.plan(start)));
    const auto pb = on.plan(start);
    expect_covers(cov, pb.points, 25, "windowed plan");
    const auto b = fly_los_only(world, start, route_of(pb));
    ASSERT_EQ(b.served_count, 25);
    EXPECT_LE(b.mission_time_s, a.mission_time_s + 1e-9);
    accepted += pb.windows_accepted;
  }
  RecordProperty("windows_accepted", accepted);
  EXPECT_GT(accepted, 0) << "no window flew faster: the move does nothing on this world";
  o.exact_window_gts = -1;
  EXPECT_NE(o.validate().find("exact_window_gts = -1"), std::string::npos) << o.validate();
}

TEST(Hover, AlternativesAreTheBestDistinctPlansScoredWithTheReturnedOneFirst) {
  // HoverOptions::alternatives keeps the best distinct plans the search scored, best first:
  // the returned plan is the first, every one covers every GT, their los_only flights do not
  // decrease along the list, and the plan itself is the same as without the option.
  const auto p = params("paper", 25, 1);
  const env::World w(p);
  const Coverage cov(w, coverage_options());
  HoverOptions o;
  o.ils_iterations = 60;
  const HoverPlanner plain(w, cov, o);
  o.alternatives = 6;
  const HoverPlanner with(w, cov, o);
  o.alternatives = -1;
  EXPECT_NE(o.validate().find("alternatives = -1"), std::string::npos) << o.validate();
  for (int r = 0; r < 2; ++r) {
    const auto real = env::make_realization(p, w.city, r);
    const auto a = plain.plan(real.start), b = with.plan(real.start);
    EXPECT_TRUE(a.alternatives.empty());
    EXPECT_EQ(a.cost_s(), b.cost_s()) << r;
    ASSERT_GE(b.alternatives.size(), 2u) << r;
    ASSERT_LE(b.alternatives.size(), 6u) << r;
    HoverPlan first;
    first.points = b.alternatives[0];
    EXPECT_EQ(fly_los_only(w, real.start, route_of(first)).mission_time_s,
              fly_los_only(w, real.start, route_of(b)).mission_time_s);
    double prev = -1;
    for (size_t i = 0; i < b.alternatives.size(); ++i) {
      HoverPlan h;
      h.points = b.alternatives[i];
      expect_covers(cov, h.points, p.gts.count, "alternative " + std::to_string(i));
      const auto f = fly_los_only(w, real.start, route_of(h));
      EXPECT_EQ(f.served_count, p.gts.count) << i;
      EXPECT_GE(f.mission_time_s, prev - 1e-9) << i;
      prev = f.mission_time_s;
    }
  }
}

// The search pattern: above the GT, a ring of 6 at ring_m, a ring of 12 at 2 ring_m, then again.
TEST(Follower, SearchPatternCirclesTheGt) {
  const Vec3 g{500, 500, 0};
  EXPECT_EQ(search_point(g, 0, 100, 60, 1000), (Vec3{500, 500, 100}));
  for (int i = 1; i < kSearchPoints; ++i) {
    const Vec3 q = search_point(g, i, 100, 60, 1000);
    EXPECT_EQ(q.z, 100);
    EXPECT_NEAR(std::hypot(q.x - 500, q.y - 500), i <= 6 ? 60 : 120, 1e-9) << i;
  }
  EXPECT_EQ(search_point(g, kSearchPoints + 3, 100, 60, 1000), search_point(g, 3, 100, 60, 1000));
  // Clamped into the area.
  const Vec3 e = search_point({990, 5, 0}, 1, 100, 60, 1000);
  EXPECT_EQ(e.x, 1000);
  EXPECT_EQ(e.y, 5);
}

// The tail of the follower, told a GT position 100 m off (a believed world followed by the
// truth, as the harness runs it), finds the GT behind a wall that blocks the point above the
// believed position: it moves on along the search pattern instead of hovering there.
TEST(Follower, TailSearchesForAGtThatStaysAsleepOverhead) {
  auto p = params("paper", 1);
  p.channel.fading = scenario::Fading::kLosOnly;
  // Truth: the GT at (600, 500) with a 60 m wall at x in [540, 560] (below the flight band).
  const city::City truth_city(1000.0, {{540, 400, 560, 600, 60}}, {{600, 500}});
  const city::City told_city(1000.0, {}, {{500, 500}});
  const channel::ChannelModel tm(p, truth_city), bm(p, told_city);
  env::Env truth(p, truth_city, tm), told(p, told_city, bm);
  env::Realization real;
  real.start = {500, 500, 100};  // above the believed GT: blocked from the true one
  truth.reset(real);
  told.reset(real);
  told.follow(truth);
  ASSERT_FALSE(truth_city.los(truth_city.gt(0), real.start));
  auto policy = follow_route({}, 100);
  int steps = 0;
  while (!truth.done() && steps < 40) {
    truth.step(policy(told));
    told.follow(truth);
    ++steps;
  }
  EXPECT_TRUE(truth.metrics().success);
  EXPECT_LE(steps, 10);
}
