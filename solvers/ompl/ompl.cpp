// ompl: a map-aware planner. Hover points that together serve every GT (plan/hover.hpp),
// ordered from the start, joined by collision-free 3D legs. Each leg's goal is the service
// region of its hover point's GTs (plan/coverage.hpp), so a leg ends at the first point that
// serves them; the shared follower flies the route and skips a hover waypoint once its GTs are
// served.
//
// A leg, from the position the UAV will have (a los_only rollout of the route so far):
//   1. the straight segment to the hover point, if it clears every building by margin_m
//      (always, in the paper's city: every roof is below z_min);
//   2. else the straight segment to the nearest visible node of the goal region;
//   3. else OMPL: RealVectorStateSpace(3) over the flight box, states valid outside every
//      building box inflated by margin_m, motions checked exactly (segment against box, no
//      sampling, so no corner is clipped), the goal an ompl::base::GoalSampleableRegion (in the
//      region = serves every GT of the leg, exactly; distance = the coverage grid's lower
//      bound), an optimising planner with a path-length objective under a per-leg time budget
//      (stopping early once the path is within `satisfice` of the lower bound), then the
//      PathSimplifier, an exact visibility pruning, and a cut at the path's first goal point.
// After each hover waypoint come fallback waypoints with the same GTs (a deeper point with
// deep_margin_db, then `retries` short hops), flown only if fading kept a GT asleep: in the
// los_only mode they cost nothing. Where buildings reach the flight band, a hover waypoint is
// skippable only if every segment the follower might fly from its incoming segment (and its
// fallbacks) to the next leg's first point is clear; otherwise it is always flown, and its
// fallbacks return to it before the next leg. Every segment of the route clears the buildings
// by margin_m (but for a first hop out of that margin when the start lies within it). Where no
// building reaches the flight band, the route is then improved step by step by rollout
// (plan/rollout.hpp; OmplOptions::rollout), at the start and at each replan. The hover plan, the
// legs, the route and the los_only prediction go into Episode::info.
//
// Told a belief (docs/model.md section 10), it plans in its own model world: told no map, with
// the line-of-sight probability of the generator's statistics (los_probability_min); told GT
// positions with an error, with that accuracy as slack (gt_slack_sigmas); and while flying,
// a GT that sleeps where the model says it wakes is searched for (search, search_after).
#include <ompl/base/MotionValidator.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/goals/GoalSampleableRegion.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/informedtrees/BITstar.h>
#include <ompl/geometric/planners/rrt/InformedRRTstar.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>

#include "refine/refine.hpp"
#include "tdctm/harness/solver.hpp"
#include "tdctm/plan/coverage.hpp"
#include "tdctm/plan/follower.hpp"
#include "tdctm/plan/hover.hpp"
#include "tdctm/plan/obstacles.hpp"
#include "tdctm/plan/rollout.hpp"
#include "tdctm/plan/sight.hpp"
#include "tdctm/util/rng.hpp"

namespace tdctm::harness {

namespace {

namespace ob = ompl::base;
namespace og = ompl::geometric;
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

nlohmann::json vec(const Vec3& v) { return nlohmann::json::array({v.x, v.y, v.z}); }
std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// HoverPoint::candidate of a search point (plan::search_point): flown straight to, as it is,
// with no fallbacks.
constexpr int kSearchCandidate = -2;

struct OmplOptions {
  // Optimising planner of the legs that need one: RRT* (fast first solutions), Informed RRT*
  // (RRT* sampling only where a shorter path can be, once it has one) or BIT* (batch informed
  // trees: ordered search, good paths early, more set-up per leg).
  std::string planner = "rrtstar";
  // Wall time per OMPL leg (s). The first solution usually comes in milliseconds; the rest of
  // the budget shortens it. A leg that finds nothing gets one retry with twice the budget.
  double leg_time_s = 0.2;
  // A leg stops early once its length is at most this times the lower bound (the distance to
  // the goal region ignoring buildings). 1 = never stop early.
  double satisfice = 1.05;
  // Clearance from every building (m): states, motions and hover points keep this distance.
  // The follower lands on the planned segments, so any positive margin is safe; 2 m leaves room
  // for the fan test of skippable waypoints (sampled every margin / 2).
  double margin_m = 2.0;
  // SNR margin of the service regions (dB over rho_th); see CoverageOptions::margin_db.
  // Measured (default scenario, 25 realizations, rician, with deep waypoints): mean mission
  // time 160.4 s at 0.05 dB, 155.6 s at 0.5, 141.4 s at 1, 140.6 s at 2, 142.1 s at 3; in
  // los_only 141.6, 142.5, 137.9, 139.1, 142.0 s. 1 dB is at the bottom of both.
  double snr_margin_db = 1.0;
  // Margin of the deeper fallback waypoint after each hover waypoint (dB); 0 = none. At 3 dB
  // a GT wakes with probability 0.99 per step in the rician mode (measured at the edge).
  double deep_margin_db = 3.0;
  // Further fallback hops (one candidate spacing each) after the deep waypoint, each a new
  // fading draw for a GT still asleep; free in the los_only mode. Without them a GT that
  // misses its two chances waits for the follower's end-of-route sweep (measured: 40 s).
  int retries = 2;
  // Coverage grid (m): horizontal and vertical node spacing.
  double cell_m = 5.0;
  double layer_m = 5.0;
  // Hover candidates: every n-th node in x and y; improvement rounds of the hover plan.
  int candidate_stride = 2;
  int improve_rounds = 10;
  // Iterated local search of the hover plan: perturbations per start, points removed by each
  // at most (plan/hover.hpp).
  int ils_iterations = 300;
  int ils_remove_max = 4;
  bool ils_flown = true;
  // Exact search of the hover plan when at most this many GTs are left (plan/hover.hpp), also
  // in each replan; in worlds without buildings in the flight band. Measured in README (issue
  // 13): paper's city K = 10 90.3 -> 89.9 s. 10, not more: its time grows about 4x per GT (K =
  // 12: about 0.9 s per plan).
  int exact_max_gts = 10;
  // Above it, windows of consecutive hover points serving at most this many GTs re-planned
  // exactly (K = 25 / 40: 127.0 -> 126.3 s, 161.2 -> 159.6 s).
  int exact_window_gts = 6;
  // The hover plan's best distinct plans by los_only flight (plan/hover.hpp) among which the
  // route of least mean time over replan_samples fading flights is flown, at the start and at
  // each replan (rician fading, worlds without buildings in the flight band); 0 or 1 = the
  // los_only best alone. Measured (docs/planners.md): 8 is faster at each of the
  // 7 K of Fig. 3(a) (K = 40: 159.9 -> 158.7 s), neutral in dense-urban; 32 no better.
  int alternatives = 8;
  // What the plan minimises: time, or propulsion energy (plan/hover.hpp, Objective).
  std::string objective = "time";
  // Goal states the planners can sample (the region's nodes nearest the leg: BIT* and
  // Informed RRT* build one informed set per sample, so a few dozen keep them fast).
  int goal_samples = 32;
  // RRT* / Informed RRT* extension length (m); 0 = OMPL's default (a fifth of the box).
  double range_m = 0;
  // Visible goal nodes tried (nearest first) before OMPL.
  int visible_tries = 400;
  bool simplify = true;
  // Skip OMPL when a straight segment reaches the goal region clear of buildings.
  bool straight = true;
  // Choose each straight leg's landing point priced in whole steps from the UAV's position
  // (HoverPlanner::landing): "true" always, "false" never, "flown" (the default) when the
  // route so built flies faster in los_only than the one without (both are built; at a replan
  // with the fading choice, see choose()); measured in README.
  std::string landing = "flown";
  // Move the hover points continuously before the legs are planned (solvers/refine):
  // none | ipopt | nlopt | nlopt_cobyla | ceres. The solvers ompl+ipopt, ompl+nlopt and
  // ompl+ceres are this solver with refine set.
  std::string refine = "none";
  // Replan during the flight (worlds whose buildings all stay below the flight band): at each
  // step where the GTs served differ from the los_only prediction of the route being flown (a
  // GT woken early by a good fading draw, or left asleep at its hover point by a bad one), plan
  // the GTs still unserved from where the UAV is (HoverPlanner::plan from that state, with
  // replan_ils perturbations) and fly that route if it is the better of the two from here
  // (replan_samples; the objective's time or energy). Measured (docs/planners.md).
  bool replan = true;
  int replan_ils = 100;
  // Flights of each route sampled in the channel's fading model to choose between the current
  // route and the replanned one (the lower mean wins); 0 = compare their los_only flights.
  int replan_samples = 64;
  // Rollout improvement of the route flown (plan/rollout.hpp), at the start and at each replan,
  // where no building reaches the flight band, for the time objective, while at most
  // rollout_max_gts GTs are unserved: "fading" (the default) keeps the improved route when its
  // mean time over replan_samples fading flights is lower than the route's (with los_only
  // fading: when its flight is faster); "los" when its los_only flight is faster; "false"
  // never. Its model wakes a GT only rollout_margin_db above rho_th. Measured (docs/planners.md):
  // paper's city K = 10 over 100 realizations -0.43 +- 0.15 s.
  std::string rollout = "fading";
  double rollout_margin_db = 0.5;
  int rollout_max_gts = 20;
  // Told no map (docs/model.md section 10): a GT's service region holds the positions whose
  // line of sight to it has at least this probability under the city generator's statistics
  // (city/los_probability.hpp). Measured in docs/planners.md.
  double los_probability_min = 0.8;
  // A GT that sleeps through search_after steps where the model says it wakes (the map, the
  // GT's position or the fading was wrong) is searched for: the points of plan::search_point,
  // one per replan, each flown like a hover point, while the other GTs are replanned as before
  // (worlds without buildings in the flight band, with replan).
  bool search = true;
  // Steps a GT may sleep where the model says it wakes before it is searched for.
  int search_after = 4;
  // The effort of each replan. "full": every replan as above (replan_ils perturbations, the
  // exact passes of the hover plan, replan_samples fading flights per route compared).
  // "adaptive" (the default): full while the mission's model is the truth's (the true map and
  // GT positions) and it has not searched; with inexact_samples fading flights, and the exact
  // passes only while at most inexact_exact_max_gts GTs are left, when the model is stated
  // inexact (told no map, or GT positions with an error); and, once the mission searches (its
  // model was found wrong), no perturbation, no exact pass and the los_only flight choosing.
  // A truth run differs from "full" only if it searches (none of results/compare or
  // results/general does). Such missions replan at a large share of their steps, and
  // polishing plans of a model known to be wrong bought nothing measurable: docs/planners.md
  // (K = 40, no map, GTs +-10 and +-50 m).
  std::string replan_effort = "adaptive";
  int inexact_samples = 16;
  // replan_effort=adaptive, the model stated inexact: the hover plan's exact passes only while
  // at most this many GTs are left to plan (their cost grows with the points).
  int inexact_exact_max_gts = 25;
  // Told GT positions with an error of standard deviation sigma per axis (belief.gt_sigma_m),
  // a service position must wake a GT from gt_slack_sigmas x sigma farther away on the ground
  // (plan/coverage.hpp, gt_slack_m). Measured in docs/planners.md.
  double gt_slack_sigmas = 1.0;

