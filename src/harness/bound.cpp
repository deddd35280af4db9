#include "tdctm/harness/bound.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <numeric>
#include <stdexcept>

namespace tdctm::harness {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

// Prim's minimum spanning tree over nodes [first, n) of the dense weights w; returns its weight
// and adds each node's tree degree to deg.
double mst(const std::vector<std::vector<double>>& w, int first, std::vector<int>& deg) {
  const int n = static_cast<int>(w.size());
  if (n - first <= 1) return 0;
  std::vector<double> key(n, kInf);
  std::vector<int> parent(n, -1);
  std::vector<char> in(n, 0);
  key[first] = 0;
  double total = 0;
  for (int it = first; it < n; ++it) {
    int u = -1;
    for (int v = first; v < n; ++v)
      if (!in[v] && (u < 0 || key[v] < key[u])) u = v;
    in[u] = 1;
    total += key[u];
    if (parent[u] >= 0) ++deg[u], ++deg[parent[u]];
    for (int v = first; v < n; ++v)
      if (!in[v] && w[u][v] < key[v]) key[v] = w[u][v], parent[v] = u;
  }
  return total;
}
}  // namespace

double exact_path(const std::vector<std::vector<double>>& g) {
  const int n = static_cast<int>(g.size()) - 1;  // GTs
  if (n > kExactGts) throw std::invalid_argument("exact_path: too many nodes");
  if (n <= 0) return 0;
  const size_t full = size_t{1} << n;
  std::vector<double> dp(full * n, kInf);
  for (int j = 0; j < n; ++j) dp[(size_t{1} << j) * n + j] = g[0][j + 1];
  for (size_t mask = 1; mask < full; ++mask)
    for (int last = 0; last < n; ++last) {
      const double d = dp[mask * n + last];
      if (!(mask >> last & 1) || d == kInf) continue;
      for (int j = 0; j < n; ++j) {
        if (mask >> j & 1) continue;
        const size_t m2 = mask | size_t{1} << j;
        dp[m2 * n + j] = std::min(dp[m2 * n + j], d + g[last + 1][j + 1]);
      }
    }
  double best = kInf;
  for (int j = 0; j < n; ++j) best = std::min(best, dp[(full - 1) * n + j]);
  return best;
}

// A Hamiltonian path T from node 0 is node 0's one edge plus a spanning tree (a path) of the
// GTs, in which every GT has degree 2 but one endpoint e with degree 1. With multipliers pi on
// the GTs, w(T) = w'(T) - 2 sum pi + pi_e for w'(i, j) = w(i, j) + pi_i + pi_j (node 0: pi = 0),
// so w(T) >= MST_GTs(w') + min_j w'(0, j) - 2 sum pi + min_e pi_e for every pi: the bound,
// raised by subgradient steps on the degrees.
double one_tree_bound(const std::vector<std::vector<double>>& g, int iterations) {
  const int n = static_cast<int>(g.size());
  if (n <= 1) return 0;
  if (n == 2) return g[0][1];
  std::vector<double> pi(n, 0.0);
  std::vector<std::vector<double>> w = g;
  double best = 0, scale = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) scale = std::max(scale, g[i][j]);
  if (scale == 0) return 0;
  double step = 0.1 * scale;
  std::vector<int> deg(n);
  for (int it = 0; it < iterations; ++it) {
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) w[i][j] = g[i][j] + (i ? pi[i] : 0.0) + (j ? pi[j] : 0.0);
    std::fill(deg.begin(), deg.end(), 0);
    double lb = mst(w, 1, deg);
    int j0 = 1;
    for (int j = 2; j < n; ++j)
      if (w[0][j] < w[0][j0]) j0 = j;
    lb += w[0][j0];
    ++deg[j0];
    int e = 1;
    for (int j = 2; j < n; ++j)
      if (pi[j] < pi[e]) e = j;
    double sum = 0;
    for (int j = 1; j < n; ++j) sum += pi[j];
    lb += -2 * sum + pi[e];
    best = std::max(best, lb);
    // Subgradient of the bound in pi: deg_j - 2, +1 at the endpoint.
    double norm = 0;
    std::vector<double> sg(n, 0.0);
    for (int j = 1; j < n; ++j) {
      sg[j] = deg[j] - 2 + (j == e ? 1 : 0);
      norm += sg[j] * sg[j];
    }
    if (norm == 0) break;  // the 1-tree is a Hamiltonian path: the bound is exact
    for (int j = 1; j < n; ++j) pi[j] += step * sg[j] / std::sqrt(norm);
    step *= 0.97;
  }
  return best;
}

