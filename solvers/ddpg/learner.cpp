#include "ddpg/learner.hpp"

#include "tdctm/plan/follower.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <utility>
#include <vector>

namespace tdctm::ddpg {

const char* to_string(StateKind s) {
  return s == StateKind::kPaper ? "paper" : s == StateKind::kNearest ? "nearest" : "gts";
}
const char* to_string(ActionKind a) { return a == ActionKind::kPolar ? "polar" : "cartesian"; }
const char* to_string(RewardKind r) { return r == RewardKind::kPaper ? "paper" : "time"; }
const char* to_string(PotentialKind p) { return p == PotentialKind::kNearest ? "nearest" : "tour"; }

bool LearnerOptions::is_valid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (nearest < 1 || nearest > kMaxNearest)
    return fail("nearest = " + std::to_string(nearest) + ", allowed: [1, " +
                std::to_string(kMaxNearest) + "]");
  if (!(vertical_scale > 0 && vertical_scale <= 1))
    return fail("vertical_scale = " + std::to_string(vertical_scale) + ", allowed: (0, 1]");
  if (stall < 0 || stall > 100000)
    return fail("stall = " + std::to_string(stall) + ", allowed: [0, 100000] (0 = off)");
  if (stall > 0 && state == StateKind::kPaper)
    return fail("stall = " + std::to_string(stall) + " needs state=nearest or state=gts (the "
                "paper's state has no such feature)");
  if (stay_inside && action != ActionKind::kCartesian)
    return fail("stay_inside = true needs action=cartesian");
  if (rotate && (state != StateKind::kNearest || action != ActionKind::kCartesian))
    return fail("rotate = true needs state=nearest and action=cartesian");
  if (path && state != StateKind::kNearest)
    return fail(std::string("path = true needs state=nearest (state is ") + to_string(state) + ")");
  if (path_exact < 0 || path_exact > kMaxPathExact)
    return fail("path_exact = " + std::to_string(path_exact) + ", allowed: [0, " +
                std::to_string(kMaxPathExact) + "] (0 = off)");
  if (path_exact > 0 && !path) return fail("path_exact > 0 needs path = true");
  if (path_spots && !path) return fail("path_spots = true needs path = true");
  if (path_cover < 0 || path_cover > kMaxPathCover)
    return fail("path_cover = " + std::to_string(path_cover) + ", allowed: [0, " +
                std::to_string(kMaxPathCover) + "] (0 = off)");
  if (path_cover > 0 && !path) return fail("path_cover > 0 needs path = true");
  if (lookahead && !(approach && path))
    return fail("lookahead = true needs approach = true and path = true");
  if (approach && state != StateKind::kNearest)
    return fail(std::string("approach = true needs state=nearest (state is ") + to_string(state) +
                ")");
  if (los && state != StateKind::kNearest)
    return fail(std::string("los = true needs state=nearest (state is ") + to_string(state) + ")");
  if (!(std::isfinite(shaping) && shaping >= 0))
    return fail("shaping = " + std::to_string(shaping) + ", allowed: >= 0");
  return true;
}

namespace {
double approach_radius(const env::Env& e, const Vec3& g, double z);
// Whether q is in GT g's approach range (within approach_radius at q.z, plus slack metres) and
// sees it on the city map: approach_point's rule for q itself, and path_cover's for a spot that
// serves the GT (with a micrometre of slack: a spot on a ring at r is at r from its GT only up
// to rounding).
bool in_approach_range(const env::Env& e, const Vec3& g, const Vec3& q, double slack = 0) {
  const double r = approach_radius(e, g, q.z);
  return r >= 0 && std::hypot(q.x - g.x, q.y - g.y) <= r + slack && e.city().los(q, g);
}
// path_cover's approach point of GT g, served from spot: the UAV's own position q once it is in
// g's approach range (approach_point's rule), else the spot.
Vec3 cover_approach(const env::Env& e, const Vec3& g, const Vec3& q, const Vec3& spot) {
  return in_approach_range(e, g, q) ? q : spot;
}
}  // namespace

Learner::Learner(const scenario::Params& p, const LearnerOptions& o) : p_(&p), o_(o) {
  mst_d_.reserve(static_cast<size_t>(p.gts.count));
  mst_i_.reserve(static_cast<size_t>(p.gts.count));
  std::string err;
  if (!o_.is_valid(&err)) throw std::invalid_argument("ddpg: " + err);
}

int Learner::state_dim(int k) const {
  switch (o_.state) {
    case StateKind::kPaper: return 2 * k + 4;
    case StateKind::kNearest:
      return nearest_features() * o_.nearest + 5 + (o_.stall > 0) + (o_.rotate ? 2 : 0);
    case StateKind::kGts: return 3 * k + 5 + (o_.stall > 0);
  }
  return 0;
}

