// Hover points: a small set of UAV positions that together serve every GT, ordered from the
// start, chosen to make the mission short (flight time + hover time), not only few.
//
// 1. Candidates: every candidate_stride-th node of the coverage grid in x and in y, on every
//    layer, that serves at least one GT, with its GT set.
// 2. Cover (start-independent): greedy set cover, most newly served GTs first, ties to the
//    least hover time for them (docs/model.md section 5 service in the los_only model: greedy zero-forcing
//    groups of at most N_t GTs, one group after another, so a point serving more than N_t GTs
//    pays for several groups).
// 3. Plan (per start), rounds of: order the points with the tour builder (solve_tour: exact DP
//    up to 12 points, 2-opt + Or-opt beyond, never worse than the current order); give each GT
//    to the first point of the order that serves it and drop points left with none; merge two
//    consecutive points into one candidate serving both sets when that is cheaper; move each
//    point to the candidate serving its GTs that minimises (flight in + flight out) / v_max +
//    hover time; drop a point whose GTs other points serve; merge any two points into one
//    candidate serving both. Until a round gains nothing.
// 4. Iterated local search (per start, seeded): remove a few consecutive points of the best
//    plan, re-cover their GTs by greedy insertion (the candidate and place in the order with
//    the least added flight + hover time per GT newly covered), improve by the rounds of 3,
//    and keep the result when it is cheaper. The hover-point set itself changes this way, which
//    the rounds of 3 alone never do (they start from one greedy cover).
#pragma once
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tdctm/channel/channel.hpp"
#include "tdctm/env/env.hpp"
#include "tdctm/env/world.hpp"
#include "tdctm/plan/coverage.hpp"
#include "tdctm/plan/follower.hpp"
#include "tdctm/plan/tour.hpp"

namespace tdctm::plan {

enum class Objective { kTime, kEnergy };

struct HoverOptions {
  // Candidate spacing in coverage nodes (x and y). 2 at 5 m cells = 10 m: ~0.1 M candidates
  // on 1 km^2 x 11 layers; 1 doubles the choice at four times the cost of every search.
  int candidate_stride = 2;
  // Improvement rounds per plan (each: order, reassign, merge, relocate). Plans usually
  // settle in 3 to 5; 0 = the greedy cover, ordered.
  int improve_rounds = 10;
  // Iterated-local-search perturbations per plan (4. above); 0 = the rounds of 3 only.
  // Measured on the default scenario (K = 25, 25 starts, los_only plan cost): see README.
  int ils_iterations = 300;
  // At most this many consecutive points removed by a perturbation (at least 1).
  int ils_remove_max = 4;
  // Seed of the perturbations (the plan is a pure function of the world, the start and this).
  std::uint64_t ils_seed = 1;
  // Keep a perturbed plan when the los_only flight of its route (the shared follower, whole
  // steps, GTs woken en route) is faster, instead of when its model cost is lower. Measured in
  // docs/planners.md: faster in los_only at every K, in rician at 6 of the 7 K of Fig. 3(a).
  bool ils_flown = true;
  // After the search, place the points by dynamic programming over whole steps (the flight's
  // real unit), kept when the plan scores no worse.
  bool step_positions = true;
  // Exact search (dynamic programming over the sets of GTs served and the last point, whole-
  // step legs, on a pool of candidates: each GT's region edge in 32 directions per altitude
  // third, the extremes of every two GTs' common region in 16, the search's own points), run
  // after the iterated local search when at most this many GTs are to be planned for; its
  // plan replaces the search's when it flies faster. 0 = never (the default here; the ompl
  // solver sets 10). At most 16 (2^16 sets).
  int exact_max_gts = 0;
  // Above exact_max_gts: windows of consecutive points serving at most this many GTs, each
  // re-planned by the exact search between its neighbours (0 = none).
  int exact_window_gts = 0;
  // Keep this many of the best distinct plans the search scored (its own score: the los_only
  // flight, ties to the model cost), the returned plan among them, in HoverPlan::alternatives:
  // for a caller that chooses among them by another measure (the ompl solver: fading flights).
  int alternatives = 0;
  // What a plan minimises: mission time (flight / v_max + hover), or propulsion energy (flight
  // at the speed of least energy per metre, priced P(V) / V per metre, hover at P(0); the
  // scenario's [energy]). With energy, step_positions is off (it prices whole steps at v_max).
  Objective objective = Objective::kTime;
  // Ordering of the points (exact up to tour.exact_max_points, local search beyond).
  TourOptions tour;