  // Every field against its range, naming the field (the OptionSet checks the same ranges for
  // values set by name; this also covers a struct filled in code).
  std::string validate() const {
    auto range = [](const char* name, double v, double lo, double hi) -> std::string {
      if (v >= lo && v <= hi) return "";
      return std::string("ompl option ") + name + " = " + std::to_string(v) +
             " is out of range: must be in [" + std::to_string(lo) + ", " + std::to_string(hi) +
             "]";
    };
    if (objective != "time" && objective != "energy")
      return "ompl option objective = " + objective + ": allowed: time, energy";
    if (planner != "rrtstar" && planner != "informed_rrtstar" && planner != "bitstar")
      return "ompl option planner = " + planner + ": allowed: rrtstar, informed_rrtstar, bitstar";
    for (const auto& e :
         {range("leg_time_s", leg_time_s, 1e-3, 600), range("satisfice", satisfice, 1, 100),
          range("margin_m", margin_m, 0, 50), range("snr_margin_db", snr_margin_db, -10, 30),
          range("deep_margin_db", deep_margin_db, 0, 30), range("cell_m", cell_m, 0.5, 100),
          range("layer_m", layer_m, 0.5, 100), range("candidate_stride", candidate_stride, 1, 100),
          range("improve_rounds", improve_rounds, 0, 1000), range("retries", retries, 0, 100),
          range("ils_iterations", ils_iterations, 0, 1000000),
          range("ils_remove_max", ils_remove_max, 1, 1000),
          range("exact_max_gts", exact_max_gts, 0, 16),
          range("exact_window_gts", exact_window_gts, 0, 16),
          range("alternatives", alternatives, 0, 1000),
          range("goal_samples", goal_samples, 1, 100000), range("range_m", range_m, 0, 1e5),
          range("visible_tries", visible_tries, 0, 1000000),
          range("replan_ils", replan_ils, 0, 1000000),
          range("replan_samples", replan_samples, 0, 100000),
          range("inexact_samples", inexact_samples, 0, 100000),
          range("inexact_exact_max_gts", inexact_exact_max_gts, 0, 100000),
          range("rollout_margin_db", rollout_margin_db, 0, 30),
          range("rollout_max_gts", rollout_max_gts, 0, 100000),
          range("los_probability_min", los_probability_min, 0, 1),
          range("search_after", search_after, 1, 1000),
          range("gt_slack_sigmas", gt_slack_sigmas, 0, 10)})
      if (!e.empty()) return e;
    if (rollout != "false" && rollout != "los" && rollout != "fading")
      return "ompl option rollout = " + rollout + ": allowed: false, los, fading";
    if (replan_effort != "adaptive" && replan_effort != "full")
      return "ompl option replan_effort = " + replan_effort + ": allowed: adaptive, full";
    if (deep_margin_db > 0 && deep_margin_db <= snr_margin_db)
      return "ompl option deep_margin_db = " + std::to_string(deep_margin_db) +
             " must exceed snr_margin_db = " + std::to_string(snr_margin_db) +
             " (every hover waypoint has that margin already), or be 0 for no deep waypoint";
    return "";
  }
};

// Goal of a leg: positions that serve every GT of `gts` (exact); distance = max over the GTs
// of the coverage grid's lower bound; samples = the region's nodes nearest the leg's start.
class RegionGoal final : public ob::GoalSampleableRegion {
 public:
  RegionGoal(const ob::SpaceInformationPtr& si, const plan::Coverage& cov, std::vector<int> gts,
             std::vector<Vec3> samples)
      : ob::GoalSampleableRegion(si),
        cov_(cov),
        gts_(std::move(gts)),
        samples_(std::move(samples)) {
    setThreshold(0.0);
  }
  static Vec3 of(const ob::State* s) {
    const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
    return {v->values[0], v->values[1], v->values[2]};
  }
  bool serves(const Vec3& q) const {
    for (int k : gts_)
      if (!cov_.serves(k, q)) return false;
    return true;
  }
  bool isSatisfied(const ob::State* s) const override { return serves(of(s)); }
  bool isSatisfied(const ob::State* s, double* distance) const override {
    const bool in = serves(of(s));
    if (distance) *distance = in ? 0.0 : distanceGoal(s);
    return in;
  }
  double distanceGoal(const ob::State* s) const override {
    const Vec3 q = of(s);
    if (serves(q)) return 0.0;
    double d = 1e-6;
    for (int k : gts_) d = std::max(d, cov_.distance_lower_bound(k, q));
    return d;
  }
  void sampleGoal(ob::State* s) const override {
    const Vec3& q = samples_[next_++ % samples_.size()];
    auto* v = s->as<ob::RealVectorStateSpace::StateType>();
    v->values[0] = q.x, v->values[1] = q.y, v->values[2] = q.z;
  }
  unsigned int maxSampleCount() const override { return static_cast<unsigned>(samples_.size()); }

 private:
  const plan::Coverage& cov_;
  std::vector<int> gts_;
  std::vector<Vec3> samples_;
  mutable size_t next_ = 0;
};

// Exact motion check: the segment against every inflated box (no sampling resolution).
class BoxMotionValidator final : public ob::MotionValidator {
 public:
  BoxMotionValidator(const ob::SpaceInformationPtr& si, const plan::Obstacles& obs)
      : ob::MotionValidator(si), obs_(obs) {}
  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const bool ok =
        si_->satisfiesBounds(s2) && obs_.segment_free(RegionGoal::of(s1), RegionGoal::of(s2));
    ok ? ++valid_ : ++invalid_;
    return ok;
  }
  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    if (checkMotion(s1, s2)) return true;
    const double t =
        std::max(0.0, obs_.first_contact(RegionGoal::of(s1), RegionGoal::of(s2)) - 1e-6);
    last_valid.second = t;
    if (last_valid.first) si_->getStateSpace()->interpolate(s1, s2, t, last_valid.first);
    return false;
  }

 private:
  const plan::Obstacles& obs_;
};

struct Leg {
  bool ok = false;
  std::string method;      // straight | visible | ompl | failed
  std::vector<Vec3> path;  // waypoints after the leg's start; the last serves the GTs
  double plan_s = 0, length_m = 0, lower_bound_m = 0, nearest_goal_m = 0;
  std::string ompl_status;
};

