#include "tdctm/plan/rollout.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>
#include <string>

namespace tdctm::plan {

namespace {

constexpr double kPi = 3.14159265358979323846;

env::Policy base_policy(const Route& route, size_t next, double cruise) {
  return follow_route(Route(route.begin() + static_cast<std::ptrdiff_t>(next), route.end()),
                      std::numeric_limits<double>::quiet_NaN(), cruise);
}

// The base move a0 from e's state, then the fan of o around it, each admissible.
std::vector<env::Action> candidates(const env::Env& e, const env::Action& a0,
                                    const RolloutOptions& o, double cruise) {
  const Vec3 q = e.position();
  const auto& u = e.params().uav;
  const double full = u.max_speed_mps * u.flight_time_s;
  std::vector<env::Action> out = {a0};
  const Vec3 d0 = landing(e, q, a0) - q;
  const double len0 = norm(d0), hlen0 = std::hypot(d0.x, d0.y);
  if (len0 <= 1e-6 || hlen0 <= 1e-6) return out;  // standing, or a vertical move: no fan
  const double h0 = std::atan2(d0.y, d0.x), el0 = std::atan2(d0.z, hlen0);
  std::vector<double> lens = {len0};
  if (full - len0 > 1.0) lens.push_back(full);
  if (o.short_step > 0 && std::abs(o.short_step * full - len0) > 1.0)
    lens.push_back(o.short_step * full);
  std::vector<double> tilts = {0.0};
  if (o.pitch_deg > 0) tilts.insert(tilts.end(), {o.pitch_deg * kPi / 180, -o.pitch_deg * kPi / 180});
  const double yaw = o.yaw_step_deg * kPi / 180;
  for (double len : lens)
    for (int k = -o.yaw_steps; k <= o.yaw_steps; ++k)
      for (double tilt : tilts) {
        if (k == 0 && tilt == 0.0 && len == len0) continue;  // a0 itself
        const double h = h0 + k * yaw, el = std::clamp(el0 + tilt, -kPi / 2, kPi / 2);
        const Vec3 t =
            q + len * Vec3{std::cos(el) * std::cos(h), std::cos(el) * std::sin(h), std::sin(el)};
        const env::Action a = step_toward(e, q, t, cruise);
        if (a.v > 0 && e.admissible_move(q, landing(e, q, a))) out.push_back(a);
      }
  return out;
}

}  // namespace

Route rollout_route(const env::World& w, const LosStart& from, const Route& route,
                    const RolloutOptions& o, double cruise, RolloutStats* stats) {
  auto bad = [](const std::string& name, double v, const std::string& allowed) {
    return std::invalid_argument("rollout option " + name + " = " + std::to_string(v) +
                                 " is out of range: " + allowed);
  };
  if (!(o.yaw_steps >= 0 && o.yaw_steps <= 90)) throw bad("yaw_steps", o.yaw_steps, "0..90");
  if (!(o.yaw_step_deg >= 0 && o.yaw_step_deg <= 180))
    throw bad("yaw_step_deg", o.yaw_step_deg, "[0, 180]");
  if (!(o.pitch_deg >= 0 && o.pitch_deg <= 90)) throw bad("pitch_deg", o.pitch_deg, "[0, 90]");
  if (!(o.short_step >= 0 && o.short_step <= 1)) throw bad("short_step", o.short_step, "[0, 1]");
  if (!(o.wake_margin_db >= 0 && o.wake_margin_db <= 30))
    throw bad("wake_margin_db", o.wake_margin_db, "[0, 30]");

  scenario::Params mp = w.los_params;
  mp.channel.snr_threshold_db += o.wake_margin_db;
  const channel::ChannelModel model(mp, w.city);
  env::Env e(mp, w.city, model);
  const int K = e.gt_count();
  {
    env::Realization r;
    r.start = from.position;
    std::vector<unsigned char> served(K, 0);
    for (size_t k = 0; k < from.served.size() && k < served.size(); ++k)
      served[k] = from.served[k] != 0;
    e.reset(r, served, from.steps_done);
  }
  RolloutStats st;
  // Plays the base policy from x (its waypoint index next) to the end of the mission; false
  // once it can no longer beat a candidate that served every GT in best_time.
  auto play = [&](env::Env& x, size_t next, int best_served, double best_time) {
    const auto pol = base_policy(route, next, cruise);
    while (!x.done()) {
      if (best_served == K && x.metrics().mission_time_s >= best_time) return false;
      x.step(pol(x));
      ++st.plays;
    }
    return true;
  };
  {
    env::Env x = e;
    play(x, 0, -1, 0);
    st.base_s = x.metrics().mission_time_s;
  }

  std::vector<Vec3> flown;
  // The step (index into flown) after which each GT is served: 0 if served before `from`, the
  // largest size_t while not yet.
  std::vector<size_t> served_at(K, 0);
  for (int k = 0; k < K; ++k)
    if (!e.served(k)) served_at[k] = std::numeric_limits<size_t>::max();
  size_t next = next_waypoint(e, route, 0);
  while (!e.done()) {
    const auto cands = candidates(e, base_policy(route, next, cruise)(e), o, cruise);
    int best = 0, best_served = -1;
    double best_time = std::numeric_limits<double>::infinity();
    for (size_t c = 0; c < cands.size(); ++c) {
      env::Env x = e;
      x.step(cands[c]);
      ++st.plays;
      if (!play(x, next_waypoint(x, route, next), best_served, best_time)) continue;
      const double t = x.metrics().mission_time_s;
      if (x.served_count() > best_served ||
          (x.served_count() == best_served && t < best_time - 1e-9))
        best = static_cast<int>(c), best_served = x.served_count(), best_time = t;
    }
    ++st.steps;
    st.changed += best != 0;
    e.step(cands[best]);
    flown.push_back(e.position());
    for (int k = 0; k < K; ++k)
      if (e.served(k) && served_at[k] == std::numeric_limits<size_t>::max())
        served_at[k] = flown.size() - 1;
    next = next_waypoint(e, route, next);
  }
  st.improved_s = e.metrics().mission_time_s;

  // Each tagged waypoint after the first step at which its GTs are all served (or at the end).
  std::multimap<size_t, size_t> after;  // step -> base waypoint, in the base route's order
  for (size_t i = 0; i < route.size(); ++i) {
    const auto& g = route[i].gts;
    if (g.empty()) continue;
    size_t s = 0;
    for (int k : g) s = std::max(s, std::min(served_at[k], flown.size()));
    after.emplace(s, i);
  }
  Route out;
  for (size_t s = 0; s <= flown.size(); ++s) {
    if (s < flown.size()) out.push_back({flown[s], {}});
    const auto [b, en] = after.equal_range(s);
    for (auto it = b; it != en; ++it) out.push_back(route[it->second]);
  }
  if (stats) *stats = st;
  return out;
}

}  // namespace tdctm::plan