void Learner::observe(const env::Env& e, float* out) const {
  if (o_.state == StateKind::kPaper) {
    const auto obs = e.observation();
    std::copy(obs.begin(), obs.end(), out);
    return;
  }
  const double D = p_->city.area_m;
  const Vec3 q = e.position();
  float* o = out;
  if (o_.state == StateKind::kGts) {
    for (int k = 0; k < e.gt_count(); ++k, o += 3) {
      if (e.served(k)) {
        o[0] = o[1] = o[2] = 0.0f;
        continue;
      }
      const Vec3 g = e.city().gt(k);
      o[0] = static_cast<float>((g.x - q.x) / D);
      o[1] = static_cast<float>((g.y - q.y) / D);
      o[2] = 1.0f;
    }
    write_own(e, o, 0.0);
    return;
  }
  const int m = o_.nearest;
  // With path, the first M GTs of path_order; else the M nearest unserved GTs by squared
  // horizontal distance, kept sorted by insertion (M is small: O(K M) with no allocation; ties
  // keep the lower index first).
  std::array<std::pair<double, int>, LearnerOptions::kMaxNearest> best;
  int found = 0;
  // path_cover: the spot that serves each listed GT (when `covered`).
  std::array<Vec3, LearnerOptions::kMaxNearest> cover_at;
  bool covered = false;
  if (o_.path) {
    std::array<int, LearnerOptions::kMaxNearest> order;
    found = path_order(e, order.data(), m, cover_at.data(), &covered);
    for (int i = 0; i < found; ++i) {
      const Vec3 g = e.city().gt(order[i]);
      best[i] = {(g.x - q.x) * (g.x - q.x) + (g.y - q.y) * (g.y - q.y), order[i]};
    }
  } else {
    for (int k = 0; k < e.gt_count(); ++k) {
      if (e.served(k)) continue;
      const Vec3 g = e.city().gt(k);
      const double d2 = (g.x - q.x) * (g.x - q.x) + (g.y - q.y) * (g.y - q.y);
      if (found == m && d2 >= best[m - 1].first) continue;
      int i = found < m ? found++ : m - 1;
      while (i > 0 && best[i - 1].first > d2) {
        best[i] = best[i - 1];
        --i;
      }
      best[i] = {d2, k};
    }
  }
  // rotate: the frame of the first listed (the nearest, or the path's first); the same choice
  // as frame_angle().
  // lookahead: each listed GT's approach point on the way to the next listed (path order).
  std::array<Vec3, LearnerOptions::kMaxNearest> listed;
  for (int i = 0; i < found; ++i) listed[i] = e.city().gt(best[i].second);
  auto next_of = [&](int i) -> const Vec3* {
    return o_.lookahead && i + 1 < found ? &listed[i + 1] : nullptr;
  };
  // With approach, each listed GT's approach point, computed once (the frame uses the first).
  std::array<Vec3, LearnerOptions::kMaxNearest> ap;
  if (o_.approach)
    for (int i = 0; i < found; ++i)
      ap[i] = covered ? cover_approach(e, listed[i], q, cover_at[i])
                      : approach_point(e, best[i].second, next_of(i));
  double alpha = 0, ca = 1, sa = 0;
  if (o_.rotate && found > 0) {
    alpha = heading_to(q, listed[0], o_.approach ? &ap[0] : nullptr);
    ca = std::cos(alpha), sa = std::sin(alpha);
  }
  const int nf = nearest_features();
  for (int i = 0; i < m; ++i, o += nf) {
    if (i >= found) {
      std::fill(o, o + nf, 0.0f);
      continue;
    }
    const Vec3 g = e.city().gt(best[i].second);
    const double dx = (g.x - q.x) / D, dy = (g.y - q.y) / D;
    // Turned by -alpha (identity without rotate).
    o[0] = static_cast<float>(ca * dx + sa * dy);
    o[1] = static_cast<float>(-sa * dx + ca * dy);
    o[2] = static_cast<float>(std::sqrt(best[i].first) / D);
    o[3] = 1.0f;
    int f = kNearestFeatures;
    if (o_.los) o[f++] = e.city().los(q, g) ? 1.0f : 0.0f;
    if (o_.approach) {
      const Vec3& a = ap[i];
      const double ax = (a.x - q.x) / D, ay = (a.y - q.y) / D;
      o[f++] = static_cast<float>(ca * ax + sa * ay);
      o[f++] = static_cast<float>(-sa * ax + ca * ay);
      o[f++] = static_cast<float>((a.z - q.z) / (p_->uav.z_max_m - p_->uav.z_min_m));
    }
  }
  write_own(e, o, alpha);
}

double Learner::heading_to(const Vec3& q, const Vec3& g, const Vec3* approach) {
  // Toward the approach point while it is a metre or more away horizontally; at it (or
  // straight below or above it), toward the GT.
  const Vec3 t = approach && std::hypot(approach->x - q.x, approach->y - q.y) >= 1.0 ? *approach : g;
  return std::atan2(t.y - q.y, t.x - q.x);
}

double Learner::frame_toward(const env::Env& e, int k, const Vec3* next) const {
  const Vec3 q = e.position(), g = e.city().gt(k);
  if (!o_.approach) return heading_to(q, g, nullptr);
  const Vec3 a = approach_point(e, k, next);
  return heading_to(q, g, &a);
}