class Ompl final : public Solver {
 public:
  Ompl() : set_("ompl") {
    ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
    auto& o = o_;
    set_.add("planner", &o.planner, {"rrtstar", "informed_rrtstar", "bitstar"},
             "optimising planner of the legs that need one");
    set_.add("leg_time_s", &o.leg_time_s, 1e-3, 600, "wall time per OMPL leg, s");
    set_.add("satisfice", &o.satisfice, 1, 100,
             "stop a leg once its length <= this x the lower bound (1 = use the whole budget)");
    set_.add("margin_m", &o.margin_m, 0, 50, "clearance from buildings, m");
    set_.add("snr_margin_db", &o.snr_margin_db, -10, 30, "SNR margin of the service regions, dB");
    set_.add("deep_margin_db", &o.deep_margin_db, 0, 30,
             "margin of the fallback waypoint after each hover waypoint, dB; 0 = none");
    set_.add("retries", &o.retries, 0, 100, "fallback hops after the deep waypoint");
    set_.add("cell_m", &o.cell_m, 0.5, 100, "coverage grid: horizontal node spacing, m");
    set_.add("layer_m", &o.layer_m, 0.5, 100, "coverage grid: vertical node spacing, m");
    set_.add("candidate_stride", &o.candidate_stride, 1, 100, "hover candidates: every n-th node");
    set_.add("improve_rounds", &o.improve_rounds, 0, 1000, "hover plan improvement rounds");
    set_.add("ils_iterations", &o.ils_iterations, 0, 1000000,
             "hover plan: iterated-local-search perturbations per start (0 = none)");
    set_.add("ils_remove_max", &o.ils_remove_max, 1, 1000,
             "hover plan: at most this many consecutive points removed per perturbation");
    set_.add("exact_max_gts", &o.exact_max_gts, 0, 16,
             "hover plan: exact search (sets of GTs x last point) when at most this many GTs "
             "are left (worlds without buildings in the flight band); 0 = never");
    set_.add("exact_window_gts", &o.exact_window_gts, 0, 16,
             "hover plan: above exact_max_gts, re-plan windows of consecutive points serving at "
             "most this many GTs exactly; 0 = none");
    set_.add("alternatives", &o.alternatives, 0, 1000,
             "hover plan: fly the best of this many plans (by los_only flight) that is fastest "
             "over replan_samples fading flights, at the start and at each replan");
    set_.add("objective", &o.objective, {"time", "energy"},
             "what the plan minimises: mission time, or propulsion energy ([energy]; the route "
             "is flown at the speed of least energy per metre)");
    set_.add("ils_flown", &o.ils_flown,
             "hover plan: keep a perturbed plan when its los_only flight is faster (else: when "
             "its model cost is lower)");
    set_.add("goal_samples", &o.goal_samples, 1, 100000, "goal states the planners may sample");
    set_.add("range_m", &o.range_m, 0, 1e5, "RRT* extension length, m; 0 = OMPL's default");
    set_.add("visible_tries", &o.visible_tries, 0, 1000000,
             "visible goal nodes tried before OMPL (nearest first)");
    set_.add("simplify", &o.simplify, "PathSimplifier on OMPL's paths");
    set_.add("straight", &o.straight, "skip OMPL when a straight segment reaches the goal");
    set_.add("landing", &o.landing, {"false", "true", "flown"},
             "land each straight leg where whole steps + hover + the way on are least: always, "
             "or (flown) when that route's los_only flight is faster");
    set_.add("replan", &o.replan,
             "replan from the UAV's state when the GTs served differ from the prediction "
             "(worlds without buildings in the flight band)");
    set_.add("replan_ils", &o.replan_ils, 0, 1000000, "perturbations of each replan's hover plan");
    set_.add("replan_samples", &o.replan_samples, 0, 100000,
             "fading samples of the current and the replanned route (0 = los_only flights)");
    set_.add("rollout", &o.rollout, {"false", "los", "fading"},
             "rollout improvement of the route at the start and each replan: kept when its "
             "fading flights (fading) or its los_only flight (los) are faster; false = off");
    set_.add("rollout_margin_db", &o.rollout_margin_db, 0, 30,
             "rollout: its model wakes a GT only this far above rho_th, dB");
    set_.add("rollout_max_gts", &o.rollout_max_gts, 0, 100000,
             "rollout: only while at most this many GTs are unserved");
    set_.add("refine", &o.refine, {"none", "ipopt", "nlopt", "nlopt_cobyla", "ceres"},
             "refine the hover points with this backend before planning the legs");
    set_.add("los_probability_min", &o.los_probability_min, 0, 1,
             "told no map: service regions hold the positions whose line of sight has at least "
             "this probability under the city generator's statistics");
    set_.add("search", &o.search,
             "search for a GT that slept through search_after steps where the model says it "
             "wakes (with replan)");
    set_.add("search_after", &o.search_after, 1, 1000,
             "steps a GT may sleep where the model says it wakes before it is searched for");
    set_.add("replan_effort", &o.replan_effort, {"adaptive", "full"},
             "replans: full always, or adaptive: full while the model is the truth's, "
             "inexact_samples fading flights and the exact passes only while at most "
             "inexact_exact_max_gts GTs are left when it is stated inexact (no map, GT errors), "
             "quick once a search began (no perturbation, no exact pass, los_only choice)");
    set_.add("inexact_exact_max_gts", &o.inexact_exact_max_gts, 0, 100000,
             "replan_effort=adaptive: a replan whose model is stated inexact runs the hover "
             "plan's exact passes only while at most this many GTs are left");
    set_.add("inexact_samples", &o.inexact_samples, 0, 100000,
             "replan_effort=adaptive: fading flights per route compared in a replan whose "
             "model is stated inexact");
    set_.add("gt_slack_sigmas", &o.gt_slack_sigmas, 0, 10,
             "told GT positions with an error of sigma: service positions wake a GT from this "
             "x sigma farther away and see the ground points that far from it");
  }
  Capabilities capabilities() const override { return {false, true, true, true}; }
  OptionSet& options() override { return set_; }
  std::string validate_options() const override { return o_.validate(); }

  Summary prepare(const env::World& told, const Budget&) override {
    const auto t0 = Clock::now();
    // The model world: the one told, or, told no map, the same with the believed line of sight
    // of the generator's statistics (plan/sight.hpp); everything below plans in it.
    model_.reset();
    const double slack = o_.gt_slack_sigmas * told.gt_sigma_m;
    if (!told.map_known || slack > 0) {
      std::optional<city::LosProbability> prob;
      if (!told.map_known) prob.emplace(told.params.city);
      auto sight = std::make_shared<plan::BelievedSight>(
          told.city.gts(), prob, o_.los_probability_min,
          told.map_known ? std::optional<city::City>(told.city) : std::nullopt, slack);
      model_ = std::make_unique<env::World>(told.params, told.city.with_sight(sight));
      model_->map_known = told.map_known;
      model_->gt_sigma_m = told.gt_sigma_m;
    }
    const env::World& w = model_ ? *model_ : told;
    plan::CoverageOptions co;
    co.margin_db = o_.snr_margin_db;
    co.cell_m = o_.cell_m;
    co.layer_m = o_.layer_m;
    co.clearance_m = o_.margin_m;
    co.gt_slack_m = slack;
    cov_ = std::make_unique<plan::Coverage>(w, co);
    obs_ = std::make_unique<plan::Obstacles>(w.city, w.params.uav.z_min_m, o_.margin_m);
    raw_ = std::make_unique<plan::Obstacles>(w.city, w.params.uav.z_min_m, 0.0);
    plan::HoverOptions ho;
    ho.candidate_stride = o_.candidate_stride;
    ho.improve_rounds = o_.improve_rounds;
    ho.ils_iterations = o_.ils_iterations;
    ho.ils_remove_max = o_.ils_remove_max;
    ho.ils_flown = o_.ils_flown;
    // Where buildings reach the flight band the legs bend around them and the exact search's
    // straight whole-step legs mislead (high-rise K = 10: 118.7 -> 119.6 s): there it is off.
    const bool open_band = obs_->boxes().empty();
    ho.exact_max_gts = open_band ? o_.exact_max_gts : 0;
    ho.exact_window_gts = open_band ? o_.exact_window_gts : 0;
    // Only where the route is replanned (and so chosen by fading flights).
    fading_choice_ = open_band && o_.replan && o_.replan_samples > 0 && o_.alternatives > 1 &&
                     w.params.channel.fading == scenario::Fading::kRician;
    ho.alternatives = fading_choice_ ? o_.alternatives : 0;
    ho.objective = o_.objective == "energy" ? plan::Objective::kEnergy : plan::Objective::kTime;
    hover_ = std::make_unique<plan::HoverPlanner>(w, *cov_, ho);
    los_model_ = &w.los_model;
    Summary s;
    s.iterations = 1;
    nlohmann::json cover = nlohmann::json::array();
    for (const auto& h : hover_->cover())
      cover.push_back({{"position", vec(h.position)}, {"gts", h.gts}, {"hover_s", h.hover_s}});
    s.extra = {{"coverage", cov_->stats()},
               {"obstacles", obs_->boxes().size()},
               {"candidates", hover_->candidate_count()},
               {"cover", cover},
               {"uncovered", hover_->uncovered()}};
    const auto& un = hover_->uncovered();
    s.message = std::to_string(hover_->cover().size()) + " hover points cover " +
                std::to_string(w.city.gt_count() - static_cast<int>(un.size())) + " of " +
                std::to_string(w.city.gt_count()) + " GTs; " +
                std::to_string(obs_->boxes().size()) + " buildings reach the flight band";
    if (!un.empty()) {
      s.status = Status::kApproximate;
      s.message += "; no service position clear of buildings for " + std::to_string(un.size()) +
                   " GTs (the follower's fallback tries them)";
    }
    // Which legs OMPL plans: none where no roof reaches the flight band (every leg is a
    // straight segment then, and OMPL is never called), else those a straight segment cannot
    // fly (each run's info counts them: ompl_legs).
    s.decided_by = std::string("hover plan (coverage regions") +
                   (!told.map_known ? ", line-of-sight probability >= " +
                                          num(o_.los_probability_min) + " with no map"
                                    : std::string()) +
                   (slack > 0 ? ", GTs up to " + num(slack) + " m from their given positions"
                              : std::string()) +
                   ", local search" +
                   (o_.rollout != "false" && open_band ? ", rollout" : "") +
                   (o_.search && o_.replan && open_band ? ", search for GTs left asleep" : "") +
                   (o_.refine != "none" ? ", hover points refined by " + o_.refine : "") +
                   "); legs: " +
                   (!o_.straight ? "OMPL " + o_.planner + " for every leg"
                    : open_band      ? std::string("straight segments, OMPL not called (no "
                                                   "building reaches the flight band)")
                                     : "straight where clear, else OMPL " + o_.planner +
                                      " around buildings");
    s.extra["prepare_s"] = since(t0);
    return s;
  }