  std::string validate() const;  // empty = ok, else names the option, its value and range
};

// Where a los_only rollout starts: a position, the GTs served already (one flag per GT; empty
// = none) and the steps already done (the rollout ends at N_max all the same).
struct LosStart {
  Vec3 position;
  std::vector<char> served;
  int steps_done = 0;
};

struct HoverPoint {
  Vec3 position;
  std::vector<int> gts;  // GTs this point is for (the first point of the order serving them)
  double hover_s = 0;    // los_only hover time for them here
  int candidate = -1;    // index into the planner's candidates
};

struct HoverPlan {
  std::vector<HoverPoint> points;  // in visiting order
  std::vector<int> uncovered;      // GTs that no candidate serves
  double flight_m = 0;             // length of start -> points
  double flight_time_s = 0;        // flight_m / v_max
  double hover_time_s = 0;         // sum of the points' hover_s
  int rounds = 0;                  // improvement rounds done (of the first local search)
  int ils_accepted = 0;            // perturbations that gave a cheaper plan
  // How much faster (s, los_only flight) the exact search's plan flew than the search's (after
  // its perturbations); NaN when it did not run (HoverOptions::exact_max_gts).
  double exact_gain_s = std::numeric_limits<double>::quiet_NaN();
  int windows_accepted = 0;  // windows of exact_window_gts that flew faster
  // HoverOptions::alternatives: the best distinct plans scored, best first (each GT given to the
  // first point serving it, hover_s filled), the returned points among them.
  std::vector<std::vector<HoverPoint>> alternatives;
  double cost_s() const { return flight_time_s + hover_time_s; }
  nlohmann::json to_json() const;
};

class HoverPlanner {
 public:
  // Throws std::invalid_argument on invalid options.
  HoverPlanner(const env::World& world, const Coverage& coverage, const HoverOptions& o = {});

  const Coverage& coverage() const { return *cov_; }
  int candidate_count() const { return static_cast<int>(pos_.size()); }
  const Vec3& candidate(int c) const { return pos_[c]; }
  std::vector<int> candidate_gts(int c) const;
  // Candidates that serve every GT of gts (all candidates for an empty list).
  std::vector<int> candidates_serving(const std::vector<int>& gts) const;

  // The greedy set cover (start-independent), in the order it was built.
  const std::vector<HoverPoint>& cover() const { return cover_; }
  const std::vector<int>& uncovered() const { return uncovered_; }
  // The cover improved and ordered for this start. Thread-safe (const).
  // ils_iterations >= 0 overrides the option (0: the rounds of 3 only).
  HoverPlan plan(const Vec3& start, int ils_iterations = -1) const;
  // The same for a mission under way: a plan for the GTs not yet served (from.served), scored
  // from that state (a replanning planner's call). exact_passes = false leaves out the exact
  // search and its windows (HoverOptions::exact_max_gts, exact_window_gts): a quick replan.
  HoverPlan plan(const LosStart& from, int ils_iterations = -1, bool exact_passes = true) const;
  // The exact search of HoverOptions::exact_max_gts for the GTs not served at `from` (at most
  // 16; the option's limit is not applied), with seed's points in its pool: the sequence of
  // pool points of least step_cost_s, each GT given to the first point serving it. Empty points
  // when no pool sequence serves them all, or its tables would pass 256 MiB (sets x pool) or
  // 64 MiB (pool x pool).
  HoverPlan exact_plan(const LosStart& from, const std::vector<HoverPoint>& seed = {}) const;
  // The exact search's cost of points from start: sum over legs of max(1, ceil(|leg| / (v_max
  // delta_ft))) delta_ft + the points' hover_s (what the follower flies when no GT wakes en
  // route).
  double step_cost_s(const Vec3& start, const std::vector<HoverPoint>& pts) const;
  // The cover, ordered for this start by the tour builder, not improved.
  HoverPlan ordered_cover(const Vec3& start) const;