double Learner::frame_angle(const env::Env& e) const {
  if (!o_.rotate) return 0.0;
  const Vec3 q = e.position();
  if (o_.path) {
    int two[2] = {-1, -1};
    Vec3 at[2];
    bool covered = false;
    // As observe(): the next listed GT exists only when the state lists two or more.
    const int n = path_order(e, two, o_.lookahead ? std::min(2, o_.nearest) : 1, at, &covered);
    if (n == 0) return 0.0;
    if (covered) {
      const Vec3 g = e.city().gt(two[0]);
      if (!o_.approach) return heading_to(q, g, nullptr);
      const Vec3 a = cover_approach(e, g, q, at[0]);
      return heading_to(q, g, &a);
    }
    const Vec3 next = n > 1 ? e.city().gt(two[1]) : Vec3{};
    return frame_toward(e, two[0], n > 1 ? &next : nullptr);
  }
  const int nearest = nearest_unserved(e);
  return nearest < 0 ? 0.0 : frame_toward(e, nearest);
}

int Learner::nearest_unserved(const env::Env& e) const {
  const Vec3 q = e.position();
  double best = std::numeric_limits<double>::infinity();
  int nearest = -1;
  for (int k = 0; k < e.gt_count(); ++k) {
    if (e.served(k)) continue;
    const Vec3 g = e.city().gt(k);
    const double d2 = (g.x - q.x) * (g.x - q.x) + (g.y - q.y) * (g.y - q.y);
    if (d2 < best) best = d2, nearest = k;
  }
  return nearest;
}

Vec3 Learner::rule_target(const env::Env& e) const {
  const Vec3 q = e.position();
  int two[2] = {-1, -1};
  Vec3 at[2];
  bool covered = false;
  int n = 0;
  if (o_.path) {
    // As observe(): the next listed GT exists only when the state lists two or more.
    n = path_order(e, two, o_.lookahead ? std::min(2, o_.nearest) : 1, at, &covered);
  } else {
    two[0] = nearest_unserved(e);
    n = two[0] >= 0 ? 1 : 0;
  }
  if (n == 0) return q;
  const Vec3 g = e.city().gt(two[0]);
  const Vec3 above{g.x, g.y, q.z};
  Vec3 a = above;
  if (covered) {
    a = o_.approach ? cover_approach(e, g, q, at[0]) : at[0];
  } else if (o_.approach) {
    const Vec3 next = n > 1 ? e.city().gt(two[1]) : Vec3{};
    a = approach_point(e, two[0], n > 1 ? &next : nullptr);
  }
  return norm(a - q) >= 1.0 ? a : above;
}

namespace {

// The horizontal radius at altitude z of GT g's line-of-sight wake range with kApproachMarginDb
// to spare, x 0.95 (the candidates of approach_point and of path_spots); -1 where z is out of
// that range.
double approach_radius(const env::Env& e, const Vec3& g, double z) {
  const double range = e.model().los_range_m() * std::pow(10.0, -kApproachMarginDb / 20.0);
  const double h2 = (z - g.z) * (z - g.z);
  return h2 < range * range ? 0.95 * std::sqrt(range * range - h2) : -1.0;
}

}  // namespace