  Episode episode(const env::World& told, const env::Realization& r) const override {
    const auto t0 = Clock::now();
    const env::World& w = model_ ? *model_ : told;
    // The objective: the route is flown at the hover planner's cruise speed (v_max for time),
    // and plans are compared by the los_only flight's time or energy (flown()).
    const double cruise = hover_->cruise_mps();
    auto hp = hover_->plan(r.start);
    const plan::HoverPlan hp_plain = hp;
    const double hover_plan_s = since(t0);
    nlohmann::json refined = nullptr;
    if (o_.refine != "none" && !hp.points.empty()) refined = refine_points(w, r.start, hp);
    const plan::LosStart from0{r.start, {}, 0};
    nlohmann::json chosen = nullptr;
    Planned best = start_route(w, from0, hp_plain, chosen);
    nlohmann::json searched = nullptr, plan_info = hp.to_json();
    if (o_.ils_iterations > 0 && !obs_->empty()) searched = check_search(w, from0, best, plan_info);
    nlohmann::json refined_info = refined;
    if (!refined.is_null()) check_refined(w, from0, hp, best, refined_info);
    nlohmann::json rolled = nullptr;
    roll_out_start(w, from0, best, rolled);
    auto& route = best.route;
    const auto& legs = best.legs;
    const int replanned = best.replanned;
    const auto& sim = best.sim;
    Episode ep;
    ep.plan_s = since(t0);
    int ompl_legs = 0, failed = 0;
    nlohmann::json jl = legs_info(legs, ompl_legs, failed);
    nlohmann::json jr = nlohmann::json::array();
    for (const auto& wp : route) jr.push_back({{"position", vec(wp.position)}, {"gts", wp.gts}});
    ep.info = {{"hover_plan", plan_info},
               {"refine", refined_info},
               {"search_check", searched},
               {"fading_choice", chosen},
               {"rollout", rolled},
               {"hover_plan_s", hover_plan_s},
               {"legs", jl},
               {"ompl_legs", ompl_legs},
               {"failed_legs", failed},
               {"replanned_legs", replanned},
               {"route", jr},
               {"route_length_m", plan::route_length(r.start, route)},
               {"planned",
                {{"served", sim.served_count},
                 {"steps", sim.steps},
                 {"mission_time_s", sim.mission_time_s},
                 {"flight_m", sim.flight_m},
                 {"violations", sim.violations}}},
               {"plan_s", ep.plan_s}};
    if (o_.replan && obs_->empty())
      ep.policy = replanning(w, std::move(route), sim.served_by_step);
    else
      ep.policy =
          plan::follow_route(std::move(route), std::numeric_limits<double>::quiet_NaN(), cruise);
    return ep;
  }

 private:
  // A point clear of the inflated boxes near a start that lies within margin_m of a building,
  // reachable by a segment that clears the real buildings.
  std::optional<Vec3> escape(const env::World& w, const Vec3& q) const {
    const auto& u = w.params.uav;
    const double D = w.params.city.area_m;
    for (double r : {1.0, 2.0, 4.0, 8.0, 16.0, 32.0}) {
      const double step = r * (o_.margin_m + 0.5);
      std::vector<Vec3> dirs = {{0, 0, 1}, {0, 0, -1}};
      for (int a = 0; a < 16; ++a)
        dirs.push_back({std::cos(a * 0.39269908169872414), std::sin(a * 0.39269908169872414), 0});
      for (const Vec3& d : dirs) {
        Vec3 e = q + step * d;
        e.x = std::clamp(e.x, 0.0, D), e.y = std::clamp(e.y, 0.0, D);
        e.z = std::clamp(e.z, u.z_min_m, u.z_max_m);
        if (obs_->point_free(e) && raw_->segment_free(q, e)) return e;
      }
    }
    return std::nullopt;
  }

  // The follower may leave the hover waypoint route[first] (and its fallbacks, up to end)
  // toward `next` from any point of their incoming segments, the first from `from` (where the
  // los_only rollout starts that segment): all those segments must be clear.
  bool tail_safe(const plan::Route& route, int first, int end, const Vec3& from,
                 const Vec3& next) const {
    const double step = std::max(0.25, o_.margin_m / 2);
    Vec3 prev = from;
    for (int i = first; i < end; ++i) {
      if (!obs_->fan_free(prev, route[i].position, next, step)) return false;
      prev = route[i].position;
    }
    return true;
  }

  // Fallback waypoints after a hover waypoint c serving gts, for when fading keeps a GT
  // asleep there (the follower skips each once its GTs are served, so in the los_only mode they
  // cost nothing): first the nearest candidate with every GT deep_margin_db above rho_th
  // (unless c has that margin), then `retries` hops of about one candidate spacing to the
  // nearest other such candidates, each a new fading draw. When no other candidate serves the
  // whole set (a small intersection of regions), one deep point per GT instead, each tagged
  // with its GT alone. Every hop is a clear segment.
  plan::Route fallback_points(const std::vector<int>& gts, const Vec3& c) const {
    plan::Route out;
    const double need = los_model_->threshold() * std::pow(10.0, o_.deep_margin_db / 10);
    std::vector<Vec3> used = {c};
    auto hop = [&](const std::vector<int>& set, const Vec3& from) -> std::optional<Vec3> {
      auto min_snr = [&](const Vec3& q) {
        double s = std::numeric_limits<double>::infinity();
        for (int k : set) s = std::min(s, los_model_->rho1_los_only(q, k, true));
        return s;
      };
      double best = std::numeric_limits<double>::infinity(), best_deep = best;
      std::optional<Vec3> pick, pick_deep;
      for (int cand : hover_->candidates_serving(set)) {
        const Vec3& q = hover_->candidate(cand);
        const double d2 = dist2(q, from);
        if (d2 >= best && d2 >= best_deep) continue;
        if (std::any_of(used.begin(), used.end(), [&](const Vec3& u) { return dist2(u, q) < 1; }))
          continue;
        if (!obs_->segment_free(from, q)) continue;
        if (d2 < best) best = d2, pick = q;
        if (d2 < best_deep && min_snr(q) >= need) best_deep = d2, pick_deep = q;
      }
      return pick_deep ? pick_deep : pick;
    };
    auto c_snr = std::numeric_limits<double>::infinity();
    for (int k : gts) c_snr = std::min(c_snr, los_model_->rho1_los_only(c, k, true));
    const int hops = (o_.deep_margin_db > 0 && c_snr < need ? 1 : 0) + o_.retries;
    Vec3 last = c;
    for (int i = 0; i < hops; ++i) {
      const auto d = hop(gts, last);
      if (!d) break;
      out.push_back({*d, gts});
      used.push_back(*d), last = *d;
    }
    if (out.empty() && gts.size() > 1 && hops > 0)
      for (int k : gts)
        if (const auto d = hop({k}, last)) {
          out.push_back({*d, {k}});
          used.push_back(*d), last = *d;
        }
    return out;
  }

