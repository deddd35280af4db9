#include "tdctm/plan/hover.hpp"
#include "tdctm/plan/subset_dp.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include "tdctm/util/rng.hpp"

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
  if (ils_iterations < 0 || ils_iterations > 1000000)
    return bad("ils_iterations", ils_iterations, "in [0, 1000000]");
  if (ils_remove_max < 1 || ils_remove_max > 1000)
    return bad("ils_remove_max", ils_remove_max, "in [1, 1000]");
  if (exact_max_gts < 0 || exact_max_gts > 16)
    return bad("exact_max_gts", exact_max_gts, "in [0, 16]");
  if (exact_window_gts < 0 || exact_window_gts > 16)
    return bad("exact_window_gts", exact_window_gts, "in [0, 16]");
  if (alternatives < 0 || alternatives > 1000)
    return bad("alternatives", alternatives, "in [0, 1000]");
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
  j["ils_accepted"] = ils_accepted;
  if (!std::isnan(exact_gain_s)) j["exact_gain_s"] = exact_gain_s;
  j["windows_accepted"] = windows_accepted;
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
  // The objective's prices. Time: s per metre at v_max, 1 per hover second. Energy (J): level
  // flight at the speed of least energy per metre (argmin P(V) / V up to v_max, 1 mm/s grid),
  // P(V) / V per metre, P(0) per hover second (env::propulsion_power_w).
  cruise_ = world.params.uav.max_speed_mps;
  per_m_ = 1 / cruise_;
  per_h_ = 1;
  if (o_.objective == Objective::kEnergy) {
    const auto& e = world.params.energy;
    double best = std::numeric_limits<double>::infinity();
    for (double v = 1e-3; v <= world.params.uav.max_speed_mps + 1e-12; v += 1e-3)
      if (const double j = env::propulsion_power_w(e, v) / v; j < best) best = j, cruise_ = v;
    per_m_ = best;
    per_h_ = env::propulsion_power_w(e, 0.0);
  }
  // Hover time of a lone GT on the region's edge: the most any GT of a point can add.
  h_edge_ = *std::max_element(world.file_bits.begin(), world.file_bits.end()) /
            (world.params.channel.bandwidth_hz *
             std::log2(1 + cov.threshold() * world.params.channel.antennas));
  by_gt_.assign(k_, {});
  by_gt_coarse_.assign(k_, {});
  for (int c = 0; c < candidate_count(); ++c) {
    // Coarse: every other candidate in x, y and z (node indices i / s, j / s, l even).
    const long i = std::lround(pos_[c].x / cov.dx()) / s, j = std::lround(pos_[c].y / cov.dy()) / s;
    const long l = cov.dz() > 0 ? std::lround((pos_[c].z - world.params.uav.z_min_m) / cov.dz()) : 0;
    const bool coarse = i % 2 == 0 && j % 2 == 0 && l % 2 == 0;
    coarse_.push_back(coarse);
    for (int k = 0; k < k_; ++k)
      if (bits(c)[k / 64] >> (k % 64) & 1) {
        by_gt_[k].push_back(c);
        if (coarse) by_gt_coarse_[k].push_back(c);
      }
  }
  // A GT whose region holds no coarse candidate keeps all of its candidates there.
  for (int k = 0; k < k_; ++k)
    if (by_gt_coarse_[k].empty()) by_gt_coarse_[k] = by_gt_[k];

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
    const bool los = w_->city.sees(gts[i], q);
    g[i] = m.rho1_los_only(q, gts[i], los);  // los_only: |a_0|^2 = 1, so rho1 = SNR gain
    r[i] = g[i];
  }
  const double bw = w_->params.channel.bandwidth_hz;
  // A lone GT gets maximum-ratio transmission: rho2 = gain |a|^2 = gain N_t (what serve()
  // computes, without the channel vector).
  if (n == 1) return w_->file_bits[gts[0]] / (bw * std::log2(1 + g[0] * m.antennas()));
  return channel::serve(m, ws, q, gts.data(), r, g, n, 0, 0, w_->file_bits.data(), bw).hover_s;
}

double HoverPlanner::leg_s(const Vec3& a, const Vec3& b) const {
  const auto& u = w_->params.uav;
  const double step_m = u.max_speed_mps * u.flight_time_s;
  return std::max(1.0, std::ceil(dist(a, b) / step_m - 1e-9)) * u.flight_time_s;
}

double HoverPlanner::landing_cost(const Vec3& from, const std::vector<int>& gts,
                                  const Vec3* next, const Vec3& q) const {
  return leg_s(from, q) + hover_time_s(q, gts) +
         (next ? dist(q, *next) / w_->params.uav.max_speed_mps : 0.0);
}

int HoverPlanner::landing(const Vec3& from, const std::vector<int>& gts, const Vec3* next,
                          const std::function<bool(const Vec3&)>& reachable,
                          double* cost) const {
  const auto& u = w_->params.uav;
  channel::ServiceWorkspace ws(k_, w_->params.channel.antennas);
  std::vector<std::pair<double, int>> by_flight;
  double f_min = kInf;
  const auto cands = candidates_serving(gts);
  auto flight = [&](int c) {
    return leg_s(from, pos_[c]) + (next ? dist(pos_[c], *next) / u.max_speed_mps : 0.0);
  };
  for (int c : cands) f_min = std::min(f_min, flight(c));
  // As in the plan's search: no candidate's hover exceeds |gts| h_edge.
  const double cap = f_min + static_cast<double>(gts.size()) * h_edge_;
  for (int c : cands)
    if (const double f = flight(c); f <= cap) by_flight.emplace_back(f, c);
  std::sort(by_flight.begin(), by_flight.end());
  double best = kInf;
  int pick = -1;
  for (const auto& [f, c] : by_flight) {
    if (f >= best) break;
    if (!reachable(pos_[c])) continue;
    const double t = f + hover_time_ws(ws, pos_[c], gts);
    if (t < best) best = t, pick = c;
  }
  if (cost) *cost = best;
  return pick;
}