Vec3 Learner::approach_point(const env::Env& e, int k, const Vec3* next) const {
  const Vec3 q = e.position(), g = e.city().gt(k);
  const auto& u = p_->uav;
  const double D = p_->city.area_m;
  auto radius = [&](double z) { return approach_radius(e, g, z); };
  const double dq = std::hypot(q.x - g.x, q.y - g.y);
  if (in_approach_range(e, g, q)) return q;
  // At most 2 altitudes x (1 + 16 + 32 + 1) candidates, with their score: the squared
  // distance to q, or with next the way q -> c -> next (3D, then horizontal).
  std::array<std::pair<double, Vec3>, 100> c;
  int n = 0;
  auto add = [&](double x, double y, double z) {
    if (x < 0 || x > D || y < 0 || y > D) return;
    const double d2 = (x - q.x) * (x - q.x) + (y - q.y) * (y - q.y) + (z - q.z) * (z - q.z);
    c[n++] = {next ? std::sqrt(d2) + std::hypot(next->x - x, next->y - y) : d2, Vec3{x, y, z}};
  };
  const double zs[2] = {q.z, u.z_max_m};
  for (int a = 0; a < (q.z < u.z_max_m ? 2 : 1); ++a) {
    const double z = zs[a], r = radius(z);
    if (r < 0) continue;
    add(g.x, g.y, z);
    for (int j = 0; j < 16; ++j) {
      const double t = j * std::numbers::pi / 8;
      add(g.x + 0.5 * r * std::cos(t), g.y + 0.5 * r * std::sin(t), z);
    }
    for (int j = 0; j < 32; ++j) {
      const double t = j * std::numbers::pi / 16;
      add(g.x + r * std::cos(t), g.y + r * std::sin(t), z);
    }
    if (dq > 0) add(g.x + r * (q.x - g.x) / dq, g.y + r * (q.y - g.y) / dq, z);
  }
  // Least score first (stable: ties keep the order listed).
  std::stable_sort(c.begin(), c.begin() + n,
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (int i = 0; i < n; ++i)
    if (e.city().los(c[i].second, g)) return c[i].second;
  return {g.x, g.y, u.z_max_m};
}

namespace {

// A per-thread cache of a few tables: the one `holds` accepts, else the next one round-robin
// (*fresh = true: the caller fills it).
template <class Table, size_t N, class Holds>
Table& cached_table(std::array<Table, N>& tables, int& replace, const Holds& holds, bool* fresh) {
  for (auto& c : tables)
    if (holds(c)) {
      *fresh = false;
      return c;
    }
  Table& t = tables[replace];
  replace = (replace + 1) % static_cast<int>(N);
  *fresh = true;
  return t;
}

// The shortest open path from node 0 over nodes 1..n of the distance D (Held-Karp), as
// seq = 0, then the n nodes in order. h[S][j] (j in S, S a set of a table's GTs as bits) is the
// shortest path that starts at j and visits all of S; it does not depend on node 0 (the UAV),
// and a table built for a set U0 holds it for every subset of U0. So tables are kept per thread
// (`set_key`: the metric, then the GTs' indices and positions, key[3..]) and one is built only
// when no kept table's set holds every unserved GT: once per mission from the step at which
// path_exact GTs are left (a GT served only shrinks the set). Ties: the lower GT index (node
// order and a table's order are both ascending GT indices, so a subset's answer does not depend
// on the table it is read from).
template <class Dist>
void exact_path(int n, const Dist& D, std::vector<int>& seq, const std::vector<double>& key) {
  struct Table {
    std::vector<double> set_key, h;
    std::vector<signed char> next;
    int n = 0;
  };
  // Several envs may share a thread (training's envs); a few tables avoid rebuilding one
  // each step when they alternate. Replaced round-robin.
  constexpr int kTables = 8;
  thread_local std::array<Table, kTables> tables;
  thread_local int replace = 0;
  // pos[j]: the place in the table of node j + 1's GT.
  std::array<int, LearnerOptions::kMaxPathExact> pos{};
  auto holds = [&](const Table& c) {
    if (c.set_key.empty() || c.set_key[0] != key[3]) return false;
    int at = 0;  // the table's GT being compared (triples from set_key[1])
    for (int j = 0; j < n; ++j) {
      const double* mine = &key[4 + 3 * static_cast<size_t>(j)];
      while (at < c.n && c.set_key[1 + 3 * static_cast<size_t>(at)] < mine[0]) ++at;
      if (at == c.n || !std::equal(mine, mine + 3, &c.set_key[1 + 3 * static_cast<size_t>(at)]))
        return false;
      pos[j] = at++;
    }
    return true;
  };
  bool fresh = false;
  Table* t = &cached_table(tables, replace, holds, &fresh);
  if (fresh) {
    t->set_key.assign(key.begin() + 3, key.end());
    t->n = n;
    const size_t full = (size_t{1} << n) - 1;
    t->h.assign((full + 1) * n, 0.0);
    t->next.assign((full + 1) * n, -1);
    for (size_t S = 1; S <= full; ++S)
      for (int j = 0; j < n; ++j) {
        if (!(S >> j & 1)) continue;
        const size_t rest = S & ~(size_t{1} << j);
        if (rest == 0) continue;  // h = 0, no next
        double best = std::numeric_limits<double>::infinity();
        int pick = -1;
        for (int k = 0; k < n; ++k) {
          if (!(rest >> k & 1)) continue;
          const double v = D(j + 1, k + 1) + t->h[rest * n + k];
          if (v < best) best = v, pick = k;
        }
        t->h[S * n + j] = best;
        t->next[S * n + j] = static_cast<signed char>(pick);
      }
    for (int j = 0; j < n; ++j) pos[j] = j;
  }
  const int w = t->n;
  std::array<int, LearnerOptions::kMaxPathExact> node{};  // the node of each table place in U
  size_t S = 0;
  for (int j = 0; j < n; ++j) S |= size_t{1} << pos[j], node[pos[j]] = j + 1;
  auto via = [&](int j) { return D(0, j + 1) + t->h[S * w + pos[j]]; };
  int first = 0;
  for (int j = 1; j < n; ++j)
    if (via(j) < via(first)) first = j;
  seq.assign(1, 0);
  for (int at = pos[first]; at >= 0;) {
    seq.push_back(node[at]);
    const int k = t->next[S * w + at];
    S &= ~(size_t{1} << at);
    at = k;
  }
}

// LearnerOptions::path_spots: the spots from which GT k can be served, fixed per world (not
// per UAV position, so that the legs between two GTs do not change as the UAV moves): at z_max
// and at mid-altitude, the point above the GT, 8 points at r / 2 and 16 at r (r the horizontal
// radius of its line-of-sight wake range at that altitude with kApproachMarginDb to spare,
// x 0.95, as approach_point), inside the area, that see the GT on the city map; (x_k, y_k,
// z_max) when none does. A leg's price is the least 3D distance between a spot of one and a
// spot of the other (from the UAV: to a spot of the GT). Kept per thread for the last few
// worlds (keyed by the city's address, K and every GT's position) and priced lazily per pair.
class SpotTable {
 public:
  static SpotTable& of(const env::Env& e, const scenario::Params& p) {
    constexpr int kTables = 4;
    thread_local std::array<SpotTable, kTables> tables;
    thread_local int replace = 0;
    thread_local std::vector<double> key;
    // The city by its address and a fingerprint of its buildings (an address may be reused
    // by the next world), then every GT.
    double fingerprint = 0;
    for (const auto& b : e.city().buildings()) fingerprint += b.x0 + 3 * b.y0 + 5 * b.x1 + 7 * b.y1 + 11 * b.h;
    // Then what the spots' radii and altitudes depend on: the channel's LoS range and the
    // flight band.
    key.assign({static_cast<double>(reinterpret_cast<std::uintptr_t>(&e.city())),
                static_cast<double>(e.city().buildings().size()), fingerprint,
                e.model().los_range_m(), p.uav.z_min_m, p.uav.z_max_m,
                static_cast<double>(e.gt_count())});
    for (int k = 0; k < e.gt_count(); ++k) key.insert(key.end(), {e.city().gt(k).x, e.city().gt(k).y});
    for (auto& t : tables)
      if (t.key_ == key) return t;
    SpotTable& t = tables[replace];
    replace = (replace + 1) % kTables;
    t.build(e, p, key);
    return t;
  }
  // Least 3D distance from q to a spot of GT k.
  double from(const Vec3& q, int k) const {
    double best = std::numeric_limits<double>::infinity();
    for (const Vec3& s : spots_[k]) best = std::min(best, dist(q, s));
    return best;
  }
  // The spots of GT k (at least one).
  const std::vector<Vec3>& spots(int k) const { return spots_[k]; }
  // Unique per build on this thread (>= 1): names the world the table was built for.
  std::uint64_t serial() const { return serial_; }
  double between(int i, int j) {
    double& v = pair_[static_cast<size_t>(i) * k_ + j];
    if (std::isnan(v)) {
      v = std::numeric_limits<double>::infinity();
      for (const Vec3& a : spots_[i])
        for (const Vec3& b : spots_[j]) v = std::min(v, dist(a, b));
      pair_[static_cast<size_t>(j) * k_ + i] = v;
    }
    return v;
  }

 private:
  static double dist(const Vec3& a, const Vec3& b) {
    return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z));
  }
  void build(const env::Env& e, const scenario::Params& p, const std::vector<double>& key) {
    thread_local std::uint64_t builds = 0;
    serial_ = ++builds;
    key_ = key;
    k_ = e.gt_count();
    pair_.assign(static_cast<size_t>(k_) * k_, std::numeric_limits<double>::quiet_NaN());
    spots_.assign(k_, {});
    const double D = p.city.area_m;
    const double zs[2] = {p.uav.z_max_m, 0.5 * (p.uav.z_min_m + p.uav.z_max_m)};
    for (int k = 0; k < k_; ++k) {
      const Vec3 g = e.city().gt(k);
      auto& out = spots_[k];
      auto add = [&](double x, double y, double z) {
        if (x < 0 || x > D || y < 0 || y > D) return;
        const Vec3 c{x, y, z};
        if (e.city().los(c, g)) out.push_back(c);
      };
      for (const double z : zs) {
        const double r = approach_radius(e, g, z);
        if (r < 0) continue;
        add(g.x, g.y, z);
        for (int j = 0; j < 8; ++j)
          add(g.x + 0.5 * r * std::cos(j * std::numbers::pi / 4), g.y + 0.5 * r * std::sin(j * std::numbers::pi / 4), z);
        for (int j = 0; j < 16; ++j)
          add(g.x + r * std::cos(j * std::numbers::pi / 8), g.y + r * std::sin(j * std::numbers::pi / 8), z);
      }
      if (out.empty()) out.push_back({g.x, g.y, p.uav.z_max_m});
    }
  }
  std::vector<double> key_;
  std::uint64_t serial_ = 0;
  int k_ = 0;
  std::vector<std::vector<Vec3>> spots_;
  std::vector<double> pair_;
};