  struct Planned {
    plan::Route route;
    std::vector<Leg> legs;
    int replanned = 0;
    plan::LosFlight sim;
  };
  // The route being flown (its los_only flight), when a replan chooses.
  struct Current {
    const plan::Route* route;
    const plan::LosFlight* sim;
  };
  struct Choice {
    std::optional<Planned> planned;  // empty: the current route (or hp's own best) stays
    int index = -1;                  // of hp.alternatives; -1 = the current route / hp's best
    double mean = 0;                 // its mean time (or energy) over the fading flights
    bool landed = false;             // landing=flown: the pick's route with landing points
  };
  // Among hp's alternatives (and the current route, if any), the route whose replan_samples
  // fading flights from `from` (common seeds drawn from `seed`, never a realization's draws)
  // have the least mean mission time (or energy); routes serving fewer GTs in their los_only
  // flight than the best of them are not considered. Ties go to the current route, then to the
  // earlier alternative (hp's own best is the first).
  Choice choose(const env::World& w, const plan::LosStart& from, const plan::HoverPlan& hp,
                std::optional<Current> current, std::uint64_t seed, int samples = -1) const {
    const double cruise = hover_->cruise_mps();
    const bool energy = o_.objective == "energy";
    if (samples < 0) samples = o_.replan_samples;
    auto mean = [&](const plan::Route& route) {
      const auto m = plan::mean_flight(w, from, route, samples, seed, cruise);
      return energy ? m.energy_j : m.time_s;
    };
    // With landing=flown, at a replan (current given) the alternatives' routes are built
    // without landing points and only the pick's with them too, kept if its fading flights are
    // faster: building both for every alternative at every replan cost up to 0.7 s more per
    // realization at K = 40 (docs/planners.md). At the start each route is the faster of both.
    const bool land_pick = o_.landing == "flown" && !energy && current.has_value();
    auto alternative = [&](size_t i) {
      plan::HoverPlan h = hp;
      h.points = hp.alternatives[i];
      h.alternatives.clear();
      return h;
    };
    std::vector<Planned> cands;
    for (size_t i = 0; i < hp.alternatives.size(); ++i)
      cands.push_back(land_pick ? plan_route(w, from, alternative(i), false)
                                : plan_route(w, from, alternative(i)));
    int most = current ? current->sim->served_count : 0;
    for (const auto& c : cands) most = std::max(most, c.sim.served_count);
    Choice out;
    double best = std::numeric_limits<double>::infinity();
    if (current && current->sim->served_count == most) best = mean(*current->route);
    for (size_t i = 0; i < cands.size(); ++i) {
      if (cands[i].sim.served_count < most) continue;
      const double t = mean(cands[i].route);
      if (t < best - 1e-9) best = t, out.index = static_cast<int>(i), out.planned = std::move(cands[i]);
    }
    if (land_pick && out.planned) {
      Planned landed = plan_route(w, from, alternative(static_cast<size_t>(out.index)), true);
      if (landed.sim.served_count == most) {
        if (const double t = mean(landed.route); t < best - 1e-9) {
          best = t;
          out.planned = std::move(landed);
          out.landed = true;
        }
      }
    }
    out.mean = best;
    return out;
  }

  // The route of a hover plan from a mission's state (the start, or a state under way): legs,
  // fallback waypoints, and its los_only flight.
  Planned plan_route(const env::World& w, const plan::LosStart& from,
                     const plan::HoverPlan& hp) const {
    const bool energy = o_.objective == "energy";
    // Landing points are priced in time only (the energy route keeps its points).
    if (o_.landing != "flown" || energy) return plan_route(w, from, hp, o_.landing == "true");
    Planned plain = plan_route(w, from, hp, false), landed = plan_route(w, from, hp, true);
    const bool keep = landed.sim.served_count > plain.sim.served_count ||
                      (landed.sim.served_count == plain.sim.served_count &&
                       landed.sim.mission_time_s < plain.sim.mission_time_s - 1e-9);
    return keep ? std::move(landed) : std::move(plain);
  }
  // The same with landing points (OmplOptions::landing) on or off.
  Planned plan_route(const env::World& w, const plan::LosStart& from, const plan::HoverPlan& hp,
                     bool landing) const {
    const bool energy = o_.objective == "energy";
    const double cruise = hover_->cruise_mps();
    plan::Route route;
    std::vector<Leg> legs;
    Vec3 pos = from.position;
    std::vector<char> served = from.served;
    served.resize(w.city.gt_count(), 0);
    if (!obs_->point_free(pos)) {
      if (auto e = escape(w, pos)) {
        route.push_back({*e, {}});
        pos = *e;
      }
    }
    // The route's tail of the previous hover point: [first index, end) and whether it can be
    // skipped (tagged), for the fan test against the next leg's first waypoint.
    int prev_first = -1, prev_end = -1, replanned = 0;
    bool prev_tagged = false;
    Vec3 prev_from;  // where the UAV starts the previous hover waypoint's last segment
    auto unserved = [&](const plan::HoverPoint& h) {
      std::vector<int> out;
      for (int k : h.gts)
        if (!served[k]) out.push_back(k);
      return out;
    };
    // A leg into the route: its waypoints, its hover waypoint tagged with gts and (with
    // fallbacks) the fallback waypoints; then the UAV's position and the GTs served once the
    // follower has passed them (the los_only flight). True when that flight ended the episode.
    auto append = [&](Leg leg, const std::vector<int>& gts, bool fallbacks) {
      for (size_t i = 0; i + 1 < leg.path.size(); ++i) route.push_back({leg.path[i], {}});
      prev_from = leg.path.size() > 1 ? leg.path[leg.path.size() - 2] : pos;
      prev_first = static_cast<int>(route.size());
      route.push_back({leg.path.back(), gts});
      if (fallbacks)
        for (auto& d : fallback_points(gts, leg.path.back())) route.push_back(std::move(d));
      prev_end = static_cast<int>(route.size());
      prev_tagged = true;
      legs.push_back(std::move(leg));
      const auto f = plan::fly_los_only(w, from, route, prev_end - 1, cruise);
      pos = f.position;
      served = f.served;
      return f.done;
    };
    for (size_t hi = 0; hi < hp.points.size(); ++hi) {
      const auto& h = hp.points[hi];
      std::vector<int> gts = unserved(h);
      if (gts.empty()) continue;
      Vec3 target = h.position;
      if (h.candidate == kSearchCandidate) {
        // A search point: flown to as it is; the GT's next point comes with the next replan.
        Leg leg;
        leg.ok = true;
        leg.method = "search";
        leg.path = {target};
        leg.length_m = dist(pos, target);
        if (append(std::move(leg), gts, false)) break;
        continue;
      }
      if (landing && !energy && obs_->segment_free(pos, target)) {
        // Priced in whole steps from where the UAV is (plan/hover.hpp, landing()).
        const Vec3* next = hi + 1 < hp.points.size() ? &hp.points[hi + 1].position : nullptr;
        double cost = 0;
        const int c = hover_->landing(
            pos, gts, next, [&](const Vec3& q) { return obs_->segment_free(pos, q); }, &cost);
        if (c >= 0 && cost < hover_->landing_cost(pos, gts, next, target) - 1e-9)
          target = hover_->candidate(c);
      }
      Leg leg = plan_leg(w, pos, gts, target);
      if (!leg.ok) {
        legs.push_back(std::move(leg));
        continue;
      }
      // Where buildings reach the band, check where the follower may leave the previous hover
      // waypoint c for this leg's first point. Skippable c: from any point of its incoming
      // segment and of its fallback hops; if that fails, c is always flown, the leg starts at c
      // (re-planned unless c sees its first point), and the fallbacks return to c.
      if (!obs_->empty() && prev_first >= 0) {
        if (prev_tagged && !tail_safe(route, prev_first, prev_end, prev_from, leg.path.front())) {
          route[prev_first].gts.clear();
          prev_tagged = false;
          const auto f = plan::fly_los_only(w, from, route, prev_first, cruise);
          pos = f.position;
          served = f.served;
          gts = unserved(h);
          if (gts.empty()) continue;
          if (!obs_->segment_free(pos, leg.path.front())) {
            ++replanned;
            leg = plan_leg(w, pos, gts, h.position);
            if (!leg.ok) {
              legs.push_back(std::move(leg));
              continue;
            }
          }
        }
        if (!prev_tagged && prev_end > prev_first + 1) {
          // After the fallbacks (used only if a GT stayed asleep at c), back to c, whence the
          // leg starts; a waypoint where the UAV already is costs no step.
          const Vec3 c = route[prev_first].position;
          int keep = prev_end;
          while (keep > prev_first + 1 && !obs_->segment_free(route[keep - 1].position, c)) --keep;
          route.erase(route.begin() + keep, route.begin() + prev_end);
          if (keep > prev_first + 1) route.push_back({c, {}});
          prev_end = static_cast<int>(route.size());
        }
      }
      if (append(std::move(leg), gts, true)) break;
    }
    const auto sim = plan::fly_los_only(w, from, route, -1, cruise);
    return Planned{std::move(route), std::move(legs), replanned, sim};
  
  }

