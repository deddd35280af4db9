#include "tdctm/harness/bound.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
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

MissionBound mission_lower_bound(const env::World& world, const env::Realization& r) {
  const auto& p = world.params;
  const auto& m = world.model;
  const int K = world.city.gt_count();
  const int n_max = p.mission.max_steps;
  const double z_min = p.uav.z_min_m;
  const double step_m = p.uav.max_speed_mps * p.uav.flight_time_s;
  // P/sigma^2 c with c the larger gain at 1 m (LoS or NLoS).
  const double snr_c = m.snr_scale() * std::max(m.gain(1.0, true), m.gain(1.0, false));
  const bool rician = m.fading() == scenario::Fading::kRician;
  const double G = std::pow(10.0, p.channel.rician_factor_db / 10);
  const double c_los = std::sqrt(G / (G + 1)), c_sc = std::sqrt(1 / (G + 1));
  const int n_t = m.antennas();

  MissionBound b;
  b.radius_m.assign(K, std::nan(""));
  std::vector<double> tau(K);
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
  b.path_m = path_lower_bound(g);
  // (The 1e-9 keeps a path of exactly n steps at n, against rounding.)
  b.steps = std::max({1, earliest, static_cast<int>(std::ceil(b.path_m / step_m - 1e-9))});
  std::sort(tau.begin(), tau.end());
  const int groups = (K + n_t - 1) / n_t;
  for (int i = 0; i < groups && i < K; ++i) b.hover_s += tau[i];
  b.time_s = b.steps * p.uav.flight_time_s + b.hover_s;
  return b;
}

}  // namespace tdctm::harness