// LearnerOptions::path_cover: the least 3D flight from the UAV through spots that together
// serve every unserved GT. The pool is the spots (SpotTable) of the GTs of a set U, spot p
// serving cov[p] (bits over U: in its approach range, with a micrometre of slack, and in
// sight); h[S][p] is the least flight from spot p
// that serves U \ S, S a set of GTs served, by dynamic programming over S from U down:
// h[U][p] = 0, h[S][p] = min over q with cov[q] not in S of |p q| + h[S | cov[q]][q] (S | cov[q]
// > S as a number, so it is done first). It does not depend on the UAV, so one table serves
// every step until a GT is served. A table is used only for exactly its U: a table of a larger
// set would answer with the spots of GTs already served in its pool, so the tour would depend
// on which missions ran before on the thread; a table is rebuilt at each service instead.
// Kept per thread (a few, replaced round-robin), keyed by the
// spot table's serial (its world) and U.
// Writes the unserved GTs in the order the tour first serves them (lower index first within
// a spot) and, with at, each one's spot; returns their count (at most m), or 0 when some
// unserved GT has no spot that serves it (then the caller's path applies).
int cover_tour(const env::Env& e, SpotTable& spots, int* out, int m, Vec3* at) {
  struct Table {
    std::uint64_t serial = 0;
    std::vector<int> U;  // GT indices, bit i = U[i]
    std::vector<Vec3> pool;
    std::vector<unsigned> cov;
    std::vector<float> h;  // h[S * P + p]
    bool servable = false;
  };
  constexpr int kTables = 4;
  thread_local std::array<Table, kTables> tables;
  thread_local int replace = 0;
  thread_local std::vector<int> unserved;
  thread_local std::vector<float> d;
  unserved.clear();
  for (int k = 0; k < e.gt_count(); ++k)
    if (!e.served(k)) unserved.push_back(k);
  auto holds = [&](const Table& t) { return t.serial == spots.serial() && t.U == unserved; };
  bool fresh = false;
  Table* t = &cached_table(tables, replace, holds, &fresh);
  if (fresh) {
    t->serial = spots.serial();
    t->U = unserved;
    t->pool.clear();
    t->cov.clear();
    const int n = static_cast<int>(t->U.size());
    for (int k : t->U)
      for (const Vec3& s : spots.spots(k)) t->pool.push_back(s);
    unsigned any = 0;
    for (const Vec3& s : t->pool) {
      unsigned c = 0;
      for (int i = 0; i < n; ++i)
        if (in_approach_range(e, e.city().gt(t->U[i]), s, 1e-6)) c |= 1u << i;
      t->cov.push_back(c);
      any |= c;
    }
    const unsigned full = (1u << n) - 1;
    t->servable = any == full;
    const int P = static_cast<int>(t->pool.size());
    if (t->servable) {
      d.resize(static_cast<size_t>(P) * P);
      for (int a = 0; a < P; ++a)
        for (int b = 0; b < P; ++b) {
          const Vec3 &x = t->pool[a], &y = t->pool[b];
          d[static_cast<size_t>(a) * P + b] = static_cast<float>(std::sqrt(
              (x.x - y.x) * (x.x - y.x) + (x.y - y.y) * (x.y - y.y) + (x.z - y.z) * (x.z - y.z)));
        }
      t->h.assign(static_cast<size_t>(full + 1) * P, std::numeric_limits<float>::infinity());
      std::fill_n(t->h.begin() + static_cast<std::ptrdiff_t>(full) * P, P, 0.0f);
      thread_local std::vector<int> next;
      thread_local std::vector<float> tail;
      for (unsigned S = full; S-- > 0;) {
        // The spots that serve a GT not in S, and the rest of the tour from each.
        next.clear();
        tail.clear();
        for (int q = 0; q < P; ++q)
          if (t->cov[q] & ~S) {
            next.push_back(q);
            tail.push_back(t->h[static_cast<size_t>(S | t->cov[q]) * P + q]);
          }
        float* hs = &t->h[static_cast<size_t>(S) * P];
        for (int p = 0; p < P; ++p) {
          // h[S][p] is read only where S holds cov[p] (the tour left p with its GTs served).
          if (t->cov[p] & ~S) continue;
          const float* dp = &d[static_cast<size_t>(p) * P];
          float best = std::numeric_limits<float>::infinity();
          for (size_t j = 0; j < next.size(); ++j) best = std::min(best, dp[next[j]] + tail[j]);
          hs[p] = best;
        }
      }
    }
  }
  if (!t->servable) return 0;
  const int P = static_cast<int>(t->pool.size()), n = static_cast<int>(t->U.size());
  const unsigned full = (1u << n) - 1;
  unsigned S = 0;  // the table's U is the unserved set
  Vec3 from = e.position();
  int count = 0;
  while (S != full && count < m) {
    int pick = -1;
    float best = std::numeric_limits<float>::infinity();
    for (int q = 0; q < P; ++q) {
      if (!(t->cov[q] & ~S)) continue;
      const Vec3& y = t->pool[q];
      const float v = static_cast<float>(std::sqrt((from.x - y.x) * (from.x - y.x) +
                                                   (from.y - y.y) * (from.y - y.y) +
                                                   (from.z - y.z) * (from.z - y.z))) +
                      t->h[static_cast<size_t>(S | t->cov[q]) * P + q];
      if (v < best) best = v, pick = q;
    }
    if (pick < 0) break;  // not reached: every GT of U has a spot that serves it
    const unsigned fresh = t->cov[pick] & ~S;
    for (int i = 0; i < n && count < m; ++i)
      if (fresh >> i & 1u) {
        if (at) at[count] = t->pool[pick];
        out[count++] = t->U[i];
      }
    S |= fresh;
    from = t->pool[pick];
  }
  return count;
}

}  // namespace