  // The follower of `route`, replanning (OmplOptions::replan) at every step where the count of
  // GTs served differs from `predicted` (the los_only flight's count after each step): until
  // then a rician flight is at the positions of the los_only one, since the follower's actions
  // depend only on the position and the GTs served. With OmplOptions::search, a GT that slept
  // through search_after steps where the model world says it wakes (with a margin), or through
  // its search point, is searched for at its next search point: the mission's
  // own model world (a copy of w whose sight rule believes that GT's link clear only there) is
  // planned in from then on, and the replan also runs then.
  env::Policy replanning(const env::World& w, plan::Route route, std::vector<int> predicted) const {
    auto st = std::make_shared<Mission>();
    st->follow = plan::follow_route(route, std::numeric_limits<double>::quiet_NaN(),
                                    hover_->cruise_mps(), st->tail);
    st->route = std::move(route);
    st->predicted = std::move(predicted);
    st->missed.assign(w.city.gt_count(), 0);
    st->search.assign(w.city.gt_count(), -1);
    // A GT the model cannot serve from anywhere (no candidate) is searched for from the first
    // step on.
    for (int k : hover_->uncovered()) st->missed[k] = o_.search_after;
    return [this, &w, st](const env::Env& e) -> env::Action {
      st->next = plan::next_waypoint(e, st->route, st->next);
      const int i = e.step_index() - st->base;
      bool deviated = i > 0 && (i > static_cast<int>(st->predicted.size()) ||
                                st->predicted[i - 1] != e.served_count());
      if (o_.search && update_searches(w, *st, e)) deviated = true;
      if (deviated) replan(w, *st, e);
      return st->follow(e);
    };
  }

  // A mission under way with replanning: the route flown and its prediction, the follower
  // mirrored, and what the search knows.
  struct Mission {
    plan::Route route;
    size_t next = 0;  // the follower's waypoint, mirrored (its skip rule)
    env::Policy follow;
    std::vector<int> predicted;
    int base = 0;             // the step at which the route began
    std::vector<int> missed;  // per GT: steps it slept where the model says it wakes
    std::vector<int> search;  // per GT: its search point index, -1 = not searched
    std::shared_ptr<plan::BelievedSight> sight;  // the mission's sight rule, once searching
    std::unique_ptr<env::World> world;           // the mission's model world, once searching
    // The follower's tail search, kept across the followers of successive routes.
    std::shared_ptr<std::vector<int>> tail = std::make_shared<std::vector<int>>();
  };

  // OmplOptions::search at e's state: counts, for each GT asleep, a missed chance where the
  // model world w says it wakes with the smaller of the hover points' and the rollout's
  // margins (about 0.65 a step or more in the rician mode), or at its search point; a GT that
  // missed search_after chances (its search point: one) is searched for at its next search
  // point. True when one was.
  bool update_searches(const env::World& w, Mission& st, const env::Env& e) const {
    if (e.step_index() == 0) return false;
    const auto& model = w.los_model;
    const double sure = model.threshold() *
                        std::pow(10.0, std::min(o_.snr_margin_db, o_.rollout_margin_db) / 10);
    const Vec3 q = e.position();
    bool moved = false;
    for (int k = 0; k < e.gt_count(); ++k) {
      if (e.served(k)) continue;
      const bool searched = st.search[k] >= 0;
      st.missed[k] += searched ? dist2(q, *st.sight->search_point(k)) < 1.0
                               : model.rho1_los_only(q, k, w.city.sees(k, q)) >= sure;
      if (st.missed[k] < (searched ? 1 : o_.search_after)) continue;
      if (!st.world) {
        // The mission's own model world: w's, with a sight rule of its own.
        const auto* base = dynamic_cast<const plan::BelievedSight*>(w.city.sight());
        st.sight = std::make_shared<plan::BelievedSight>(
            w.city.gts(), base ? base->probability() : std::nullopt, base ? base->p_min() : 0.0,
            base ? base->map() : std::nullopt, base ? base->slack_m() : 0.0);
        st.world = std::make_unique<env::World>(w.params, w.city.with_sight(st.sight));
        st.world->map_known = w.map_known;
      }
      const double z = w.params.uav.z_max_m;
      st.sight->set_search(k, plan::search_point(w.city.gt(k), ++st.search[k], z,
                                                 plan::search_ring_m(e, z), w.params.city.area_m));
      st.missed[k] = 0;
      moved = true;
    }
    return moved;
  }

  // The replan at e's state: the GTs neither served nor searched for planned from where the UAV
  // is (HoverPlanner::plan with replan_ils), each searched GT's point inserted where it
  // lengthens the plan least, and the route of that plan flown if it beats the rest of the
  // current one (fading flights, or the los_only flight), then improved by rollout while the
  // mission has not searched. Sets st's route, prediction and follower.
  void replan(const env::World& w, Mission& st, const env::Env& e) const {
    const double cruise = hover_->cruise_mps();
    const bool energy = o_.objective == "energy";
    const env::World& m = st.world ? *st.world : w;
    const Vec3 q = e.position();
    plan::LosStart from{q, std::vector<char>(e.gt_count()), e.step_index()};
    for (int k = 0; k < e.gt_count(); ++k) from.served[k] = e.served(k);
    plan::Route rest(st.route.begin() + static_cast<std::ptrdiff_t>(st.next), st.route.end());
    auto old = plan::fly_los_only(m, from, rest, -1, cruise);
    plan::LosStart from_plan = from;
    for (int k = 0; k < e.gt_count(); ++k)
      if (st.search[k] >= 0) from_plan.served[k] = 1;
    // OmplOptions::replan_effort: full while the model is the truth's; lighter when it is
    // stated inexact (no map, GT positions with an error); quick once it was found wrong.
    const bool adaptive = o_.replan_effort == "adaptive";
    const bool quick = adaptive && st.world;
    const bool stated = adaptive && !quick && (!w.map_known || w.gt_sigma_m > 0);
    const int samples = stated ? std::min(o_.replan_samples, o_.inexact_samples) : o_.replan_samples;
    int left = 0;
    for (char c : from_plan.served) left += c == 0;
    const bool exact = !quick && (!stated || left <= o_.inexact_exact_max_gts);
    auto fresh_plan = hover_->plan(from_plan, quick ? 0 : o_.replan_ils, exact);
    if (st.sight) add_searches(fresh_plan, q, e, *st.sight);
    // Common seeds for the fading flights of every route compared, drawn from the state (not
    // the realization).
    const std::uint64_t seed =
        util::hash_draw(static_cast<std::uint64_t>(e.step_index()),
                        std::bit_cast<std::uint64_t>(q.x), std::bit_cast<std::uint64_t>(q.y));
    if (fading_choice_ && !quick && samples > 0) {
      // The route being flown and the new plan's alternatives, by fading flights.
      auto c = choose(m, from, fresh_plan, Current{&rest, &old}, seed, samples);
      if (c.planned) {
        rest = std::move(c.planned->route);
        old = std::move(c.planned->sim);
      }
    } else {
      Planned fresh = plan_route(m, from, fresh_plan);
      bool better = fresh.sim.served_count > old.served_count ||
                    (fresh.sim.served_count == old.served_count &&
                     (energy ? fresh.sim.energy_j < old.energy_j - 1e-6
                             : fresh.sim.mission_time_s < old.mission_time_s - 1e-9));
      if (!quick && samples > 0 && fresh.sim.served_count == old.served_count) {
        const auto a = plan::mean_flight(m, from, fresh.route, samples, seed, cruise);
        const auto b = plan::mean_flight(m, from, rest, samples, seed, cruise);
        better = energy ? a.energy_j < b.energy_j - 1e-6 : a.time_s < b.time_s - 1e-9;
      }
      if (better) {
        rest = std::move(fresh.route);
        old = std::move(fresh.sim);
      }
    }
    // The rollout polishes a route for a model it can trust; once a GT slept where the model
    // said it would wake, the mission stops polishing (measured: GTs +-50 m, K = 25, 1.0 s less
    // planning per realization, no slower).
    if (!st.world)
      if (auto alt = rolled_out(m, from, rest, old, seed ^ 0x7011, nullptr, samples))
        rest = std::move(alt->route), old = std::move(alt->sim);
    st.route = std::move(rest);
    st.next = 0;
    st.predicted = std::move(old.served_by_step);
    st.base = e.step_index();
    st.follow =
        plan::follow_route(st.route, std::numeric_limits<double>::quiet_NaN(), cruise, st.tail);
  }