void HoverPlanner::order(const Vec3& start, std::vector<HoverPoint>& pts,
                         const TourOptions& tour) const {
  if (pts.size() < 2) return;
  std::vector<Point3> p;
  for (const auto& h : pts) p.push_back({h.position.x, h.position.y, h.position.z});
  const auto cost = CostMatrix::from_points({start.x, start.y, start.z}, p);
  TourOptions t = tour;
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
  p.flight_time_s = p.flight_m / cruise_;
  p.uncovered = uncovered_;
}

HoverPlan HoverPlanner::ordered_cover(const Vec3& start) const {
  HoverPlan p;
  p.points = cover_;
  order(start, p.points, o_.tour);
  fill_totals(start, p);
  return p;
}

// The search of plan(): the points in visiting order and the moves on them. A plan's cost is
// the sum over its points of (flight in) / v_max + hover, with each GT given to the first point
// of the order whose candidate serves it.
struct HoverPlanner::Search {
  using Pts = std::vector<HoverPoint>;
  const HoverPlanner& hp;
  Vec3 start;
  double per_m, per_h;  // the objective: cost per metre flown and per second of hover
  channel::ServiceWorkspace ws;
  std::vector<std::pair<double, int>> by_flight;
  std::vector<int> stamp;
  int stamp_id = 0;
  TourOptions tour;  // the ordering of settle()
  Bits want;         // the GTs to plan for (not served yet)

  // Memos of the search (a plan revisits the same GT sets, points and neighbours many times):
  // key = GT set as a bit mask, a candidate (or -1) and up to two positions.
  struct Key {
    Bits mask;
    int c = -1;
    std::array<double, 7> xyz{};
    bool operator==(const Key&) const = default;
  };
  struct KeyHash {
    size_t operator()(const Key& k) const {
      std::uint64_t h = util::mix64(static_cast<std::uint64_t>(k.c));
      for (auto w : k.mask) h = util::mix64(h ^ w);
      for (double d : k.xyz) h = util::mix64(h ^ std::bit_cast<std::uint64_t>(d));
      return static_cast<size_t>(h);
    }
  };
  struct Best {
    double cost;
    int c;
    double h;
  };
  std::unordered_map<Key, double, KeyHash> hover_memo;
  std::unordered_map<Key, std::vector<int>, KeyHash> serving_memo;
  std::unordered_map<Key, Best, KeyHash> best_memo;

  Bits mask_of(const std::vector<int>& gts) const {
    Bits m(hp.words_, 0);
    for (int k : gts) m[k / 64] |= std::uint64_t{1} << (k % 64);
    return m;
  }
  double hover_of(int c, const std::vector<int>& gts) {
    Key key{mask_of(gts), c, {}};
    const auto it = hover_memo.find(key);
    if (it != hover_memo.end()) return it->second;
    const double h = hp.hover_time_ws(ws, hp.pos_[c], gts);
    hover_memo.emplace(std::move(key), h);
    return h;
  }
  const std::vector<int>& serving(const std::vector<int>& gts) {
    Key key{mask_of(gts), -1, {}};
    auto it = serving_memo.find(key);
    if (it == serving_memo.end()) it = serving_memo.emplace(key, hp.candidates_serving(gts)).first;
    return it->second;
  }

  Search(const HoverPlanner& h, const Vec3& s)
      : hp(h),
        start(s),
        per_m(h.per_m_),
        per_h(h.per_h_),
        ws(h.k_, h.w_->params.channel.antennas),
        stamp(h.candidate_count(), 0),
        tour(h.o_.tour),
        want(h.words_, 0) {
    for (int k = 0; k < h.k_; ++k) want[k / 64] |= std::uint64_t{1} << (k % 64);
  }
  bool wanted(int k) const { return want[k / 64] >> (k % 64) & 1; }

  bool has(int c, int k) const { return hp.bits(c)[k / 64] >> (k % 64) & 1; }
  Vec3 at(const Pts& p, int i) const { return i < 0 ? start : p[i].position; }

  double total(const Pts& p) const {
    double t = 0;
    for (int i = 0; i < static_cast<int>(p.size()); ++i)
      t += dist(at(p, i - 1), at(p, i)) * per_m + p[i].hover_s * per_h;
    return t;
  }

  // Each GT goes to the first point of the order whose candidate serves it; points left with
  // none are dropped.
  void reassign(Pts& p) {
    Bits done(hp.words_, 0);
    Pts kept;
    for (auto& h : p) {
      std::vector<int> mine;
      for (int k = 0; k < hp.k_; ++k)
        if (has(h.candidate, k) && wanted(k) && !(done[k / 64] >> (k % 64) & 1)) mine.push_back(k);
      for (int w = 0; w < hp.words_; ++w) done[w] |= hp.bits(h.candidate)[w];
      if (mine.empty()) continue;
      if (mine != h.gts) h.hover_s = hover_of(h.candidate, mine);
      h.gts = std::move(mine);
      kept.push_back(std::move(h));
    }
    p = std::move(kept);
  }