double path_lower_bound(const std::vector<std::vector<double>>& g) {
  const int n = static_cast<int>(g.size()) - 1;
  if (n <= kExactGts) return exact_path(g);
  double best = one_tree_bound(g);
  // Also exact on a subset: a path through all the disks passes through any subset of them,
  // so the subset's shortest path is a bound too. The subset: farthest-first from the start.
  std::vector<int> pick;
  std::vector<double> far(n, kInf);
  for (int j = 0; j < n; ++j) far[j] = g[0][j + 1];
  std::vector<char> used(n, 0);
  while (static_cast<int>(pick.size()) < kExactGts) {
    int b = -1;
    for (int j = 0; j < n; ++j)
      if (!used[j] && (b < 0 || far[j] > far[b])) b = j;
    used[b] = 1;
    pick.push_back(b);
    for (int j = 0; j < n; ++j) far[j] = std::min(far[j], g[b + 1][j + 1]);
  }
  std::vector<std::vector<double>> sub(pick.size() + 1, std::vector<double>(pick.size() + 1, 0));
  for (size_t a = 0; a <= pick.size(); ++a)
    for (size_t b = 0; b <= pick.size(); ++b)
      sub[a][b] = g[a ? pick[a - 1] + 1 : 0][b ? pick[b - 1] + 1 : 0];
  return std::max(best, exact_path(sub));
}

// ---- Section 5: shadows and the region path ----

struct WakeShadows::Cache {
  std::mutex mu;
  std::vector<std::shared_ptr<const Window>> win;  // per GT, the largest computed so far
};

WakeShadows::WakeShadows(const env::World& world)
    : w_(&world),
      cols_(std::max(1, static_cast<int>(std::ceil(world.params.city.area_m / kColumnM - 1e-9)))),
      cache_(std::make_unique<Cache>()) {
  cache_->win.resize(world.city.gt_count());
}
WakeShadows::~WakeShadows() = default;

namespace {
// Whether every point of the box [lo, hi] is NLoS from g: one building shadows its 8 corners
// (the shadow of a box is convex, bound.hpp section 5).
bool box_shadowed(const city::City& c, const Vec3& g, const Vec3& lo, const Vec3& hi,
                  std::vector<int>& tmp) {
  c.blockers(g, lo, tmp);
  for (int b : tmp) {
    const auto& box = c.buildings()[b];
    bool all = true;
    for (int m = 1; m < 8 && all; ++m) {
      const Vec3 q{m & 1 ? hi.x : lo.x, m & 2 ? hi.y : lo.y, m & 4 ? hi.z : lo.z};
      all = city::segment_hits_box(g, q, box);
    }
    if (all) return true;
  }
  return false;
}

// Horizontal distance from (x, y) to the rectangle [x0, x1] x [y0, y1].
double rect_dist(double x, double y, double x0, double y0, double x1, double y1) {
  return std::hypot(std::max({0.0, x0 - x, x - x1}), std::max({0.0, y0 - y, y - y1}));
}
}  // namespace