  // The search point of each GT searched for (sight) and not yet served, inserted into hp's
  // points and each of its alternatives where it adds the least flight from `from`.
  static void add_searches(plan::HoverPlan& hp, const Vec3& from, const env::Env& e,
                           const plan::BelievedSight& sight) {
    std::vector<plan::HoverPoint> extra;
    for (int k = 0; k < e.gt_count(); ++k)
      if (!e.served(k) && sight.searched(k)) {
        plan::HoverPoint h;
        h.position = *sight.search_point(k);
        h.gts = {k};
        h.candidate = kSearchCandidate;
        extra.push_back(std::move(h));
      }
    auto insert = [&](std::vector<plan::HoverPoint>& pts) {
      for (const auto& h : extra) {
        size_t at = pts.size();
        double best = std::numeric_limits<double>::infinity();
        for (size_t j = 0; j <= pts.size(); ++j) {
          const Vec3& a = j == 0 ? from : pts[j - 1].position;
          const double add = dist(a, h.position) +
                             (j < pts.size() ? dist(h.position, pts[j].position) -
                                                   dist(a, pts[j].position)
                                             : 0.0);
          if (add < best - 1e-9) best = add, at = j;
        }
        pts.insert(pts.begin() + static_cast<std::ptrdiff_t>(at), h);
      }
    };
    insert(hp.points);
    for (auto& alt : hp.alternatives) insert(alt);
  }

  // OmplOptions::rollout: the route improved by rollout (plan/rollout.hpp) from `from`, with
  // its los_only flight, if it applies there and is kept (compared with the route's `sim`;
  // fading flights seeded from `seed`); else nothing. info (if given) receives what it did.
  struct Rolled {
    plan::Route route;
    plan::LosFlight sim;
  };
  std::optional<Rolled> rolled_out(const env::World& w, const plan::LosStart& from,
                                   const plan::Route& route, const plan::LosFlight& sim,
                                   std::uint64_t seed, nlohmann::json* info,
                                   int samples = -1) const {
    if (samples < 0) samples = o_.replan_samples;
    if (o_.rollout == "false" || !obs_->empty() || o_.objective != "time") return std::nullopt;
    int unserved = w.city.gt_count();
    for (char c : from.served) unserved -= c != 0;
    if (unserved > o_.rollout_max_gts) return std::nullopt;
    const double cruise = hover_->cruise_mps();
    plan::RolloutOptions ro;
    ro.wake_margin_db = o_.rollout_margin_db;
    plan::RolloutStats rs;
    Rolled alt{plan::rollout_route(w, from, route, ro, cruise, &rs), sim};
    // No move changed: the model's flight is the route's own, and the route stays.
    if (rs.changed > 0) alt.sim = plan::fly_los_only(w, from, alt.route, -1, cruise);
    bool keep = rs.changed > 0 && alt.sim.served_count >= sim.served_count;
    const bool fading = o_.rollout == "fading" && samples > 0 &&
                        w.params.channel.fading == scenario::Fading::kRician;
    double mean_alt = alt.sim.mission_time_s, mean_route = sim.mission_time_s;
    if (keep && fading) {
      mean_alt = plan::mean_flight(w, from, alt.route, samples, seed, cruise).time_s;
      mean_route = plan::mean_flight(w, from, route, samples, seed, cruise).time_s;
    }
    keep = keep && mean_alt < mean_route - 1e-9;
    if (info)
      *info = {{"changed_steps", rs.changed}, {"steps", rs.steps}, {"plays", rs.plays},
               {"model_route_s", rs.base_s}, {"model_improved_s", rs.improved_s},
               {fading ? "mean_route_s" : "los_route_s", mean_route},
               {fading ? "mean_improved_s" : "los_improved_s", mean_alt}, {"kept", keep}};
    if (!keep) return std::nullopt;
    return alt;
  }

  // The objective's measure of a los_only flight: its time, or its energy.
  double flown(const plan::LosFlight& f) const {
    return o_.objective == "energy" ? f.energy_j : f.mission_time_s;
  }

  // OmplOptions::refine: hp's points refined from `start`; what the refinement did.
  nlohmann::json refine_points(const env::World& w, const Vec3& start, plan::HoverPlan& hp) const {
    // Refinement moves the points to shorten flight + hover time with every GT kept in
    // range and in line of sight; a point that lands too close to a tall building keeps
    // its place.
    refine::RefineInput in;
    in.start = start;
    for (const auto& h : hp.points) {
      in.points.push_back(h.position);
      in.gts.push_back(h.gts);
    }
    refine::RefineOptions ro;
    ro.backend = o_.refine;
    ro.margin_db = o_.snr_margin_db;
    const auto res = refine::refine(w, in, ro);
    int kept = 0;
    for (size_t i = 0; i < hp.points.size(); ++i) {
      if (obs_->point_free(res.points[i]))
        hp.points[i].position = res.points[i];
      else
        ++kept;
    }
    return {{"backend", res.backend},
            {"status", res.status},
            {"iterations", res.iterations},
            {"wall_s", res.wall_s},
            {"cost_before_s", res.cost_before_s},
            {"cost_after_s", res.cost_after_s},
            {"repaired", res.repaired},
            {"kept_near_buildings", kept}};
  }

  // The route of hp_plain from the start: with the fading choice (fading_choice_), the one of
  // its alternatives chosen by fading flights (chosen receives what choose() did), else its own.
  Planned start_route(const env::World& w, const plan::LosStart& from0,
                      const plan::HoverPlan& hp_plain, nlohmann::json& chosen) const {
    const bool energy = o_.objective == "energy";
    const Vec3& start = from0.position;
    // With the fading choice, hp_plain's own route is among its alternatives' (the first), so
    // it is built here only when no choice is made.
    std::optional<Planned> picked;
    if (fading_choice_) {
      const std::uint64_t seed = util::hash_draw(0x5e1ec7, std::bit_cast<std::uint64_t>(start.x),
                                                 std::bit_cast<std::uint64_t>(start.y),
                                                 std::bit_cast<std::uint64_t>(start.z));
      auto c = choose(w, from0, hp_plain, std::nullopt, seed);
      chosen = {{"alternatives", hp_plain.alternatives.size()},
                {"picked", c.index},
                {"landed", c.landed},
                {energy ? "mean_energy_j" : "mean_time_s", c.mean}};
      if (c.planned) picked = std::move(*c.planned);
    }
    return picked ? std::move(*picked) : plan_route(w, from0, hp_plain);
  }

  // The search's plan is cheaper by its own measure (straight-line flight), but where legs
  // bend around buildings the flown route can be slower (measured in high-rise, K = 40:
  // 209.6 s against 203.2 s without the search): the route of the plan without the search is
  // built too, and the faster los_only flight is kept (in best, its plan's JSON in plan_info).
  // Returns what it did.
  nlohmann::json check_search(const env::World& w, const plan::LosStart& from0, Planned& best,
                              nlohmann::json& plan_info) const {
    const auto hp_local = hover_->plan(from0.position, 0);
    Planned alt = plan_route(w, from0, hp_local);
    const bool keep =
        alt.sim.served_count > best.sim.served_count ||
        (alt.sim.served_count == best.sim.served_count && flown(alt.sim) < flown(best.sim));
    nlohmann::json searched = {{"flown_with_search_s", best.sim.mission_time_s},
                               {"flown_without_search_s", alt.sim.mission_time_s},
                               {"kept", keep ? "without_search" : "with_search"}};
    if (keep) {
      best = std::move(alt);
      plan_info = hp_local.to_json();
    }
    return searched;
  }

  // The route of the refined plan hp against best; refined_info receives the comparison.
  void check_refined(const env::World& w, const plan::LosStart& from0, const plan::HoverPlan& hp,
                     Planned& best, nlohmann::json& refined_info) const {
    // Keep the refined plan only if the los_only flight of it is no slower: the refinement's
    // model serves GTs at the points only, while the environment serves them en route.
    Planned alt = plan_route(w, from0, hp);
    refined_info["flown_before_s"] = best.sim.mission_time_s;
    refined_info["flown_after_s"] = alt.sim.mission_time_s;
    refined_info["kept"] =
        alt.sim.served_count >= best.sim.served_count && flown(alt.sim) <= flown(best.sim);
    if (refined_info["kept"].get<bool>()) best = std::move(alt);
  }

  // OmplOptions::rollout at the start: best's route improved by rolled_out(), seeded from the
  // start; rolled receives what it did.
  void roll_out_start(const env::World& w, const plan::LosStart& from0, Planned& best,
                      nlohmann::json& rolled) const {
    const Vec3& start = from0.position;
    const std::uint64_t seed = util::hash_draw(0x7011, std::bit_cast<std::uint64_t>(start.x),
                                               std::bit_cast<std::uint64_t>(start.y),
                                               std::bit_cast<std::uint64_t>(start.z));
    if (auto alt = rolled_out(w, from0, best.route, best.sim, seed, &rolled))
      best.route = std::move(alt->route), best.sim = std::move(alt->sim);
  }