  // Order, then reassign; again while reassigning drops points (so the kept order is the tour
  // builder's for exactly the points returned).
  void settle(Pts& p) {
    for (size_t n = 0; n != p.size();) {
      n = p.size();
      hp.order(start, p, tour);
      reassign(p);
    }
  }

  // The candidate serving gts with the least (|a c| + |c b|) / v + hover; b optional. Hover
  // times are evaluated in order of increasing flight time until flight alone is worse.
  double best_for(const std::vector<int>& gts, const Vec3& a, const Vec3* b, int& best_c,
                  double& best_h) {
    Key key{mask_of(gts), b ? 1 : 0,
            {a.x, a.y, a.z, b ? b->x : 0.0, b ? b->y : 0.0, b ? b->z : 0.0, 0.0}};
    if (const auto it = best_memo.find(key); it != best_memo.end()) {
      best_c = it->second.c;
      best_h = it->second.h;
      return it->second.cost;
    }
    by_flight.clear();
    best_c = -1;
    best_h = kInf;
    const auto& cands = serving(gts);
    double f_min = kInf;
    for (int c : cands) {
      const double f = (dist(a, hp.pos_[c]) + (b ? dist(hp.pos_[c], *b) : 0.0)) * per_m;
      f_min = std::min(f_min, f);
    }
    // The best total is at most f_min + |gts| h_edge (a point serves its GTs, each with SNR at
    // least the region's threshold: groups never cost more than serving them one by one).
    const double cap = f_min + static_cast<double>(gts.size()) * hp.h_edge_ * per_h;
    for (int c : cands) {
      const double f = (dist(a, hp.pos_[c]) + (b ? dist(hp.pos_[c], *b) : 0.0)) * per_m;
      if (f <= cap) by_flight.emplace_back(f, c);
    }
    std::sort(by_flight.begin(), by_flight.end());
    double best = kInf;
    for (const auto& [f, c] : by_flight) {
      if (f >= best) break;
      const double h = hover_of(c, gts);
      if (f + h * per_h < best) best = f + h * per_h, best_c = c, best_h = h;
    }
    best_memo.emplace(std::move(key), Best{best, best_c, best_h});
    return best;
  }

  // Merge consecutive pairs into the best candidate serving both.
  bool merge_consecutive(Pts& p) {
    bool changed = false;
    for (int i = 0; i + 1 < static_cast<int>(p.size());) {
      std::vector<int> both = p[i].gts;
      both.insert(both.end(), p[i + 1].gts.begin(), p[i + 1].gts.end());
      std::sort(both.begin(), both.end());
      const bool has_next = i + 2 < static_cast<int>(p.size());
      const Vec3 a = at(p, i - 1);
      const Vec3 b = has_next ? at(p, i + 2) : Vec3{};
      const double now = (dist(a, at(p, i)) + dist(at(p, i), at(p, i + 1)) +
                          (has_next ? dist(at(p, i + 1), b) : 0.0)) * per_m +
                         (p[i].hover_s + p[i + 1].hover_s) * per_h;
      int c;
      double h;
      const double cand = best_for(both, a, has_next ? &b : nullptr, c, h);
      if (c >= 0 && cand < now - 1e-9) {
        p[i] = {hp.pos_[c], both, h, c};
        p.erase(p.begin() + i + 1);
        changed = true;
      } else {
        ++i;
      }
    }
    return changed;
  }

  // Whether some candidate can serve the GTs of both points: every pair of their GTs lies
  // within twice the wake range (a quick test before the candidate search).
  bool may_share(const HoverPoint& x, const HoverPoint& y) const {
    const double r2 = 4 * hp.cov_->wake_range_m() * hp.cov_->wake_range_m();
    for (int k : x.gts)
      for (int l : y.gts) {
        const Vec3 a = hp.w_->city.gt(k), b = hp.w_->city.gt(l);
        if ((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) > r2) return false;
      }
    return true;
  }

  // Merge any two points i < j into one candidate, at i's place or j's, when cheaper.
  bool merge_any(Pts& p) {
    bool changed = false;
    for (int i = 0; i < static_cast<int>(p.size()); ++i)
      for (int j = i + 1; j < static_cast<int>(p.size()); ++j) {
        if (!may_share(p[i], p[j])) continue;
        std::vector<int> both = p[i].gts;
        both.insert(both.end(), p[j].gts.begin(), p[j].gts.end());
        std::sort(both.begin(), both.end());
        const double now = total(p);
        for (int slot : {i, j}) {
          Pts t = p;
          t.erase(t.begin() + (slot == i ? j : i));
          const int s = slot == i ? i : j - 1;
          const bool has_next = s + 1 < static_cast<int>(t.size());
          const Vec3 a = at(t, s - 1);
          const Vec3 b = has_next ? at(t, s + 1) : Vec3{};
          int c;
          double h;
          best_for(both, a, has_next ? &b : nullptr, c, h);
          if (c < 0) break;  // no candidate serves both (the same for either slot)
          t[s] = {hp.pos_[c], both, h, c};
          if (total(t) < now - 1e-9) {
            p = std::move(t);
            changed = true;
            break;
          }
        }
      }
    return changed;
  }

