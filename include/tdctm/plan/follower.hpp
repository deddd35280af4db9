// The shared waypoint follower: every planner's route is flown the same way.
#pragma once
#include <limits>
#include <memory>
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

// Where to look for a GT believed at g that did not wake where it should have (its position
// or the map was wrong; docs/model.md section 10): point `index` (taken modulo
// kSearchPoints) of the pattern at altitude z: 0 is above g, 1-6 a ring of radius ring_m,
// 7-18 a ring of 2 ring_m, clamped into [0, area_m]^2.
inline constexpr int kSearchPoints = 19;
Vec3 search_point(const Vec3& g, int index, double z, double ring_m, double area_m);
// The ring of that pattern at altitude z: a third of the horizontal line-of-sight wake range
// there (at least 10 m).
double search_ring_m(const env::Env& e, double z);

// A policy that flies `route` in order (skipping waypoints whose GTs are all served), then,
// while GTs remain unserved, flies toward the nearest unserved GT's search point, at
// tail_altitude_m (NaN: the current altitude): first the point above it, and for a GT that is
// still unserved once the UAV reached that point, the next point of its search pattern. Each
// returned policy has its own progress state; `search` (if given) holds the tail's search
// point per GT instead, so that a caller that replaces its follower keeps the search's
// progress. follow_route({}, z_max) is the greedy yardstick: nearest unserved GT, at z_max.
// cruise_mps caps the speed of every step (NaN: v_max), e.g. the speed of least energy per
// metre for a plan made for energy.
env::Policy follow_route(Route route,
                         double tail_altitude_m = std::numeric_limits<double>::quiet_NaN(),
                         double cruise_mps = std::numeric_limits<double>::quiet_NaN(),
                         std::shared_ptr<std::vector<int>> search = nullptr);

// Length of the polyline start -> waypoints (m).
double route_length(const Vec3& start, const Route& route);

}  // namespace tdctm::plan
