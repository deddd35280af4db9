// Rollout improvement of a route: Bertsekas' rollout algorithm with the shared follower as
// the base policy.
//
// From each state of a flight in the model (los_only, with the wake threshold raised by
// wake_margin_db), the next step is chosen among the base policy's own move and a fan of
// moves around it (turned, tilted, lengthened to a full step, shortened). Each is scored by
// playing it and then the base policy (the follower on what is left of the route) to the end
// of the mission in the model; the least time wins (most GTs served first), the base move on
// ties. The model is deterministic and the base move is always a candidate, so the cost-to-go
// of the chosen move is the base policy's cost from the next state, which the next choice can
// only lower: the improved flight is never slower in the model than the route's own (the
// rollout property; test). The moves it finds are the ones a route of hover points cannot
// express: a last step that ends just inside a GT's region instead of on the hover point, two
// GTs woken in one step (served by one zero-forcing group, so their hover overlaps), a corner
// cut toward the next region.
//
// The result is a route of one waypoint per step (the positions flown, untagged: the follower
// flies them in order and reproduces the flight), with each tagged waypoint of the base route
// (hover points and their fallbacks) re-inserted after the step at which the model serves its
// GTs: skipped there, and flown only if fading kept one of them asleep.
#pragma once
#include <limits>

#include "tdctm/plan/follower.hpp"
#include "tdctm/plan/hover.hpp"

namespace tdctm::plan {

struct RolloutOptions {
  // Headings: the base move turned by +-k yaw_step_deg, k = 1..yaw_steps.
  int yaw_steps = 4;
  double yaw_step_deg = 12.0;
  // Climbs: the move tilted up and down by pitch_deg (0: none).
  double pitch_deg = 30.0;
  // Lengths besides the base move's: a full step (v_max delta_ft) and this fraction of one
  // (0: none).
  double short_step = 0.5;
  // The model's wake threshold is rho_th + wake_margin_db (dB): with 0 the moves may count on
  // GTs woken with nothing to spare, which rician fading wakes about one time in two.
  double wake_margin_db = 0;
};

struct RolloutStats {
  int steps = 0;        // steps decided
  int changed = 0;      // steps whose move is not the base move
  long long plays = 0;  // environment steps played to score the candidates
  double base_s = 0, improved_s = 0;  // mission time in the model: the route's, the result's
};

// The improved route of `route` flown from `from` at up to cruise_mps (NaN: v_max); the
// objective is mission time. In the model, the result serves at least as many GTs as the route
// and is no slower. Throws std::invalid_argument on invalid options.
Route rollout_route(const env::World& w, const LosStart& from, const Route& route,
                    const RolloutOptions& o = {},
                    double cruise_mps = std::numeric_limits<double>::quiet_NaN(),
                    RolloutStats* stats = nullptr);

}  // namespace tdctm::plan