  // Drop a point whose GTs the other points' candidates serve, when that is cheaper.
  bool drop(Pts& p) {
    bool changed = false;
    for (int i = 0; i < static_cast<int>(p.size()) && p.size() > 1;) {
      Bits other(hp.words_, 0);
      for (int j = 0; j < static_cast<int>(p.size()); ++j)
        if (j != i)
          for (int w = 0; w < hp.words_; ++w) other[w] |= hp.bits(p[j].candidate)[w];
      const bool covered = std::all_of(p[i].gts.begin(), p[i].gts.end(), [&](int k) {
        return other[k / 64] >> (k % 64) & 1;
      });
      if (covered) {
        Pts t = p;
        t.erase(t.begin() + i);
        reassign(t);
        if (total(t) < total(p) - 1e-9) {
          p = std::move(t);
          changed = true;
          continue;
        }
      }
      ++i;
    }
    return changed;
  }

  // Move each point within the candidates serving its GTs.
  bool relocate(Pts& p) {
    bool changed = false;
    for (int i = 0; i < static_cast<int>(p.size()); ++i) {
      const bool has_next = i + 1 < static_cast<int>(p.size());
      const Vec3 a = at(p, i - 1);
      const Vec3 b = has_next ? at(p, i + 1) : Vec3{};
      const double now =
          (dist(a, at(p, i)) + (has_next ? dist(at(p, i), b) : 0.0)) * per_m + p[i].hover_s * per_h;
      int c;
      double h;
      const double cand = best_for(p[i].gts, a, has_next ? &b : nullptr, c, h);
      if (c >= 0 && cand < now - 1e-9) {
        p[i].position = hp.pos_[c];
        p[i].candidate = c;
        p[i].hover_s = h;
        changed = true;
      }
    }
    return changed;
  }

  // Rounds of merge, drop, relocate and settle until one gains nothing (at most `rounds`).
  // Returns the rounds done; p is the best plan seen.
  int improve(Pts& p, int rounds) {
    settle(p);
    double best_cost = total(p);
    Pts best = p;
    int r = 0;
    for (; r < rounds; ++r) {
      merge_consecutive(p);
      merge_any(p);
      drop(p);
      relocate(p);
      settle(p);
      const double t = total(p);
      if (t < best_cost - 1e-9) {
        best_cost = t;
        best = p;
      } else {
        ++r;
        break;
      }
    }
    p = std::move(best);
    return r;
  }

  // Greedy insertion: until every GT of `left` is covered, insert the candidate (at its best
  // place in the order) with the least (added flight + hover) / (GTs of left it serves), among
  // the coarse candidates (every other one in x, y and z: relocate() refines the place). The
  // hover time is computed for the 12 best by added flight per GT.
  void recover(Pts& p, Bits left) {
    auto any = [&] { return std::any_of(left.begin(), left.end(), [](auto x) { return x != 0; }); };
    struct Option {
      double est;
      int c, slot, fresh;
      double detour;
    };
    std::vector<Option> opts;
    std::vector<int> gts;
    // e[s] = |anchor s, q| for the n + 1 anchors (the start, then the points): inserting q at
    // slot s < n adds e[s] + e[s + 1] - |anchor s, point s|, at the end e[n]. The same sums as
    // three distances per slot, with n + 1 square roots per candidate instead of 3n + 1 (the
    // replans' searches spend most of their time here).
    std::vector<double> e, base;
    while (any()) {
      ++stamp_id;
      opts.clear();
      const int n = static_cast<int>(p.size());
      base.resize(static_cast<size_t>(n));
      for (int s = 0; s < n; ++s) base[s] = dist(at(p, s - 1), p[s].position);
      e.resize(static_cast<size_t>(n) + 1);
      for (int k = 0; k < hp.k_; ++k) {
        if (!(left[k / 64] >> (k % 64) & 1)) continue;
        for (int c : hp.by_gt_coarse_[k]) {
          if (stamp[c] == stamp_id) continue;
          stamp[c] = stamp_id;
          int fresh = 0;
          for (int w = 0; w < hp.words_; ++w) fresh += std::popcount(hp.bits(c)[w] & left[w]);
          const Vec3& q = hp.pos_[c];
          double best = kInf;
          int slot = 0;
          for (int s = 0; s <= n; ++s) e[s] = dist(at(p, s - 1), q);
          for (int s = 0; s <= n; ++s) {
            const double d = s < n ? e[s] + e[s + 1] - base[s] : e[s];
            if (d < best) best = d, slot = s;
          }
          opts.push_back({best * per_m / fresh, c, slot, fresh, best});
        }
      }
      const size_t m = std::min<size_t>(12, opts.size());
      std::partial_sort(opts.begin(), opts.begin() + m, opts.end(),
                        [](const Option& a, const Option& b) {
                          return a.est < b.est || (a.est == b.est && a.c < b.c);
                        });
      double pick_score = kInf, pick_h = 0;
      const Option* pick = nullptr;
      std::vector<int> pick_gts;
      for (size_t i = 0; i < m; ++i) {
        gts.clear();
        for (int k = 0; k < hp.k_; ++k)
          if (has(opts[i].c, k) && (left[k / 64] >> (k % 64) & 1)) gts.push_back(k);
        const double h = hover_of(opts[i].c, gts);
        const double score = (opts[i].detour * per_m + h * per_h) / opts[i].fresh;
        if (score < pick_score) pick_score = score, pick = &opts[i], pick_h = h, pick_gts = gts;
      }
      p.insert(p.begin() + pick->slot, HoverPoint{hp.pos_[pick->c], pick_gts, pick_h, pick->c});
      for (int w = 0; w < hp.words_; ++w) left[w] &= ~hp.bits(pick->c)[w];
    }
  }

