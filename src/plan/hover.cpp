#include "tdctm/plan/hover.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace tdctm::plan {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

std::string bad(const char* name, double v, const char* range) {
  std::ostringstream os;
  os << "hover option " << name << " = " << v << " is out of range: must be " << range;
  return os.str();
}

nlohmann::json vec(const Vec3& v) { return nlohmann::json::array({v.x, v.y, v.z}); }
}  // namespace

std::string HoverOptions::validate() const {
  if (candidate_stride < 1 || candidate_stride > 1000)
    return bad("candidate_stride", candidate_stride, "in [1, 1000]");
  if (improve_rounds < 0 || improve_rounds > 1000)
    return bad("improve_rounds", improve_rounds, "in [0, 1000]");
  return tour.validate();
}

nlohmann::json HoverPlan::to_json() const {
  nlohmann::json j;
  auto& pts = j["points"] = nlohmann::json::array();
  for (const auto& p : points)
    pts.push_back({{"position", vec(p.position)}, {"gts", p.gts}, {"hover_s", p.hover_s}});
  j["uncovered"] = uncovered;
  j["flight_m"] = flight_m;
  j["flight_time_s"] = flight_time_s;
  j["hover_time_s"] = hover_time_s;
  j["rounds"] = rounds;
  return j;
}

HoverPlanner::HoverPlanner(const env::World& world, const Coverage& cov, const HoverOptions& o)
    : w_(&world), cov_(&cov), o_(o) {
  if (const auto e = o_.validate(); !e.empty()) throw std::invalid_argument(e);
  k_ = cov.gt_count();
  words_ = std::max(1, (k_ + 63) / 64);
  const int s = o_.candidate_stride;
  // Strided nodes: (i / s, j / s, l), dense index into `slot`.
  const int sx = (cov.nx() + s - 1) / s, sy = (cov.ny() + s - 1) / s, nl = cov.layers();
  std::vector<int> slot(static_cast<size_t>(sx) * sy * nl, -1);
  for (int k = 0; k < k_; ++k) {
    if (!cov.coverable(k)) continue;
    const auto win = cov.window(k);
    for (int l = 0; l < nl; ++l)
      for (int j = (win.j0 + s - 1) / s * s; j < win.j0 + win.wj; j += s)
        for (int i = (win.i0 + s - 1) / s * s; i < win.i0 + win.wi; i += s) {
          if (!cov.node_serves(k, i, j, l)) continue;
          int& c = slot[(static_cast<size_t>(l) * sy + j / s) * sx + i / s];
          if (c < 0) {
            c = static_cast<int>(pos_.size());
            pos_.push_back(cov.node(i, j, l));
            bits_.resize(bits_.size() + words_, 0);
          }
          bits_[static_cast<size_t>(c) * words_ + k / 64] |= std::uint64_t{1} << (k % 64);
        }
  }
  // Hover time of a lone GT on the region's edge: the most any GT of a point can add.
  h_edge_ = world.params.gts.file_size_bits /
            (world.params.channel.bandwidth_hz *
             std::log2(1 + cov.threshold() * world.params.channel.antennas));
  by_gt_.assign(k_, {});
  for (int c = 0; c < candidate_count(); ++c)
    for (int k = 0; k < k_; ++k)
      if (bits(c)[k / 64] >> (k % 64) & 1) by_gt_[k].push_back(c);

  // Greedy set cover: most new GTs, ties to the least hover time for them.
  Bits left(words_, 0);
  for (int k = 0; k < k_; ++k) {
    if (by_gt_[k].empty())
      uncovered_.push_back(k);
    else
      left[k / 64] |= std::uint64_t{1} << (k % 64);
  }
  channel::ServiceWorkspace ws(k_, world.params.channel.antennas);
  auto any = [&] { return std::any_of(left.begin(), left.end(), [](auto x) { return x != 0; }); };
  std::vector<int> ties, set;
  while (any()) {
    int best = 0;
    ties.clear();
    for (int c = 0; c < candidate_count(); ++c) {
      int n = 0;
      for (int w = 0; w < words_; ++w) n += std::popcount(bits(c)[w] & left[w]);
      if (n > best) best = n, ties.clear();
      if (n == best && n > 0) ties.push_back(c);
    }
    int pick = -1;
    double pick_h = kInf;
    std::vector<int> pick_set;
    for (int c : ties) {
      set.clear();
      for (int k = 0; k < k_; ++k)
        if ((bits(c)[k / 64] & left[k / 64]) >> (k % 64) & 1) set.push_back(k);
      const double h = hover_time_ws(ws, pos_[c], set);
      if (h < pick_h) pick_h = h, pick = c, pick_set = set;
    }
    cover_.push_back({pos_[pick], pick_set, pick_h, pick});
    for (int w = 0; w < words_; ++w) left[w] &= ~bits(pick)[w];
  }
}

std::vector<int> HoverPlanner::candidate_gts(int c) const {
  std::vector<int> out;
  for (int k = 0; k < k_; ++k)
    if (bits(c)[k / 64] >> (k % 64) & 1) out.push_back(k);
  return out;
}