std::shared_ptr<const WakeShadows::Window> WakeShadows::window(int k, double radius_m) const {
  {
    std::lock_guard<std::mutex> lock(cache_->mu);
    const auto& w = cache_->win[k];
    if (w && w->radius_m >= radius_m) return w;
  }
  const auto& p = w_->params;
  const Vec3 g = w_->city.gt(k);
  auto win = std::make_shared<Window>();
  win->radius_m = radius_m;
  const int i0 = std::max(0, static_cast<int>(std::floor((g.x - radius_m) / kColumnM)));
  const int j0 = std::max(0, static_cast<int>(std::floor((g.y - radius_m) / kColumnM)));
  const int i1 = std::min(cols_ - 1, static_cast<int>(std::floor((g.x + radius_m) / kColumnM)));
  const int j1 = std::min(cols_ - 1, static_cast<int>(std::floor((g.y + radius_m) / kColumnM)));
  win->i0 = i0, win->j0 = j0, win->n = std::max(i1 - i0, j1 - j0) + 1;
  win->open.assign(static_cast<size_t>(win->n) * win->n, 0);
  const double z0 = p.uav.z_min_m, z1 = p.uav.z_max_m;
  const int slabs = std::max(1, static_cast<int>(std::ceil((z1 - z0) / kColumnM - 1e-9)));
  std::vector<int> tmp;
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      const double x0 = i * kColumnM, y0 = j * kColumnM;
      if (rect_dist(g.x, g.y, x0, y0, x0 + kColumnM, y0 + kColumnM) > radius_m) continue;
      bool open = false;
      for (int s = slabs - 1; s >= 0 && !open; --s) {  // the highest slab sees most
        const double za = z0 + s * (z1 - z0) / slabs, zb = z0 + (s + 1) * (z1 - z0) / slabs;
        open = !box_shadowed(w_->city, g, {x0, y0, za}, {x0 + kColumnM, y0 + kColumnM, zb}, tmp);
      }
      win->open[static_cast<size_t>(j - j0) * win->n + (i - i0)] = open;
    }
  std::lock_guard<std::mutex> lock(cache_->mu);
  auto& w = cache_->win[k];
  if (!w || w->radius_m < radius_m) w = win;
  return w;
}

namespace {
struct Rect {
  double x0, y0, x1, y1;
};
double rect_rect(const Rect& a, const Rect& b) {
  return std::hypot(std::max({0.0, a.x0 - b.x1, b.x0 - a.x1}),
                    std::max({0.0, a.y0 - b.y1, b.y0 - a.y1}));
}

// Section 5: the shortest path from `start` visiting one block of each of `gts` (exact DP).
// +inf if some GT has no open column.
double region_path(const env::World& world, const WakeShadows& sh, const Vec3& start,
                   const std::vector<int>& gts, const std::vector<double>& radius,
                   const std::vector<char>& shadow_ok) {
  const int n = static_cast<int>(gts.size());
  std::vector<Rect> blocks;
  std::vector<int> owner;
  for (int g = 0; g < n; ++g) {
    const int k = gts[g];
    const Vec3 w = world.city.gt(k);
    const auto win = sh.window(k, radius[k]);
    // Blocks on the global column grid (the same whatever window the map holds).
    const int bi0 = win->i0 / kBlockColumns, bj0 = win->j0 / kBlockColumns;
    const int nb = std::max((win->i0 + win->n - 1) / kBlockColumns - bi0,
                            (win->j0 + win->n - 1) / kBlockColumns - bj0) + 1;
    std::vector<Rect> box(static_cast<size_t>(nb) * nb, Rect{kInf, kInf, -kInf, -kInf});
    for (int dj = 0; dj < win->n; ++dj)
      for (int di = 0; di < win->n; ++di) {
        const double x0 = (win->i0 + di) * kColumnM, y0 = (win->j0 + dj) * kColumnM;
        if (x0 >= sh.columns() * kColumnM || y0 >= sh.columns() * kColumnM) continue;
        if (rect_dist(w.x, w.y, x0, y0, x0 + kColumnM, y0 + kColumnM) > radius[k]) continue;
        if (shadow_ok[k] && !win->open[static_cast<size_t>(dj) * win->n + di]) continue;
        auto& b = box[static_cast<size_t>((win->j0 + dj) / kBlockColumns - bj0) * nb +
                      (win->i0 + di) / kBlockColumns - bi0];
        b.x0 = std::min(b.x0, x0), b.y0 = std::min(b.y0, y0);
        b.x1 = std::max(b.x1, x0 + kColumnM), b.y1 = std::max(b.y1, y0 + kColumnM);
      }
    bool any = false;
    for (const auto& b : box)
      if (b.x0 <= b.x1) blocks.push_back(b), owner.push_back(g), any = true;
    if (!any) return kInf;
  }
  // Blocks are grouped by GT (owner ascending), so each GT's are one range [first, first + count).
  // Single precision for speed (the inner loop vectorises); the result is lowered by a relative
  // 1e-5, far more than float's rounding over 11 terms, to stay a lower bound.
  const int m = static_cast<int>(blocks.size());
  std::vector<int> first(n + 1, m);
  for (int a = m - 1; a >= 0; --a) first[owner[a]] = a;
  for (int g = n - 1; g >= 0; --g) first[g] = std::min(first[g], first[g + 1]);
  std::vector<float> c(static_cast<size_t>(m) * m);
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b)
      c[static_cast<size_t>(a) * m + b] = static_cast<float>(rect_rect(blocks[a], blocks[b]));
  const size_t full = size_t{1} << n;
  constexpr float kInfF = std::numeric_limits<float>::infinity();
  std::vector<float> dp(full * m, kInfF);
  for (int a = 0; a < m; ++a)
    dp[(size_t{1} << owner[a]) * m + a] = static_cast<float>(
        rect_dist(start.x, start.y, blocks[a].x0, blocks[a].y0, blocks[a].x1, blocks[a].y1));
  for (size_t mask = 1; mask < full; ++mask) {
    const float* row = &dp[mask * m];
    for (int g = 0; g < n; ++g) {
      if (!(mask >> g & 1)) continue;
      for (int a = first[g]; a < first[g + 1]; ++a) {
        const float d = row[a];
        if (d == kInfF) continue;
        const float* ca = &c[static_cast<size_t>(a) * m];
        for (int j = 0; j < n; ++j) {
          if (mask >> j & 1) continue;
          float* t = &dp[(mask | size_t{1} << j) * m];
          for (int b = first[j]; b < first[j + 1]; ++b) t[b] = std::min(t[b], d + ca[b]);
        }
      }
    }
  }
  const float best = *std::min_element(dp.begin() + (full - 1) * m, dp.end());
  return best == kInfF ? kInf : static_cast<double>(best) * (1 - 1e-5);
}
}  // namespace