  // Places the points, in their order and with their GTs, by dynamic programming over whole
  // steps: each point may move to a coarse candidate serving its GTs within 2 steps' reach of
  // where it is; the cost is sum over legs of max(1, ceil(|leg| / (v_max delta_ft))) delta_ft +
  // hover, i.e. what the follower flies when no GT wakes en route. The straight-line model of
  // the rest of the search wastes the rest of every leg's last step.
  void step_positions(Pts& p) {
    const int n = static_cast<int>(p.size());
    if (n == 0) return;
    const auto& u = hp.w_->params.uav;
    const double step_m = u.max_speed_mps * u.flight_time_s, reach = 2 * step_m;
    std::vector<std::vector<int>> opt(n);
    std::vector<std::vector<double>> hov(n), cost(n);
    std::vector<std::vector<int>> from(n);
    for (int i = 0; i < n; ++i) {
      opt[i].push_back(p[i].candidate);
      for (int c : serving(p[i].gts))
        if (c != p[i].candidate && hp.coarse_[c] && dist(hp.pos_[c], p[i].position) <= reach)
          opt[i].push_back(c);
      for (int c : opt[i]) hov[i].push_back(hover_of(c, p[i].gts));
      cost[i].assign(opt[i].size(), kInf);
      from[i].assign(opt[i].size(), -1);
    }
    for (size_t j = 0; j < opt[0].size(); ++j)
      cost[0][j] = hp.leg_s(start, hp.pos_[opt[0][j]]) + hov[0][j];
    for (int i = 1; i < n; ++i)
      for (size_t j = 0; j < opt[i].size(); ++j) {
        const Vec3& q = hp.pos_[opt[i][j]];
        for (size_t l = 0; l < opt[i - 1].size(); ++l) {
          const double c = cost[i - 1][l] + hp.leg_s(hp.pos_[opt[i - 1][l]], q);
          if (c < cost[i][j]) cost[i][j] = c, from[i][j] = static_cast<int>(l);
        }
        cost[i][j] += hov[i][j];
      }
    int j = static_cast<int>(std::min_element(cost[n - 1].begin(), cost[n - 1].end()) -
                             cost[n - 1].begin());
    for (int i = n - 1; i >= 0; --i) {
      const int c = opt[i][j];
      p[i].candidate = c;
      p[i].position = hp.pos_[c];
      p[i].hover_s = hov[i][j];
      j = from[i][j];
    }
  }