std::vector<int> HoverPlanner::candidates_serving(const std::vector<int>& gts) const {
  std::vector<int> out;
  if (gts.empty()) {
    out.resize(candidate_count());
    std::iota(out.begin(), out.end(), 0);
    return out;
  }
  int rarest = gts[0];
  for (int k : gts)
    if (by_gt_[k].size() < by_gt_[rarest].size()) rarest = k;
  for (int c : by_gt_[rarest]) {
    bool all = true;
    for (int k : gts) all = all && (bits(c)[k / 64] >> (k % 64) & 1);
    if (all) out.push_back(c);
  }
  return out;
}

double HoverPlanner::hover_time_s(const Vec3& q, const std::vector<int>& gts) const {
  channel::ServiceWorkspace ws(k_, w_->params.channel.antennas);
  return hover_time_ws(ws, q, gts);
}

double HoverPlanner::hover_time_ws(channel::ServiceWorkspace& ws, const Vec3& q,
                                   const std::vector<int>& gts) const {
  if (gts.empty()) return 0;
  const auto& m = w_->los_model;
  const int n = static_cast<int>(gts.size());
  double rho1[256], gain[256];
  std::vector<double> big_rho, big_gain;
  double* r = rho1;
  double* g = gain;
  if (n > 256) {
    big_rho.resize(n), big_gain.resize(n);
    r = big_rho.data(), g = big_gain.data();
  }
  for (int i = 0; i < n; ++i) {
    const bool los = w_->city.los(w_->city.gt(gts[i]), q);
    g[i] = m.rho1_los_only(q, gts[i], los);  // los_only: |a_0|^2 = 1, so rho1 = SNR gain
    r[i] = g[i];
  }
  const double bits = w_->params.gts.file_size_bits, bw = w_->params.channel.bandwidth_hz;
  // A lone GT gets maximum-ratio transmission: rho2 = gain |a|^2 = gain N_t (what serve()
  // computes, without the channel vector).
  if (n == 1) return bits / (bw * std::log2(1 + g[0] * m.antennas()));
  return channel::serve(m, ws, q, gts.data(), r, g, n, 0, 0, bits, bw).hover_s;
}

void HoverPlanner::order(const Vec3& start, std::vector<HoverPoint>& pts) const {
  if (pts.size() < 2) return;
  std::vector<Point3> p;
  for (const auto& h : pts) p.push_back({h.position.x, h.position.y, h.position.z});
  const auto cost = CostMatrix::from_points({start.x, start.y, start.z}, p);
  TourOptions t = o_.tour;
  t.initial_order.resize(pts.size());
  std::iota(t.initial_order.begin(), t.initial_order.end(), 0);
  const auto res = solve_tour(cost, t);
  std::vector<HoverPoint> out;
  for (int i : res.order) out.push_back(std::move(pts[i]));
  pts = std::move(out);
}

void HoverPlanner::fill_totals(const Vec3& start, HoverPlan& p) const {
  p.flight_m = 0;
  p.hover_time_s = 0;
  Vec3 prev = start;
  for (const auto& h : p.points) {
    p.flight_m += dist(prev, h.position);
    p.hover_time_s += h.hover_s;
    prev = h.position;
  }
  p.flight_time_s = p.flight_m / w_->params.uav.max_speed_mps;
  p.uncovered = uncovered_;
}

HoverPlan HoverPlanner::ordered_cover(const Vec3& start) const {
  HoverPlan p;
  p.points = cover_;
  order(start, p.points);
  fill_totals(start, p);
  return p;
}