std::vector<Vec3> Learner::spots(const env::Env& e, int k) const {
  return SpotTable::of(e, *p_).spots(k);
}

int Learner::path_order(const env::Env& e, int* out, int m, Vec3* spot_of, bool* covered) const {
  if (covered) *covered = false;
  const int left = e.gt_count() - e.served_count();
  if (o_.path_cover > 0 && left > 0 && left <= o_.path_cover && m > 0) {
    const int c = cover_tour(e, SpotTable::of(e, *p_), out, m, spot_of);
    if (c > 0) {
      if (covered) *covered = true;
      return c;
    }
  }
  // Node 0 is the UAV, node i >= 1 the GT idx[i - 1]; d the horizontal distance matrix.
  thread_local std::vector<int> idx, seq;
  thread_local std::vector<double> d;
  thread_local std::vector<char> used;
  // The path is a pure function of the UAV's (x, y) and the unserved GTs' indices and (x, y):
  // `key` holds them for the last path computed on this thread, `order` its GTs in order. A
  // step asks twice for the same state (observe, then the action's frame_angle), so the second
  // call costs this O(K) comparison instead of the O(K^2) passes below.
  thread_local std::vector<double> key, last_key;
  thread_local std::vector<int> order;
  thread_local int last_exact = -1;  // the path_exact of the last path (learners share a thread)
  const Vec3 q = e.position();
  idx.clear();
  SpotTable* spots = o_.path_spots ? &SpotTable::of(e, *p_) : nullptr;
  // Then the leg metric (0 for GT positions, else the spot table's serial, which names its
  // world): tables of the exact path are kept per unserved set and metric.
  key.assign({q.x, q.y, q.z, spots ? static_cast<double>(spots->serial()) : 0.0});
  for (int k = 0; k < e.gt_count(); ++k)
    if (!e.served(k)) {
      idx.push_back(k);
      const Vec3 g = e.city().gt(k);
      key.insert(key.end(), {static_cast<double>(k), g.x, g.y});
    }
  const int n = static_cast<int>(idx.size());
  if (n == 0 || m <= 0) return 0;
  const int count = std::min(m, n);
  if (key == last_key && last_exact == o_.path_exact) {
    std::copy_n(order.begin(), count, out);
    return count;
  }
  auto at = [&](int i) { return i == 0 ? q : e.city().gt(idx[i - 1]); };
  const int w = n + 1;
  d.resize(static_cast<size_t>(w) * w);
  for (int i = 0; i < w; ++i)
    for (int j = i; j < w; ++j) {
      const Vec3 a = at(i), b = at(j);
      d[static_cast<size_t>(i) * w + j] = d[static_cast<size_t>(j) * w + i] =
          !spots      ? std::hypot(a.x - b.x, a.y - b.y)
          : i == j    ? 0.0
          : i == 0    ? spots->from(q, idx[j - 1])
                      : spots->between(idx[i - 1], idx[j - 1]);
    }
  auto D = [&](int i, int j) { return d[static_cast<size_t>(i) * w + j]; };
  if (n > 1 && n <= o_.path_exact) {
    exact_path(n, D, seq, key);
  } else {
    // Nearest neighbour from the UAV.
    seq.assign(1, 0);
    used.assign(w, 0);
    used[0] = 1;
    for (int s = 1; s < w; ++s) {
      int pick = -1;
      for (int j = 1; j < w; ++j)
        if (!used[j] && (pick < 0 || D(seq.back(), j) < D(seq.back(), pick))) pick = j;
      used[pick] = 1;
      seq.push_back(pick);
    }
    // 2-opt on the open path (node 0 fixed first): reversing seq[i..j] replaces the edges
    // (i-1, i) and (j, j+1) (no second edge when j is last) by (i-1, j) and (i, j+1).
    for (int pass = 0; pass < 100; ++pass) {
      bool improved = false;
      for (int i = 1; i < n; ++i)
        for (int j = i + 1; j <= n; ++j) {
          const int a = seq[i - 1], b = seq[i], c = seq[j];
          double delta = D(a, c) - D(a, b);
          if (j < n) delta += D(b, seq[j + 1]) - D(c, seq[j + 1]);
          if (delta < -1e-9) {
            std::reverse(seq.begin() + i, seq.begin() + j + 1);
            improved = true;
          }
        }
      if (!improved) break;
    }
  }
  order.resize(n);
  for (int i = 0; i < n; ++i) order[i] = idx[seq[i + 1] - 1];
  last_key.swap(key);
  last_exact = o_.path_exact;
  std::copy_n(order.begin(), count, out);
  return count;
}

