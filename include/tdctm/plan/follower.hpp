// The shared waypoint follower: every planner's route is flown the same way.
#pragma once
#include <limits>
#include <vector>

#include "tdctm/env/env.hpp"

namespace tdctm::plan {

struct Waypoint {
  Vec3 position;
  // GTs this waypoint is meant to serve; once all of them are served the follower skips it.
  // Empty: always flown (a scan lane corner).
  std::vector<int> gts;
};

using Route = std::vector<Waypoint>;

// Where action a takes the UAV from q (the environment's kinematics, docs/model.md section 6; the move is not
// checked).
Vec3 landing(const env::Env& e, const Vec3& q, const env::Action& a);

// The action that flies straight from q toward target at up to the cruise speed (NaN or above
// v_max: v_max), stopping on it if it is closer than one step (speed * delta_ft). The target is
// first clamped into the flight box, 0.1 um inside it.
env::Action step_toward(const env::Env& e, const Vec3& q, Vec3 target,
                        double cruise_mps = std::numeric_limits<double>::quiet_NaN());

// The follower's skip rule: from waypoint index `next`, the index of the first waypoint it still
// flies to at e's state (waypoints whose GTs are all served, or where the UAV is, are passed).
// Planners that mirror the follower's progress call this too.
size_t next_waypoint(const env::Env& e, const Route& route, size_t next);

// A policy that flies `route` in order (skipping waypoints whose GTs are all served), then,
// while GTs remain unserved, flies toward the point above the nearest unserved GT, at
// tail_altitude_m (NaN: the current altitude). Each returned policy has its own progress
// state. follow_route({}, z_max) is the greedy yardstick: nearest unserved GT, at z_max.
// cruise_mps caps the speed of every step (NaN: v_max), e.g. the speed of least energy per
// metre for a plan made for energy.
env::Policy follow_route(Route route,
                         double tail_altitude_m = std::numeric_limits<double>::quiet_NaN(),
                         double cruise_mps = std::numeric_limits<double>::quiet_NaN());

// Length of the polyline start -> waypoints (m).
double route_length(const Vec3& start, const Route& route);

}  // namespace tdctm::plan