HoverPlan HoverPlanner::plan(const Vec3& start) const {
  const double v = w_->params.uav.max_speed_mps;
  channel::ServiceWorkspace ws(k_, w_->params.channel.antennas);
  std::vector<HoverPoint> pts = cover_;
  auto at = [&](int i) { return i < 0 ? start : pts[i].position; };

  // Each GT goes to the first point of the order whose candidate serves it.
  auto reassign = [&] {
    Bits done(words_, 0);
    std::vector<HoverPoint> kept;
    for (auto& h : pts) {
      std::vector<int> mine;
      for (int k = 0; k < k_; ++k) {
        const bool here = bits(h.candidate)[k / 64] >> (k % 64) & 1;
        if (here && !(done[k / 64] >> (k % 64) & 1)) mine.push_back(k);
      }
      for (int w = 0; w < words_; ++w) done[w] |= bits(h.candidate)[w];
      if (mine.empty()) continue;
      if (mine != h.gts) h.hover_s = hover_time_ws(ws, h.position, mine);
      h.gts = std::move(mine);
      kept.push_back(std::move(h));
    }
    pts = std::move(kept);
  };
  auto total = [&] {
    double t = 0;
    for (int i = 0; i < static_cast<int>(pts.size()); ++i)
      t += dist(at(i - 1), at(i)) / v + pts[i].hover_s;
    return t;
  };
  // The candidate serving gts with the least (|a c| + |c b|) / v + hover; b optional. Hover
  // times are evaluated in order of increasing flight time until flight alone is worse.
  std::vector<std::pair<double, int>> by_flight;
  auto best_for = [&](const std::vector<int>& gts, const Vec3& a, const Vec3* b, int& best_c,
                      double& best_h) {
    by_flight.clear();
    const auto serving = candidates_serving(gts);
    double f_min = kInf;
    for (int c : serving) {
      const double f = (dist(a, pos_[c]) + (b ? dist(pos_[c], *b) : 0.0)) / v;
      f_min = std::min(f_min, f);
    }
    // The best total is at most f_min + |gts| h_edge (a point serves its GTs, each with SNR at
    // least the region's threshold: groups never cost more than serving them one by one).
    const double cap = f_min + static_cast<double>(gts.size()) * h_edge_;
    for (int c : serving) {
      const double f = (dist(a, pos_[c]) + (b ? dist(pos_[c], *b) : 0.0)) / v;
      if (f <= cap) by_flight.emplace_back(f, c);
    }
    std::sort(by_flight.begin(), by_flight.end());
    double best = kInf;
    best_c = -1;
    best_h = kInf;
    for (const auto& [f, c] : by_flight) {
      if (f >= best) break;
      const double h = hover_time_ws(ws, pos_[c], gts);
      if (f + h < best) best = f + h, best_c = c, best_h = h;
    }
    return best;
  };

  // Order, then reassign; again while reassigning drops points (so the kept order is the tour
  // builder's for exactly the points returned).
  auto settle = [&] {
    for (size_t n = 0; n != pts.size();) {
      n = pts.size();
      order(start, pts);
      reassign();
    }
  };
  settle();
  double best_cost = total();
  std::vector<HoverPoint> best_pts = pts;
  int rounds = 0;
  for (; rounds < o_.improve_rounds; ++rounds) {
    // Merge consecutive pairs.
    for (int i = 0; i + 1 < static_cast<int>(pts.size());) {
      std::vector<int> both = pts[i].gts;
      both.insert(both.end(), pts[i + 1].gts.begin(), pts[i + 1].gts.end());
      std::sort(both.begin(), both.end());
      const bool has_next = i + 2 < static_cast<int>(pts.size());
      const Vec3 a = at(i - 1);
      const Vec3 b = has_next ? at(i + 2) : Vec3{};
      const double now =
          (dist(a, at(i)) + dist(at(i), at(i + 1)) + (has_next ? dist(at(i + 1), b) : 0.0)) / v +
          pts[i].hover_s + pts[i + 1].hover_s;
      int c;
      double h;
      const double cand = best_for(both, a, has_next ? &b : nullptr, c, h);
      if (c >= 0 && cand < now - 1e-9) {
        pts[i] = {pos_[c], both, h, c};
        pts.erase(pts.begin() + i + 1);
      } else {
        ++i;
      }
    }
    // Move each point within the candidates serving its GTs.
    for (int i = 0; i < static_cast<int>(pts.size()); ++i) {
      const bool has_next = i + 1 < static_cast<int>(pts.size());
      const Vec3 a = at(i - 1);
      const Vec3 b = has_next ? at(i + 1) : Vec3{};
      const double now = (dist(a, at(i)) + (has_next ? dist(at(i), b) : 0.0)) / v + pts[i].hover_s;
      int c;
      double h;
      const double cand = best_for(pts[i].gts, a, has_next ? &b : nullptr, c, h);
      if (c >= 0 && cand < now - 1e-9) {
        pts[i].position = pos_[c];
        pts[i].candidate = c;
        pts[i].hover_s = h;
      }
    }
    settle();
    const double t = total();
    if (t < best_cost - 1e-9) {
      best_cost = t;
      best_pts = pts;
    } else {
      ++rounds;
      break;
    }
  }
  HoverPlan p;
  p.points = std::move(best_pts);
  p.rounds = rounds;
  fill_totals(start, p);
  return p;
}

LosFlight fly_los_only(const env::World& w, const Vec3& start, const Route& route, int stop_after) {
  env::Env e(w.los_params, w.city, w.los_model);
  env::Realization r;
  r.start = start;
  e.reset(r);
  auto policy = follow_route(route);
  size_t next = 0;  // the follower's waypoint index, mirrored
  LosFlight out;
  while (!e.done()) {
    if (stop_after >= 0) {
      const Vec3 q = e.position();
      while (next < route.size()) {
        const auto& wp = route[next];
        const bool all = !wp.gts.empty() && std::all_of(wp.gts.begin(), wp.gts.end(),
                                                        [&](int k) { return e.served(k); });
        if (all || dist(q, wp.position) < 1e-6)
          ++next;
        else
          break;
      }
      if (next > static_cast<size_t>(stop_after)) {
        out.stopped = true;
        break;
      }
    }
    e.step(policy(e));
  }
  out.position = e.position();
  out.served.resize(e.gt_count());
  for (int k = 0; k < e.gt_count(); ++k) out.served[k] = e.served(k);
  const auto& m = e.metrics();
  out.served_count = e.served_count();
  out.steps = m.steps;
  out.mission_time_s = m.mission_time_s;
  out.flight_m = m.flight_distance_m;
  out.hover_s = m.hover_time_s;
  out.violations = m.violations;
  out.done = e.done();
  return out;
}

}  // namespace tdctm::plan