void Learner::write_own(const env::Env& e, float* o, double alpha) const {
  const double D = p_->city.area_m;
  const Vec3 q = e.position();
  const auto& u = p_->uav;
  o[0] = static_cast<float>(q.x / D);
  o[1] = static_cast<float>(q.y / D);
  o[2] = static_cast<float>((q.z - u.z_min_m) / (u.z_max_m - u.z_min_m));
  o[3] = static_cast<float>(static_cast<double>(e.step_index()) / p_->mission.max_steps);
  o[4] = static_cast<float>(static_cast<double>(e.gt_count() - e.served_count()) /
                            std::max(1, e.gt_count()));
  int n = 5;
  if (o_.stall > 0)
    o[n++] = static_cast<float>(
        std::min(1.0, static_cast<double>(e.step_index() - e.last_service_step()) / o_.stall));
  if (o_.rotate) {
    o[n++] = static_cast<float>(std::cos(alpha));
    o[n++] = static_cast<float>(std::sin(alpha));
  }
}

env::Action Learner::action(const float* u) const {
  const double vmax = p_->uav.max_speed_mps;
  if (o_.action == ActionKind::kPolar)
    return {(u[0] + 1.0) / 2.0 * vmax, (u[1] + 1.0) / 2.0 * std::numbers::pi,
            (u[2] + 1.0) * std::numbers::pi};
  const double dx = u[0], dy = u[1], dz = o_.vertical_scale * u[2];
  const double len = std::sqrt(dx * dx + dy * dy + dz * dz);
  if (!(len > 1e-9)) return {0.0, 0.0, 0.0};
  const double f = std::min(1.0, len);  // share of a full step (v_max delta_ft)
  double theta = std::atan2(dy, dx);
  if (theta <= 0) theta += 2 * std::numbers::pi;
  return {f * vmax, std::acos(std::clamp(dz / len, -1.0, 1.0)), theta};
}

