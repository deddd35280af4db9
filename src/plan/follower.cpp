#include "tdctm/plan/follower.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

namespace tdctm::plan {

env::Action step_toward(const env::Env& e, const Vec3& q, Vec3 target, double cruise_mps) {
  const auto& p = e.params();
  const double D = p.city.area_m;
  // Clamped 0.1 um inside the box: a step aimed at a point on its face (a scan lane's end at
  // x = 0, a flight at z_max) would otherwise land outside it by a rounding error and be
  // cancelled. The waypoint still counts as reached (within 1e-6 m).
  constexpr double kIn = 1e-7;
  target.x = std::clamp(target.x, kIn, D - kIn);
  target.y = std::clamp(target.y, kIn, D - kIn);
  target.z = std::clamp(target.z, p.uav.z_min_m + kIn, p.uav.z_max_m - kIn);
  const Vec3 d = target - q;
  const double len = norm(d);
  if (len < 1e-9) return {0.0, 0.0, 0.0};
  const double v_top = std::isnan(cruise_mps) ? p.uav.max_speed_mps
                                              : std::min(p.uav.max_speed_mps, cruise_mps);
  const double v = std::min(v_top, len / p.uav.flight_time_s);
  const double phi = std::acos(std::clamp(d.z / len, -1.0, 1.0));
  double theta = std::atan2(d.y, d.x);
  if (theta <= 0) theta += 2 * 3.14159265358979323846;
  return {v, phi, theta};
}

Vec3 landing(const env::Env& e, const Vec3& q, const env::Action& a) {
  const double m = e.params().uav.flight_time_s * a.v;
  return {q.x + m * std::sin(a.phi) * std::cos(a.theta), q.y + m * std::sin(a.phi) * std::sin(a.theta),
          q.z + m * std::cos(a.phi)};
}

namespace {

// The action toward target; if its flight would meet a building (possible only where roofs
// reach the flight band), the first admissible of: a climb of at least 1 m (at most to z_max),
// then headings turned by 30, 60, ..., 180 degrees at full speed, then the same at 1/2 and 1/4
// speed (streets can be narrower than a full step). The first blocked step takes the smaller
// turn, either side; from then on the follower keeps to that side until the direct step is
// clear again or the target changes (a "bug" wall-follower: alternating sides zig-zags in
// place along a long wall). `side` is that memory (0: not avoiding). If nothing is admissible
// the direct action is returned and the environment cancels it. A planner that avoids
// buildings never needs this.
env::Action safe_step(const env::Env& e, const Vec3& q, const Vec3& target, int& side,
                      double cruise_mps) {
  const env::Action a = step_toward(e, q, target, cruise_mps);
  if (a.v == 0 || e.admissible_move(q, landing(e, q, a))) {
    side = 0;
    return a;
  }
  const auto& u = e.params().uav;
  // A hair under z_max, so that rounding cannot put the landing point above the box.
  const double rise = std::min(u.max_speed_mps * u.flight_time_s, u.z_max_m - q.z - 1e-9);
  if (rise >= 1.0) {
    const env::Action up{rise / u.flight_time_s, 0.0, a.theta};
    if (e.admissible_move(q, landing(e, q, up))) return up;
  }
  constexpr double kStep = 0.5235987755982988;  // 30 degrees
  for (double v : {u.max_speed_mps, u.max_speed_mps / 2, u.max_speed_mps / 4}) {
    auto turned = [&](int t, int sgn) {
      return env::Action{v, 3.14159265358979323846 / 2, a.theta + sgn * t * kStep};
    };
    if (side == 0) {
      for (int t = 1; t <= 6; ++t)
        for (int sgn : {1, -1})
          if (const auto b = turned(t, sgn); e.admissible_move(q, landing(e, q, b))) {
            side = sgn;
            return b;
          }
      continue;
    }
    for (int sgn : {side, -side})
      for (int t = 1; t <= 6; ++t)
        if (const auto b = turned(t, sgn); e.admissible_move(q, landing(e, q, b))) {
          side = sgn;
          return b;
        }
  }
  return a;
}

struct FollowerState {
  Route route;
  size_t next = 0;
  int side = 0;          // safe_step's wall-following side
  long long target = -1;  // what side was kept for: waypoint i, or route.size() + GT k
  double cruise = std::numeric_limits<double>::quiet_NaN();
  std::shared_ptr<std::vector<int>> search;  // the tail: each GT's point of its search pattern
};

// safe_step toward target; the wall-following side is forgotten when the target changes.
env::Action step_for(FollowerState& st, const env::Env& e, const Vec3& q, const Vec3& target,
                     long long id) {
  if (id != st.target) st.side = 0, st.target = id;
  return safe_step(e, q, target, st.side, st.cruise);
}
}  // namespace

size_t next_waypoint(const env::Env& e, const Route& route, size_t next) {
  const Vec3 q = e.position();
  while (next < route.size()) {
    const auto& w = route[next];
    const bool all_served =
        !w.gts.empty() && std::all_of(w.gts.begin(), w.gts.end(), [&](int k) { return e.served(k); });
    if (!all_served && dist(q, w.position) >= 1e-6) break;
    ++next;
  }
  return next;
}

env::Policy follow_route(Route route, double tail_altitude_m, double cruise_mps,
                         std::shared_ptr<std::vector<int>> search) {
  auto st = std::make_shared<FollowerState>();
  st->route = std::move(route);
  st->cruise = cruise_mps;
  st->search = search ? std::move(search) : std::make_shared<std::vector<int>>();
  return [st, tail_altitude_m](const env::Env& e) -> env::Action {
    const Vec3 q = e.position();
    auto& r = st->route;
    st->next = next_waypoint(e, r, st->next);
    if (st->next < r.size())
      return step_for(*st, e, q, r[st->next].position, static_cast<long long>(st->next));
    // Route done: the nearest unserved GT's search point, at the tail altitude (or the current
    // one). A GT still unserved where the UAV now is (its search point reached: the step there
    // had its chance) moves on to its next point.
    const double z = std::isnan(tail_altitude_m) ? q.z : tail_altitude_m;
    const double ring = search_ring_m(e, z), D = e.params().city.area_m;
    auto& search = *st->search;
    search.resize(e.gt_count(), 0);
    double best = std::numeric_limits<double>::infinity();
    Vec3 target = q;
    int best_k = -1;
    for (int k = 0; k < e.gt_count(); ++k) {
      if (e.served(k)) continue;
      const Vec3 g = e.city().gt(k);
      Vec3 at = search_point(g, search[k], z, ring, D);
      if (dist(q, at) < 1e-6) at = search_point(g, ++search[k], z, ring, D);
      const double d2 = dist2(q, at);
      if (d2 < best) best = d2, target = at, best_k = k;
    }
    return step_for(*st, e, q, target,
                    (static_cast<long long>(r.size()) + best_k) * kSearchPoints +
                        search[static_cast<size_t>(best_k < 0 ? 0 : best_k)] % kSearchPoints);
  };
}

Vec3 search_point(const Vec3& g, int index, double z, double ring_m, double area_m) {
  const int i = index % kSearchPoints;
  double r = 0, a = 0;
  if (i >= 1 && i <= 6) r = ring_m, a = (i - 1) * 1.0471975511965976;             // 60 degrees
  if (i >= 7) r = 2 * ring_m, a = (i - 7) * 0.5235987755982988 + 0.2617993877991494;  // 30, offset 15
  return {std::clamp(g.x + r * std::cos(a), 0.0, area_m), std::clamp(g.y + r * std::sin(a), 0.0, area_m),
          z};
}

double search_ring_m(const env::Env& e, double z) {
  const double range = e.model().los_range_m();
  return std::max(10.0, std::sqrt(std::max(0.0, range * range - z * z)) / 3);
}

double route_length(const Vec3& start, const Route& route) {
  double len = 0;
  Vec3 prev = start;
  for (const auto& w : route) {
    len += dist(prev, w.position);
    prev = w.position;
  }
  return len;
}

}  // namespace tdctm::plan
