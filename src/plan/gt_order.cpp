#include "tdctm/plan/gt_order.hpp"

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <utility>

#include "tdctm/plan/subset_dp.hpp"
#include "tdctm/plan/tour.hpp"

namespace tdctm::plan {

double approach_radius(const env::Env& e, const Vec3& g, double z) {
  const double range = e.model().los_range_m() * std::pow(10.0, -kApproachMarginDb / 20.0);
  const double h2 = (z - g.z) * (z - g.z);
  return h2 < range * range ? 0.95 * std::sqrt(range * range - h2) : -1.0;
}

bool in_approach_range(const env::Env& e, const Vec3& g, const Vec3& q, double slack) {
  const double r = approach_radius(e, g, q.z);
  return r >= 0 && std::hypot(q.x - g.x, q.y - g.y) <= r + slack && e.city().los(q, g);
}

Vec3 cover_approach(const env::Env& e, const Vec3& g, const Vec3& q, const Vec3& spot) {
  return in_approach_range(e, g, q) ? q : spot;
}

Vec3 approach_point(const env::Env& e, int k, const Vec3* next) {
  const Vec3 q = e.position(), g = e.city().gt(k);
  const auto& u = e.params().uav;
  const double D = e.params().city.area_m;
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
    const double z = zs[a], r = approach_radius(e, g, z);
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

// A few kept tables: the one `holds` accepts, else the next one round-robin (*fresh = true:
// the caller fills it). Several environments may share a workspace (a training's envs, which
// step in turn); a few tables avoid rebuilding one each step when they alternate.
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

// The spots of every GT of one world (GtOrders::spots). `key` names the world by its data:
// the buildings (their count and a weighted sum of their coordinates), what the spots' radii
// and altitudes depend on (the channel's line-of-sight range, the flight band) and every GT's
// position.
struct SpotTable {
  std::vector<double> key;
  std::uint64_t serial = 0;  // unique per build in its workspace (>= 1): names the world
  int k = 0;
  std::vector<std::vector<Vec3>> spots;

  static void key_of(const env::Env& e, std::vector<double>& key) {
    double fingerprint = 0;
    for (const auto& b : e.city().buildings()) fingerprint += b.x0 + 3 * b.y0 + 5 * b.x1 + 7 * b.y1 + 11 * b.h;
    const auto& p = e.params();
    key.assign({static_cast<double>(e.city().buildings().size()), fingerprint,
                e.model().los_range_m(), p.uav.z_min_m, p.uav.z_max_m,
                static_cast<double>(e.gt_count())});
    for (int g = 0; g < e.gt_count(); ++g) key.insert(key.end(), {e.city().gt(g).x, e.city().gt(g).y});
  }
  void build(const env::Env& e, std::uint64_t id) {
    serial = id;
    k = e.gt_count();
    spots.assign(k, {});
    const auto& p = e.params();
    const double D = p.city.area_m;
    const double zs[2] = {p.uav.z_max_m, 0.5 * (p.uav.z_min_m + p.uav.z_max_m)};
    for (int i = 0; i < k; ++i) {
      const Vec3 g = e.city().gt(i);
      auto& out = spots[i];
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
};

// A SubsetPaths table over a set of GTs: set_key holds each GT's (index, x, y), ascending by
// index.
struct PathTable {
  std::vector<double> set_key;
  SubsetPaths paths;
  int n = 0;
};

// The spot tour's table over the unserved set U (see GtOrders::Impl::cover_tour).
struct CoverTable {
  std::uint64_t serial = 0;
  std::vector<int> U;  // GT indices, bit i = U[i]
  std::vector<Vec3> pool;
  SubsetTour tour;  // over the pool, serving U; empty when some GT of U has no spot
};

}  // namespace

struct GtOrders::Impl {
  std::array<SpotTable, 4> spot_tables;
  int spot_replace = 0;
  std::uint64_t spot_builds = 0;
  std::vector<double> spot_key;

  std::array<PathTable, 8> path_tables;
  int path_replace = 0;

  std::array<CoverTable, 4> cover_tables;
  int cover_replace = 0;
  std::vector<int> unserved;
  std::vector<std::uint32_t> cov;
  std::vector<float> d;

  // The path's inputs and its last answer: the UAV's position, the metric, the unserved GTs'
  // indices and (x, y). A step asks twice for the same state (the observation, then the
  // action's frame), so the second call costs an O(K) comparison.
  std::vector<double> key, last_key;
  std::vector<int> last_order;
  int last_exact = -1;
  std::vector<int> idx, points;
  CostMatrix cost;
  LocalSearchWorkspace ls;
  std::array<double, GtOrderOptions::kMaxExact> from_start{};

  SpotTable& spot_table(const env::Env& e) {
    SpotTable::key_of(e, spot_key);
    for (auto& t : spot_tables)
      if (t.key == spot_key) return t;
    SpotTable& t = spot_tables[spot_replace];
    spot_replace = (spot_replace + 1) % static_cast<int>(spot_tables.size());
    t.key = spot_key;
    t.build(e, ++spot_builds);
    return t;
  }

  // The shortest open path from the UAV (node 0) over nodes 1..n of `cost`, the GTs of `key`
  // (after the UAV's position, (index, x, y) per GT): into points (node - 1, in order). A table
  // built for a set holds every subset of it, so one is built only when no kept table's set
  // holds every unserved GT: once per mission from the step at which `exact` GTs are left.
  // Ties: the lower GT index (a table's places are ascending GT indices, as the nodes are).
  void exact_path(int n) {
    std::array<int, GtOrderOptions::kMaxExact> pos{};  // the table place of node j + 1's GT
    auto holds = [&](const PathTable& c) {
      if (c.set_key.empty()) return false;
      int at = 0;  // the table's GT being compared
      for (int j = 0; j < n; ++j) {
        const double* mine = &key[3 + 3 * static_cast<size_t>(j)];
        while (at < c.n && c.set_key[3 * static_cast<size_t>(at)] < mine[0]) ++at;
        if (at == c.n || !std::equal(mine, mine + 3, &c.set_key[3 * static_cast<size_t>(at)]))
          return false;
        pos[j] = at++;
      }
      return true;
    };
    bool fresh = false;
    PathTable* t = &cached_table(path_tables, path_replace, holds, &fresh);
    if (fresh) {
      t->set_key.assign(key.begin() + 3, key.end());
      t->n = n;
      t->paths.build(cost);
      for (int j = 0; j < n; ++j) pos[j] = j;
    }
    std::array<int, GtOrderOptions::kMaxExact> node{};  // the node of each table place in U
    std::uint64_t S = 0;
    for (int j = 0; j < n; ++j) {
      S |= std::uint64_t{1} << pos[j];
      node[pos[j]] = j + 1;
      from_start[pos[j]] = cost(0, j + 1);
    }
    t->paths.path(S, from_start.data(), points);
    for (int& p : points) p = node[p] - 1;
  }

  // The least 3D flight from the UAV through spots that together serve every unserved GT.
  // The pool is the spots of the GTs of the unserved set U, spot p serving the GTs of U in its
  // approach range (with a micrometre of slack) and in sight; the SubsetTour over it (no
  // visiting cost, nothing at the end) does not depend on the UAV, so one table serves every
  // step until a GT is served. A table is used only for exactly its U: one of a larger set
  // would answer with the spots of GTs already served in its pool, so the tour would depend on
  // what was asked before. Writes the unserved GTs in the order the tour first serves them
  // (lower index first within a spot) and, with at, each one's spot; returns their count (at
  // most m), or 0 when some unserved GT has no spot that serves it.
  int cover_tour(const env::Env& e, SpotTable& spots, int* out, int m, Vec3* at) {
    unserved.clear();
    for (int k = 0; k < e.gt_count(); ++k)
      if (!e.served(k)) unserved.push_back(k);
    auto holds = [&](const CoverTable& t) { return t.serial == spots.serial && t.U == unserved; };
    bool fresh = false;
    CoverTable* t = &cached_table(cover_tables, cover_replace, holds, &fresh);
    if (fresh) fill_cover(e, spots, *t);
    if (t->tour.empty()) return 0;
    const int n = static_cast<int>(t->U.size());
    const std::uint32_t full = t->tour.full();
    std::uint32_t S = 0;  // the table's U is the unserved set
    Vec3 from = e.position();
    auto flight = [&](int q) {
      const Vec3& y = t->pool[q];
      return static_cast<float>(std::sqrt((from.x - y.x) * (from.x - y.x) +
                                          (from.y - y.y) * (from.y - y.y) +
                                          (from.z - y.z) * (from.z - y.z)));
    };
    int count = 0;
    while (S != full && count < m) {
      const int pick = t->tour.next(S, flight, kNoVisit);
      if (pick < 0) break;  // not reached: every GT of U has a spot that serves it
      const std::uint32_t fresh_gts = t->tour.cover(pick) & ~S;
      for (int i = 0; i < n && count < m; ++i)
        if (fresh_gts >> i & 1u) {
          if (at) at[count] = t->pool[pick];
          out[count++] = t->U[i];
        }
      S |= fresh_gts;
      from = t->pool[pick];
    }
    return count;
  }

  static float kNoVisit(int, std::uint32_t) { return 0.0f; }

  void fill_cover(const env::Env& e, const SpotTable& spots, CoverTable& t) {
    t.serial = spots.serial;
    t.U = unserved;
    t.pool.clear();
    cov.clear();
    const int n = static_cast<int>(t.U.size());
    for (int k : t.U)
      for (const Vec3& s : spots.spots[k]) t.pool.push_back(s);
    for (const Vec3& s : t.pool) {
      std::uint32_t c = 0;
      for (int i = 0; i < n; ++i)
        if (in_approach_range(e, e.city().gt(t.U[i]), s, 1e-6)) c |= 1u << i;
      cov.push_back(c);
    }
    const int P = static_cast<int>(t.pool.size());
    d.resize(static_cast<size_t>(P) * P);
    for (int a = 0; a < P; ++a)
      for (int b = 0; b < P; ++b) {
        const Vec3 &x = t.pool[a], &y = t.pool[b];
        d[static_cast<size_t>(a) * P + b] = static_cast<float>(std::sqrt(
            (x.x - y.x) * (x.x - y.x) + (x.y - y.y) * (x.y - y.y) + (x.z - y.z) * (x.z - y.z)));
      }
    t.tour.fill(n, cov, d, kNoVisit, [](int) { return 0.0f; });
  }

  int path(const env::Env& e, const GtOrderOptions& o, int* out, int m) {
    const Vec3 q = e.position();
    idx.clear();
    // The UAV's position, then the unserved GTs.
    key.assign({q.x, q.y, q.z});
    for (int k = 0; k < e.gt_count(); ++k)
      if (!e.served(k)) {
        idx.push_back(k);
        const Vec3 g = e.city().gt(k);
        key.insert(key.end(), {static_cast<double>(k), g.x, g.y});
      }
    const int n = static_cast<int>(idx.size());
    if (n == 0 || m <= 0) return 0;
    const int count = std::min(m, n);
    if (key == last_key && last_exact == o.exact) {
      std::copy_n(last_order.begin(), count, out);
      return count;
    }
    // Node 0 is the UAV, node i >= 1 the GT idx[i - 1].
    auto at = [&](int i) { return i == 0 ? q : e.city().gt(idx[i - 1]); };
    cost.reset(n);
    for (int i = 0; i <= n; ++i)
      for (int j = i + 1; j <= n; ++j) {
        const Vec3 a = at(i), b = at(j);
        cost.set(i, j, std::hypot(a.x - b.x, a.y - b.y));
      }
    if (n > 1 && n <= o.exact) {
      exact_path(n);
    } else {
      points = nearest_neighbour_order(cost);
      LocalSearchOptions ls_options;
      ls_options.or_opt = false;
      ls_options.improvement = Improvement::kFirst;
      ls_options.max_moves = INT_MAX;
      ls_options.min_gain = 1e-9;
      ls_options.max_sweeps = 100;
      local_search(cost, points, ls_options, ls);
    }
    last_order.resize(n);
    for (int i = 0; i < n; ++i) last_order[i] = idx[points[i]];
    last_key.swap(key);
    last_exact = o.exact;
    std::copy_n(last_order.begin(), count, out);
    return count;
  }
};

GtOrders::GtOrders() : impl_(std::make_unique<Impl>()) {}
GtOrders::~GtOrders() = default;
GtOrders::GtOrders(const GtOrders&) : impl_(std::make_unique<Impl>()) {}
GtOrders& GtOrders::operator=(const GtOrders&) {
  impl_ = std::make_unique<Impl>();
  return *this;
}
GtOrders::GtOrders(GtOrders&&) noexcept = default;
GtOrders& GtOrders::operator=(GtOrders&&) noexcept = default;

const std::vector<Vec3>& GtOrders::spots(const env::Env& e, int k) { return impl_->spot_table(e).spots[k]; }

int GtOrders::order(const env::Env& e, const GtOrderOptions& o, int* out, int m, Vec3* spot_of,
                    bool* covered) {
  if (covered) *covered = false;
  const int left = e.gt_count() - e.served_count();
  if (o.cover > 0 && left > 0 && left <= o.cover && m > 0) {
    const int c = impl_->cover_tour(e, impl_->spot_table(e), out, m, spot_of);
    if (c > 0) {
      if (covered) *covered = true;
      return c;
    }
  }
  return impl_->path(e, o, out, m);
}

}  // namespace tdctm::plan