MissionBound mission_lower_bound(const env::World& world, const env::Realization& r,
                                 const WakeShadows* shadows) {
  const auto& p = world.params;
  const auto& m = world.model;
  const int K = world.city.gt_count();
  const int n_max = p.mission.max_steps;
  const double z_min = p.uav.z_min_m;
  const double step_m = p.uav.max_speed_mps * p.uav.flight_time_s;
  // P/sigma^2 c with c the larger gain at 1 m (LoS or NLoS).
  const double snr_c = m.snr_scale() * std::max(m.gain(1.0, true), m.gain(1.0, false));
  const double snr_nlos = m.snr_scale() * m.gain(1.0, false);
  const bool rician = m.fading() == scenario::Fading::kRician;
  const double G = std::pow(10.0, p.channel.rician_factor_db / 10);
  const double c_los = std::sqrt(G / (G + 1)), c_sc = std::sqrt(1 / (G + 1));
  const int n_t = m.antennas();

  MissionBound b;
  b.radius_m.assign(K, std::nan(""));
  std::vector<double> tau(K);
  std::vector<char> shadow_ok(K, 0);  // section 5: NLoS cannot wake GT k
  bool possible = true;
  int earliest = 1;
  for (int k = 0; k < K; ++k) {
    const Vec3 w = world.city.gt(k);
    const double d0 = std::hypot(r.start.x - w.x, r.start.y - w.y);
    double u_max = 0, v_max = 0;
    int first = -1;
    for (int n = 1; n <= n_max; ++n) {
      double u = 1, v = n_t;
      if (rician) {
        u = std::norm(m.fading_element(r.fading_seed, n, k, 0, 0.0));
        double s2 = 0;
        for (int a = 0; a < n_t; ++a) s2 += std::norm(channel::ChannelModel::scatter(r.fading_seed, n, k, a));
        v = std::pow(c_los * std::sqrt(static_cast<double>(n_t)) + c_sc * std::sqrt(s2), 2);
      }
      u_max = std::max(u_max, u), v_max = std::max(v_max, v);
      const double r2 = snr_c * u / m.threshold() - z_min * z_min;
      if (first < 0 && r2 >= 0 && d0 - std::sqrt(r2) <= n * step_m) first = n;
      if (!rician) {
        // Every step has the same draw: the first step that can reach the disk.
        if (first < 0 && r2 >= 0) first = std::max(1, static_cast<int>(std::ceil((d0 - std::sqrt(r2)) / step_m - 1e-12)));
        break;
      }
    }
    const double r2 = snr_c * u_max / m.threshold() - z_min * z_min;
    if (r2 < 0 || first < 0 || first > n_max) {
      possible = false;
      continue;
    }
    b.radius_m[k] = std::sqrt(r2);
    shadow_ok[k] = snr_nlos * u_max / m.threshold() < z_min * z_min;
    earliest = std::max(earliest, first);
    tau[k] = world.file_bits[k] /
             (p.channel.bandwidth_hz * std::log2(1 + snr_c * v_max / (z_min * z_min)));
  }
  b.earliest_step = earliest;
  if (!possible) {
    b.time_s = kInf;
    return b;
  }
  // Gap graph: node 0 the start, node k + 1 GT k.
  std::vector<std::vector<double>> g(K + 1, std::vector<double>(K + 1, 0.0));
  for (int i = 0; i < K; ++i) {
    const Vec3 a = world.city.gt(i);
    g[0][i + 1] = g[i + 1][0] =
        std::max(0.0, std::hypot(r.start.x - a.x, r.start.y - a.y) - b.radius_m[i]);
    for (int j = i + 1; j < K; ++j) {
      const Vec3 c = world.city.gt(j);
      g[i + 1][j + 1] = g[j + 1][i + 1] =
          std::max(0.0, std::hypot(a.x - c.x, a.y - c.y) - b.radius_m[i] - b.radius_m[j]);
    }
  }
  b.gap_path_m = path_lower_bound(g);
  // Section 5 on kRegionGts GTs (all if fewer), farthest-first from the start.
  {
    std::vector<int> pick;
    std::vector<double> far(K);
    std::vector<char> used(K, 0);
    for (int k = 0; k < K; ++k) {
      const Vec3 a = world.city.gt(k);
      far[k] = std::hypot(r.start.x - a.x, r.start.y - a.y);
    }
    while (static_cast<int>(pick.size()) < std::min(K, kRegionGts)) {
      int best = -1;
      for (int k = 0; k < K; ++k)
        if (!used[k] && (best < 0 || far[k] > far[best])) best = k;
      used[best] = 1;
      pick.push_back(best);
      const Vec3 a = world.city.gt(best);
      for (int k = 0; k < K; ++k) {
        const Vec3 c = world.city.gt(k);
        far[k] = std::min(far[k], std::hypot(a.x - c.x, a.y - c.y));
      }
    }
    std::unique_ptr<WakeShadows> own;
    if (!shadows) own = std::make_unique<WakeShadows>(world), shadows = own.get();
    b.region_gts = static_cast<int>(pick.size());
    b.region_path_m = region_path(world, *shadows, r.start, pick, b.radius_m, shadow_ok);
    if (std::isinf(b.region_path_m)) {
      b.time_s = kInf;
      return b;
    }
  }
  b.path_m = std::max(b.gap_path_m, b.region_path_m);
  // (The 1e-9 keeps a path of exactly n steps at n, against rounding.)
  b.steps = std::max({1, earliest, static_cast<int>(std::ceil(b.path_m / step_m - 1e-9))});
  std::sort(tau.begin(), tau.end());
  const int groups = (K + n_t - 1) / n_t;
  for (int i = 0; i < groups && i < K; ++i) b.hover_s += tau[i];
  b.time_s = b.steps * p.uav.flight_time_s + b.hover_s;
  return b;
}

}  // namespace tdctm::harness