  // The legs' JSON for Episode::info; counts the legs OMPL planned and the failed ones.
  static nlohmann::json legs_info(const std::vector<Leg>& legs, int& ompl_legs, int& failed) {
    nlohmann::json jl = nlohmann::json::array();
    for (const auto& l : legs) {
      ompl_legs += l.method == "ompl";
      failed += !l.ok;
      nlohmann::json x = {{"method", l.method},
                          {"plan_s", l.plan_s},
                          {"length_m", l.length_m},
                          {"lower_bound_m", l.lower_bound_m},
                          {"nearest_goal_m", l.nearest_goal_m}};
      if (!l.ompl_status.empty()) x["ompl_status"] = l.ompl_status;
      jl.push_back(x);
    }
    return jl;
  }

  Leg plan_leg(const env::World& w, const Vec3& from, const std::vector<int>& gts,
               const Vec3& target) const {
    const auto t0 = Clock::now();
    Leg leg;
    auto serves_all = [&](const Vec3& q) {
      return std::all_of(gts.begin(), gts.end(), [&](int k) { return cov_->serves(k, q); });
    };
    for (int k : gts)
      leg.lower_bound_m = std::max(leg.lower_bound_m, cov_->distance_lower_bound(k, from));
    auto done = [&](std::string method) {
      leg.ok = true;
      leg.method = std::move(method);
      leg.plan_s = since(t0);
      Vec3 prev = from;
      for (const auto& p : leg.path) leg.length_m += dist(prev, p), prev = p;
      return leg;
    };
    if (o_.straight && obs_->segment_free(from, target) && serves_all(target)) {
      leg.path = {target};
      return done("straight");
    }
    // Goal nodes, nearest the leg's start first. Ignoring buildings, no point of the goal
    // region is nearer than the nearest node less the grid's error: a tighter lower bound.
    std::vector<std::pair<double, Vec3>> goal;
    for (int c : hover_->candidates_serving(gts))
      goal.emplace_back(dist(from, hover_->candidate(c)), hover_->candidate(c));
    std::sort(goal.begin(), goal.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    if (!goal.empty()) {
      leg.nearest_goal_m = goal[0].first;
      leg.lower_bound_m = std::max(leg.lower_bound_m, goal[0].first - cov_->node_error_m());
    }
    if (o_.straight) {
      const int n = std::min<int>(o_.visible_tries, static_cast<int>(goal.size()));
      for (int i = 0; i < n; ++i)
        if (obs_->segment_free(from, goal[i].second)) {
          leg.path = {goal[i].second};
          truncate_at_goal(from, leg.path, serves_all);
          return done("visible");
        }
    }
    if (goal.empty()) {
      leg.method = "failed";
      leg.plan_s = since(t0);
      return leg;
    }
    std::vector<Vec3> samples;
    for (int i = 0; i < std::min<int>(o_.goal_samples, static_cast<int>(goal.size())); ++i)
      samples.push_back(goal[i].second);
    for (int attempt = 0; attempt < 2 && !leg.ok; ++attempt) {
      if (solve_ompl(w, from, gts, samples, o_.leg_time_s * (1 << attempt), leg)) {
        truncate_at_goal(from, leg.path, serves_all);
        return done("ompl");
      }
    }
    leg.method = "failed";
    leg.plan_s = since(t0);
    return leg;
  }

  // Cuts the path at its first point (searched every metre, then refined) that serves the GTs.
  template <class F>
  static void truncate_at_goal(const Vec3& from, std::vector<Vec3>& path, F&& serves_all) {
    Vec3 prev = from;
    for (size_t i = 0; i < path.size(); ++i) {
      const Vec3 b = path[i];
      const double len = dist(prev, b);
      const int n = std::max(1, static_cast<int>(std::ceil(len)));
      for (int s = 1; s <= n; ++s) {
        const double t = static_cast<double>(s) / n;
        if (!serves_all(prev + t * (b - prev))) continue;
        // Bisect between the last outside sample and this one.
        double lo = static_cast<double>(s - 1) / n, hi = t;
        for (int it = 0; it < 30; ++it) {
          const double mid = 0.5 * (lo + hi);
          (serves_all(prev + mid * (b - prev)) ? hi : lo) = mid;
        }
        path.resize(i + 1);
        path[i] = prev + hi * (b - prev);
        return;
      }
      prev = b;
    }
  }

  bool solve_ompl(const env::World& w, const Vec3& from, const std::vector<int>& gts,
                  const std::vector<Vec3>& samples, double time_s, Leg& leg) const {
    const auto& u = w.params.uav;
    const double D = w.params.city.area_m;
    auto space = std::make_shared<ob::RealVectorStateSpace>(3);
    ob::RealVectorBounds b(3);
    b.setLow(0, 0), b.setHigh(0, D), b.setLow(1, 0), b.setHigh(1, D);
    b.setLow(2, u.z_min_m), b.setHigh(2, u.z_max_m);
    space->setBounds(b);
    auto si = std::make_shared<ob::SpaceInformation>(space);
    const plan::Obstacles* obs = obs_.get();
    ob::SpaceInformation* sip = si.get();
    si->setStateValidityChecker([obs, sip](const ob::State* s) {
      return sip->satisfiesBounds(s) && obs->point_free(RegionGoal::of(s));
    });
    si->setMotionValidator(std::make_shared<BoxMotionValidator>(si, *obs_));
    si->setup();
    auto pdef = std::make_shared<ob::ProblemDefinition>(si);
    ob::ScopedState<ob::RealVectorStateSpace> st(space);
    st[0] = from.x, st[1] = from.y, st[2] = from.z;
    pdef->addStartState(st);
    auto goal = std::make_shared<RegionGoal>(si, *cov_, gts, samples);
    pdef->setGoal(goal);
    auto obj = std::make_shared<ob::PathLengthOptimizationObjective>(si);
    if (o_.satisfice > 1)
      obj->setCostThreshold(ob::Cost(o_.satisfice * std::max(leg.lower_bound_m, 1.0)));
    else
      obj->setCostThreshold(obj->infiniteCost());  // run the whole budget
    pdef->setOptimizationObjective(obj);
    ob::PlannerPtr planner;
    if (o_.planner == "rrtstar") {
      auto p = std::make_shared<og::RRTstar>(si);
      if (o_.range_m > 0) p->setRange(o_.range_m);
      planner = p;
    } else if (o_.planner == "informed_rrtstar") {
      auto p = std::make_shared<og::InformedRRTstar>(si);
      if (o_.range_m > 0) p->setRange(o_.range_m);
      planner = p;
    } else {
      planner = std::make_shared<og::BITstar>(si);
    }
    planner->setProblemDefinition(pdef);
    planner->setup();
    const auto ptc = ob::plannerOrTerminationCondition(
        ob::timedPlannerTerminationCondition(time_s),
        ob::PlannerTerminationCondition([] { return interrupted(); }));
    const ob::PlannerStatus status = planner->solve(ptc);
    leg.ompl_status = status.asString();
    if (status != ob::PlannerStatus::EXACT_SOLUTION || !pdef->hasExactSolution()) return false;
    og::PathGeometric path(*pdef->getSolutionPath()->as<og::PathGeometric>());
    if (o_.simplify) {
      og::PathSimplifier ps(si, pdef->getGoal());
      ps.reduceVertices(path);
      ps.shortcutPath(path);
      ps.reduceVertices(path);
    }
    std::vector<Vec3> pts;
    for (size_t i = 0; i < path.getStateCount(); ++i)
      pts.push_back(RegionGoal::of(path.getState(i)));
    // Exact visibility pruning: from each kept point, jump to the farthest visible one.
    std::vector<Vec3> out;
    size_t i = 0;
    while (i + 1 < pts.size()) {
      size_t j = pts.size() - 1;
      while (j > i + 1 && !obs_->segment_free(pts[i], pts[j])) --j;
      out.push_back(pts[j]);
      i = j;
    }
    if (out.empty()) return false;
    leg.path = std::move(out);
    return true;
  }

  OmplOptions o_;
  OptionSet set_;
  std::unique_ptr<plan::Coverage> cov_;
  std::unique_ptr<plan::Obstacles> obs_, raw_;
  std::unique_ptr<plan::HoverPlanner> hover_;
  const channel::ChannelModel* los_model_ = nullptr;
  bool fading_choice_ = false;  // OmplOptions::alternatives applies (set by prepare)
  std::unique_ptr<env::World> model_;  // told no map: the world planned in (prepare)
};

}  // namespace

void register_solver_ompl(Registry& r) {
  r.add("ompl",
        "Hover points covering every GT flown as a tour; legs are straight where clear, and "
        "OMPL plans only legs blocked by buildings in the flight band (none in the paper's city)",
        [] { return std::make_unique<Ompl>(); });
  for (const char* b : {"ipopt", "nlopt", "ceres"})
    r.add(std::string("ompl+") + b,
          std::string("ompl with its hover points refined by ") + b + " (ompl:refine=" + b + ")",
          [b] {
            auto s = std::make_unique<Ompl>();
            s->options().set("refine", b);
            return s;
          });
}

}  // namespace tdctm::harness