  // The exact search of HoverOptions::exact_max_gts for the GTs `gts` (at most 16) from the
  // start: a plan minimising sum over legs of max(1, ceil(|leg| / step)) delta_ft + hover of
  // the GTs each point serves first, over the points of the pool (no GT is assumed woken en
  // route; the caller scores the plan by its flight). `seed` points join the pool.
  // Returns false (p untouched) when no sequence of pool points serves every GT.
  bool exact(const std::vector<int>& gts, const Pts& seed, Pts& p) {
    return exact_between(start, nullptr, gts, seed, p);
  }
  // The same between a0 and (when given) b0: the leg from the last point to b0 is priced too.
  bool exact_between(const Vec3& a0, const Vec3* b0, const std::vector<int>& gts, const Pts& seed,
                     Pts& p) {
    const int m = static_cast<int>(gts.size());
    if (m == 0 || m > 16) return false;
    const std::vector<int> pool = exact_pool(gts, seed);
    const int n = static_cast<int>(pool.size());
    // Memory: (sets x pool) and (pool x pool) entries of 4 bytes; refused above 2^25 and 2^24
    // entries (128 and 64 MiB).
    if (n > 32767 || (size_t{1} << m) * static_cast<size_t>(n) > (size_t{1} << 25) ||
        static_cast<size_t>(n) * n > (size_t{1} << 24))
      return false;
    // Each pool point's GTs among gts (bit a = gts[a]) and its hover time per subset of them,
    // computed when first needed.
    std::vector<std::uint32_t> mask(n, 0);
    std::vector<std::vector<int>> own(n);  // the local indices of its GTs
    for (int i = 0; i < n; ++i)
      for (int a = 0; a < m; ++a)
        if (has(pool[i], gts[a])) mask[i] |= 1u << a, own[i].push_back(a);
    std::vector<std::vector<float>> hov(n);
    for (int i = 0; i < n; ++i) hov[i].assign(size_t{1} << own[i].size(), -1.0f);
    std::vector<int> set;
    auto hover = [&](int i, std::uint32_t sub) {
      size_t idx = 0;
      for (size_t b = 0; b < own[i].size(); ++b)
        if (sub >> own[i][b] & 1) idx |= size_t{1} << b;
      float& h = hov[i][idx];
      if (h < 0) {
        set.clear();
        for (int a = 0; a < m; ++a)
          if (sub >> a & 1) set.push_back(gts[a]);
        h = static_cast<float>(hover_of(pool[i], set));
      }
      return static_cast<double>(h);
    };
    // leg[i * n + j]: the flight from pool point i to pool point j.
    std::vector<float> leg(static_cast<size_t>(n) * n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        leg[static_cast<size_t>(i) * n + j] =
            static_cast<float>(hp.leg_s(hp.pos_[pool[i]], hp.pos_[pool[j]]));
    auto visit = [&](int i, std::uint32_t fresh) { return static_cast<float>(hover(i, fresh)); };
    auto end = [&](int i) { return b0 ? static_cast<float>(hp.leg_s(hp.pos_[pool[i]], *b0)) : 0.0f; };
    SubsetTour tour;
    if (!tour.fill(m, mask, leg, visit, end)) return false;
    // The plan: from a0, the table's next point each time, until every GT is served.
    Pts out;
    const Vec3* from = &a0;
    auto flight = [&](int q) { return static_cast<float>(hp.leg_s(*from, hp.pos_[pool[q]])); };
    for (std::uint32_t S = 0; S != tour.full();) {
      const int q = tour.next(S, flight, visit);
      if (q < 0) return false;  // every plan from a0 has an infinite cost
      const std::uint32_t fresh = mask[q] & ~S;
      std::vector<int> mine;
      for (int a = 0; a < m; ++a)
        if (fresh >> a & 1) mine.push_back(gts[a]);
      out.push_back({hp.pos_[pool[q]], mine, hover_of(pool[q], mine), pool[q]});
      S |= fresh;
      from = &hp.pos_[pool[q]];
    }
    p = std::move(out);
    return true;
  }

  // The pool of exact_between for the GTs `gts` (1 to 16 of them): candidate indices, each once.
  std::vector<int> exact_pool(const std::vector<int>& gts, const Pts& seed) {
    // Directions of the pool. Measured (paper's city, K = 10, 25 starts, los_only flights):
    // 16 / 8 directions 88.4 s, 32 / 16: 88.2 s, 64 / 16: 88.1 s (the search alone: 88.6 s).
    constexpr int kSectors = 32, kDirs = 16;
    const int m = static_cast<int>(gts.size());
    const auto& u = hp.w_->params.uav;
    const double z0 = u.z_min_m, z1 = u.z_max_m;
    // The pool: for each GT and each altitude third, the candidate farthest from the GT in
    // each of 32 horizontal sectors (the region's edge: the least flight to serve it); for
    // each two GTs with common candidates, the extremes of that common set in 16 horizontal
    // directions per third; the seed's points.
    ++stamp_id;
    std::vector<int> pool;
    auto take = [&](int c) {
      if (c >= 0 && stamp[c] != stamp_id) stamp[c] = stamp_id, pool.push_back(c);
    };
    auto third = [&](double z) {
      return z1 > z0 ? std::min(2, static_cast<int>(3 * (z - z0) / (z1 - z0))) : 0;
    };
    constexpr double kPi = 3.14159265358979323846;
    std::array<std::pair<double, double>, kDirs> dir;
    for (int d = 0; d < kDirs; ++d)
      dir[d] = {std::cos(2 * kPi * d / kDirs), std::sin(2 * kPi * d / kDirs)};
    for (int a = 0; a < m; ++a) {
      const Vec3 g = hp.w_->city.gt(gts[a]);
      std::array<std::pair<double, int>, 3 * kSectors> far;
      far.fill({-1.0, -1});
      for (int c : hp.by_gt_[gts[a]]) {
        const Vec3& q = hp.pos_[c];
        const double dx = q.x - g.x, dy = q.y - g.y, r2 = dx * dx + dy * dy;
        const int sec = std::min(
            kSectors - 1, static_cast<int>((std::atan2(dy, dx) + kPi) / (2 * kPi) * kSectors));
        auto& f = far[third(q.z) * kSectors + sec];
        if (r2 > f.first) f = {r2, c};
      }
      for (const auto& f : far) take(f.second);
      for (int b = a + 1; b < m; ++b) {
        const Vec3 h = hp.w_->city.gt(gts[b]);
        if (std::hypot(g.x - h.x, g.y - h.y) > 2 * hp.cov_->wake_range_m())
          continue;  // no common point
        const auto& both = serving({gts[a], gts[b]});
        std::array<std::pair<double, int>, 3 * kDirs> ext;
        ext.fill({-kInf, -1});
        for (int c : both) {
          const Vec3& q = hp.pos_[c];
          for (int d = 0; d < kDirs; ++d) {
            const double t = q.x * dir[d].first + q.y * dir[d].second;
            auto& e = ext[third(q.z) * kDirs + d];
            if (t > e.first) e = {t, c};
          }
        }
        for (const auto& e : ext) take(e.second);
      }
    }
    for (const auto& h : seed) take(h.candidate);
    return pool;
  }

  struct Run;  // plan()'s run on this search (defined before plan())
};

HoverPlan HoverPlanner::exact_plan(const LosStart& from, const std::vector<HoverPoint>& seed) const {
  Search s(*this, from.position);
  for (size_t k = 0; k < from.served.size() && static_cast<int>(k) < k_; ++k)
    if (from.served[k]) s.want[k / 64] &= ~(std::uint64_t{1} << (k % 64));
  std::vector<int> gts;
  for (int k = 0; k < k_; ++k)
    if (s.wanted(k) && !by_gt_[k].empty()) gts.push_back(k);
  HoverPlan out;
  s.exact(gts, seed, out.points);
  fill_totals(from.position, out);
  std::erase_if(out.uncovered, [&](int k) { return !s.wanted(k); });
  return out;
}

double HoverPlanner::step_cost_s(const Vec3& start, const std::vector<HoverPoint>& pts) const {
  double t = 0;
  Vec3 prev = start;
  for (const auto& h : pts) {
    t += leg_s(prev, h.position) + h.hover_s;
    prev = h.position;
  }
  return t;
}

// plan()'s run from a mission's state on its search: the best plan so far and its score, the
// steps that improve it, and the best distinct plans scored.
struct HoverPlanner::Search::Run {
  using Score = std::pair<double, double>;
  Search& s;
  const HoverPlanner& hp;
  const LosStart& from;
  Pts best;
  Score best_score{};
  // The best distinct plans scored (HoverOptions::alternatives), best first; two plans of the
  // same score and model cost count as one.
  std::vector<std::pair<Score, Pts>> alts;

  Run(Search& search, const LosStart& f, Pts b)
      : s(search), hp(search.hp), from(f), best(std::move(b)) {}