  // The landing point of a leg from `from` that serves gts, priced in whole steps: the
  // candidate c (reachable(c) true) with the least ceil(|from c| / (v_max delta_ft)) delta_ft +
  // hover time of gts at c + |c next| / v_max (no last term without next). A straight leg to a
  // hover point wastes the rest of its last step; this spends it on the way to the next point,
  // or saves the step by serving from nearer. -1 when no candidate qualifies.
  int landing(const Vec3& from, const std::vector<int>& gts, const Vec3* next,
              const std::function<bool(const Vec3&)>& reachable, double* cost = nullptr) const;
  // The same price for the point q itself.
  double landing_cost(const Vec3& from, const std::vector<int>& gts, const Vec3* next,
                      const Vec3& q) const;

  // Hover time (s) to serve gts from q in the los_only model (docs/model.md section 5: greedy ZF groups).
  double hover_time_s(const Vec3& q, const std::vector<int>& gts) const;
  // The speed the plan's route is to be flown at (v_max, or the energy objective's cruise).
  double cruise_mps() const { return cruise_; }

 private:
  using Bits = std::vector<std::uint64_t>;
  const std::uint64_t* bits(int c) const { return &bits_[static_cast<size_t>(c) * words_]; }
  double hover_time_ws(channel::ServiceWorkspace& ws, const Vec3& q,
                       const std::vector<int>& gts) const;
  // The whole-step price of a leg: max(1, ceil(|a b| / (v_max delta_ft))) delta_ft (the
  // follower's flight when no GT wakes en route; the unit of step_positions and the exact search).
  double leg_s(const Vec3& a, const Vec3& b) const;
  void order(const Vec3& start, std::vector<HoverPoint>& pts, const TourOptions& tour) const;
  struct Search;
  void fill_totals(const Vec3& start, HoverPlan& p) const;

  const env::World* w_;
  const Coverage* cov_;
  HoverOptions o_;
  int k_ = 0, words_ = 1;
  double h_edge_ = 0;
  std::vector<Vec3> pos_;
  Bits bits_;                            // candidate GT sets, words_ per candidate
  std::vector<std::vector<int>> by_gt_;  // candidates serving each GT
  std::vector<std::vector<int>> by_gt_coarse_;  // the same, every other one in x, y and z
  std::vector<char> coarse_;                    // whether candidate c is one of those
  std::vector<HoverPoint> cover_;
  std::vector<int> uncovered_;
  double cruise_ = 0, per_m_ = 0, per_h_ = 1;  // the objective's speed and prices
};

// What a los_only rollout of a route with the shared follower does (the planners' model of
// the environment): the UAV's position, GTs served, steps and times.
struct LosFlight {
  Vec3 position;
  std::vector<char> served;  // by GT
  int served_count = 0;
  int steps = 0;
  double mission_time_s = 0, flight_m = 0, hover_s = 0, energy_j = 0;
  int violations = 0;
  bool done = false;     // the episode ended (every GT served or N_max steps)
  bool stopped = false;  // stopped because the follower passed waypoint stop_after
  // served_count after each step of this rollout (GTs served before it included): a rician
  // flight of the same route meets the same positions until its count first differs.
  std::vector<int> served_by_step;
};


// Plays follow_route(route) from start in the los_only environment of the world. With
// stop_after >= 0, stops at the first step at which the follower has passed waypoint
// stop_after (its GTs served, or reached), i.e. where the next leg of a route begins; the
// follower's skip rule is mirrored for that. -1 plays to the end of the episode.
LosFlight fly_los_only(const env::World& world, const Vec3& start, const Route& route,
                       int stop_after = -1,
                       double cruise_mps = std::numeric_limits<double>::quiet_NaN());
// The same from a mission under way; times, distances and steps count from `from`.
LosFlight fly_los_only(const env::World& world, const LosStart& from, const Route& route,
                       int stop_after = -1,
                       double cruise_mps = std::numeric_limits<double>::quiet_NaN());

// The mean mission time and energy (from `from`) of `samples` flights of the route with the
// shared follower in the world's own fading model, with fading seeds drawn from `seed` (the
// channel's statistics, never a realization's draws): how a route fares when GTs wake with
// fading rather than at the los_only threshold. With los_only fading every sample is the same.
struct MeanFlight {
  double time_s = 0, energy_j = 0;
};
MeanFlight mean_flight(const env::World& world, const LosStart& from, const Route& route,
                       int samples, std::uint64_t seed,
                       double cruise_mps = std::numeric_limits<double>::quiet_NaN());

}  // namespace tdctm::plan