env::Action Learner::action(const env::Env& e, const float* u) const {
  env::Action a = action(u);
  if (o_.rotate && a.v != 0) {
    // The heading turned by +alpha, into the world's frame (theta kept in (0, 2 pi]).
    a.theta += frame_angle(e);
    a.theta -= 2 * std::numbers::pi * std::ceil(a.theta / (2 * std::numbers::pi) - 1);
  }
  if (!o_.stay_inside || a.v == 0) return a;
  const Vec3 q = e.position();
  return plan::step_toward(e, q, plan::landing(e, q, a));
}

void Learner::output_of(const env::Action& a, float* u) const {
  const double vmax = p_->uav.max_speed_mps;
  auto clip = [](double x) { return static_cast<float>(std::clamp(x, -1.0, 1.0)); };
  const double theta = a.theta - 2 * std::numbers::pi * std::floor(a.theta / (2 * std::numbers::pi));
  if (o_.action == ActionKind::kPolar) {
    u[0] = clip(2 * a.v / vmax - 1);
    u[1] = clip(2 * a.phi / std::numbers::pi - 1);
    u[2] = clip((theta > 0 ? theta : 2 * std::numbers::pi) / std::numbers::pi - 1);
    return;
  }
  const double f = std::clamp(a.v / vmax, 0.0, 1.0);  // share of a full step
  u[0] = clip(f * std::sin(a.phi) * std::cos(theta));
  u[1] = clip(f * std::sin(a.phi) * std::sin(theta));
  u[2] = clip(f * std::cos(a.phi) / o_.vertical_scale);
}

void Learner::output_of(const env::Env& e, const env::Action& a, float* u) const {
  env::Action b = a;
  b.theta -= frame_angle(e);  // output_of takes theta modulo 2 pi
  output_of(b, u);
}

double Learner::potential(const env::Env& e) const {
  const int left = e.gt_count() - e.served_count();
  if (left == 0) return 0.0;
  const Vec3 q = e.position();
  if (o_.potential == PotentialKind::kTour) {
    // Prim's algorithm from the UAV over the unserved GTs (horizontal distances).
    mst_d_.resize(e.gt_count());
    mst_i_.clear();
    for (int k = 0; k < e.gt_count(); ++k)
      if (!e.served(k)) mst_i_.push_back(k);
    const int n = static_cast<int>(mst_i_.size());
    auto d = [&](double ax, double ay, int k) {
      const Vec3 g = e.city().gt(k);
      return std::hypot(g.x - ax, g.y - ay);
    };
    for (int j = 0; j < n; ++j) mst_d_[j] = d(q.x, q.y, mst_i_[j]);
    double total = 0;
    for (int left_n = n; left_n > 0; --left_n) {
      int best = 0;
      for (int j = 1; j < left_n; ++j)
        if (mst_d_[j] < mst_d_[best]) best = j;
      total += mst_d_[best];
      const Vec3 g = e.city().gt(mst_i_[best]);
      std::swap(mst_i_[best], mst_i_[left_n - 1]);
      std::swap(mst_d_[best], mst_d_[left_n - 1]);
      for (int j = 0; j < left_n - 1; ++j) mst_d_[j] = std::min(mst_d_[j], d(g.x, g.y, mst_i_[j]));
    }
    return -total / (p_->uav.max_speed_mps * p_->uav.flight_time_s);
  }
  double d2 = std::numeric_limits<double>::infinity();
  for (int k = 0; k < e.gt_count(); ++k) {
    if (e.served(k)) continue;
    const Vec3 g = e.city().gt(k);
    d2 = std::min(d2, (g.x - q.x) * (g.x - q.x) + (g.y - q.y) * (g.y - q.y));
  }
  return -(left + std::sqrt(d2) / (std::sqrt(2.0) * p_->city.area_m));
}

}  // namespace tdctm::ddpg