  void remember(const Score& sc, const Pts& p) {
    if (hp.o_.alternatives <= 0 || p.empty()) return;
    if (static_cast<int>(alts.size()) == hp.o_.alternatives && !(sc < alts.back().first)) return;
    for (const auto& a : alts)
      if (std::abs(a.first.first - sc.first) < 1e-9 && std::abs(a.first.second - sc.second) < 1e-9)
        return;
    const auto at = std::upper_bound(alts.begin(), alts.end(), sc,
                                     [](const auto& v, const auto& e) { return v < e.first; });
    alts.insert(at, {sc, p});
    if (static_cast<int>(alts.size()) > hp.o_.alternatives) alts.pop_back();
  }

  // A plan's score: its model cost (flight / v_max + hover), or with ils_flown the los_only
  // flight of its route through the shared follower (whole steps, GTs woken en route, skipped
  // waypoints), GTs left unserved first; ties to the model cost.
  Score score(const Pts& p) {
    const double model = s.total(p);
    std::pair<double, double> sc{model, model};
    if (hp.o_.ils_flown) {
      Route route;
      for (const auto& h : p) route.push_back({h.position, h.gts});
      const auto f = fly_los_only(*hp.w_, from, route, -1, hp.cruise_);
      const double flown = hp.o_.objective == Objective::kEnergy ? f.energy_j : f.mission_time_s;
      sc = {1e9 * (hp.k_ - f.served_count) + flown, model};
    }
    remember(sc, p);
    return sc;
  }

  // The iterated local search: `iterations` perturbations of the best plan (consecutive points
  // removed, their GTs recovered, improved), each kept when it scores better (counted in
  // accepted).
  void perturb(int iterations, int& accepted) {
    const Vec3& start = from.position;
    // The perturbations: a pure function of the seed and the start.
    util::Rng rng(util::hash_draw(hp.o_.ils_seed, std::bit_cast<std::uint64_t>(start.x),
                                  std::bit_cast<std::uint64_t>(start.y),
                                  std::bit_cast<std::uint64_t>(start.z)));
    for (int it = 0; it < iterations && !best.empty(); ++it) {
      std::vector<HoverPoint> p = best;
      const int n = static_cast<int>(p.size());
      const int r = 1 + static_cast<int>(rng.below(std::min(hp.o_.ils_remove_max, n)));
      const int at = static_cast<int>(rng.below(n - r + 1));
      p.erase(p.begin() + at, p.begin() + at + r);
      // The GTs that no kept point's candidate serves (and some candidate does).
      Bits left(hp.words_, 0);
      for (int k = 0; k < hp.k_; ++k)
        if (!hp.by_gt_[k].empty() && s.wanted(k)) left[k / 64] |= std::uint64_t{1} << (k % 64);
      for (const auto& h : p)
        for (int w = 0; w < hp.words_; ++w) left[w] &= ~hp.bits(h.candidate)[w];
      s.recover(p, std::move(left));
      s.improve(p, hp.o_.improve_rounds);
      const auto sc = score(p);
      if (sc.first < best_score.first - 1e-9 ||
          (sc.first <= best_score.first + 1e-9 && sc.second < best_score.second - 1e-9)) {
        best_score = sc;
        best = std::move(p);
        ++accepted;
      }
    }
  }

  // After accepted perturbations: the best plan improved with the full ordering options.
  void order_fully() {
    // The full ordering; kept only if it scores no worse.
    auto full = best;
    s.tour = hp.o_.tour;
    s.improve(full, hp.o_.improve_rounds);
    if (score(full) <= best_score) best = std::move(full);
  }

  // The exact search for all of wanted_gts, the best plan's points in its pool; kept if it flies
  // faster. gain: how much faster it flew.
  void exact_all(const std::vector<int>& wanted_gts, double& gain) {
    std::vector<HoverPoint> ex;
    if (s.exact(wanted_gts, best, ex)) {
      const auto sc = score(ex);
      gain = best_score.first - sc.first;
      if (sc.first < best_score.first - 1e-9) best_score = sc, best = std::move(ex);
    }
  }

  // Windows: consecutive points with at most exact_window_gts GTs, re-planned exactly
  // between the point before and the point after; kept when the flight is faster (counted in
  // accepted).
  // Measured (paper's city, rician, 25 starts, K = 25 / 40, with replanning): windows of 5
  // GTs 127.0 / 159.8 s, 6: 126.3 / 159.6, 7: 126.7 / 160.0, 6 twice over: 126.5 / 159.3
  // (none: 127.0 / 161.2). One pass, windows of 6 in the ompl solver.
  void exact_windows(int& accepted) {
    const Vec3& start = from.position;
    for (size_t i = 0; i < best.size(); ++i) {
      size_t j = i;
      int count = 0;
      while (j < best.size() &&
             count + static_cast<int>(best[j].gts.size()) <= hp.o_.exact_window_gts)
        count += static_cast<int>(best[j].gts.size()), ++j;
      if (j <= i + 1) continue;  // one point: relocate() has placed it
      std::vector<int> T;
      std::vector<HoverPoint> seed(best.begin() + i, best.begin() + j);
      for (const auto& h : seed) T.insert(T.end(), h.gts.begin(), h.gts.end());
      std::sort(T.begin(), T.end());
      const Vec3 a = i == 0 ? start : best[i - 1].position;
      const Vec3* b = j < best.size() ? &best[j].position : nullptr;
      std::vector<HoverPoint> mid;
      if (!s.exact_between(a, b, T, seed, mid)) continue;
      auto cand = best;
      cand.erase(cand.begin() + i, cand.begin() + j);
      cand.insert(cand.begin() + i, mid.begin(), mid.end());
      s.reassign(cand);
      const auto sc = score(cand);
      if (sc.first < best_score.first - 1e-9) best_score = sc, best = std::move(cand), ++accepted;
    }
  }

  // Whole-step placement (Search::step_positions), kept if it scores no worse.
  void place_in_steps() {
    auto placed = best;
    s.step_positions(placed);
    if (score(placed) <= score(best)) best = std::move(placed);
  }

  // The alternatives (HoverOptions::alternatives), the best plan among them, best first.
  void take_alternatives(std::vector<Pts>& out) {
    remember(score(best), best);
    for (auto& a : alts) out.push_back(std::move(a.second));
  }
};

HoverPlan HoverPlanner::plan(const Vec3& start, int ils_iterations) const {
  return plan(LosStart{start, {}, 0}, ils_iterations);
}

HoverPlan HoverPlanner::plan(const LosStart& from, int ils_iterations, bool exact_passes) const {
  if (ils_iterations < 0) ils_iterations = o_.ils_iterations;
  const Vec3& start = from.position;
  Search s(*this, start);
  for (size_t k = 0; k < from.served.size() && static_cast<int>(k) < k_; ++k)
    if (from.served[k]) s.want[k / 64] &= ~(std::uint64_t{1} << (k % 64));
  Search::Run run(s, from, cover_);
  HoverPlan out;
  out.rounds = s.improve(run.best, o_.improve_rounds);
  run.best_score = run.score(run.best);
  // Inside the search the points are ordered exactly up to 7 (Held-Karp at 12 points costs
  // about 3 ms, and a plan is ordered a few times per perturbation), by 2-opt + Or-opt from the
  // current order beyond; the result is ordered with the full options at the end.
  s.tour.exact_max_points = std::min(o_.tour.exact_max_points, 7);
  run.perturb(ils_iterations, out.ils_accepted);
  if (out.ils_accepted > 0) run.order_fully();
  // The exact search where few GTs are left (HoverOptions::exact_max_gts), the search's points
  // in its pool; kept if it flies faster.
  std::vector<int> wanted_gts;
  for (int k = 0; k < k_; ++k)
    if (s.wanted(k) && !by_gt_[k].empty()) wanted_gts.push_back(k);
  if (exact_passes && !wanted_gts.empty() && static_cast<int>(wanted_gts.size()) <= o_.exact_max_gts)
    run.exact_all(wanted_gts, out.exact_gain_s);
  if (exact_passes && o_.exact_window_gts > 0 && static_cast<int>(wanted_gts.size()) > o_.exact_max_gts)
    run.exact_windows(out.windows_accepted);
  if (o_.step_positions && o_.objective == Objective::kTime && !run.best.empty())
    run.place_in_steps();
  if (o_.alternatives > 0) run.take_alternatives(out.alternatives);
  out.points = std::move(run.best);
  fill_totals(start, out);
  std::erase_if(out.uncovered, [&](int k) { return !s.wanted(k); });
  return out;
}

LosFlight fly_los_only(const env::World& w, const Vec3& start, const Route& route, int stop_after,
                       double cruise_mps) {
  return fly_los_only(w, LosStart{start, {}, 0}, route, stop_after, cruise_mps);
}

MeanFlight mean_flight(const env::World& w, const LosStart& from, const Route& route, int samples,
                       std::uint64_t seed, double cruise_mps) {
  env::Env e(w.params, w.city, w.model);
  std::vector<unsigned char> served(e.gt_count(), 0);
  for (size_t k = 0; k < from.served.size() && k < served.size(); ++k) served[k] = from.served[k] != 0;
  MeanFlight out;
  for (int s = 0; s < samples; ++s) {
    env::Realization r;
    r.start = from.position;
    r.fading_seed = util::hash_draw(seed, 0x5a3e, static_cast<std::uint64_t>(s));
    e.reset(r, served, from.steps_done);
    auto policy = follow_route(route, std::numeric_limits<double>::quiet_NaN(), cruise_mps);
    while (!e.done()) e.step(policy(e));
    out.time_s += e.metrics().mission_time_s / samples;
    out.energy_j += e.metrics().energy_j / samples;
  }
  return out;
}

LosFlight fly_los_only(const env::World& w, const LosStart& from, const Route& route,
                       int stop_after, double cruise_mps) {
  env::Env e(w.los_params, w.city, w.los_model);
  env::Realization r;
  r.start = from.position;
  if (from.served.empty() && from.steps_done == 0) {
    e.reset(r);
  } else {
    std::vector<unsigned char> served(e.gt_count(), 0);
    for (size_t k = 0; k < from.served.size() && k < served.size(); ++k) served[k] = from.served[k] != 0;
    e.reset(r, served, from.steps_done);
  }
  auto policy = follow_route(route, std::numeric_limits<double>::quiet_NaN(), cruise_mps);
  size_t next = 0;  // the follower's waypoint index, mirrored
  LosFlight out;
  while (!e.done()) {
    if (stop_after >= 0) {
      next = next_waypoint(e, route, next);
      if (next > static_cast<size_t>(stop_after)) {
        out.stopped = true;
        break;
      }
    }
    e.step(policy(e));
    out.served_by_step.push_back(e.served_count());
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
  out.energy_j = m.energy_j;
  out.violations = m.violations;
  out.done = e.done();
  return out;
}

}  // namespace tdctm::plan
