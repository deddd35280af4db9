#include "tdctm/plan/coverage.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace tdctm::plan {

namespace {
std::string bad(const char* name, double v, const char* range) {
  std::ostringstream os;
  os << "coverage option " << name << " = " << v << " is out of range: must be " << range;
  return os.str();
}
}  // namespace

std::string CoverageOptions::validate() const {
  if (!(margin_db >= -20 && margin_db <= 40)) return bad("margin_db", margin_db, "in [-20, 40]");
  if (!(cell_m >= 0.1 && cell_m <= 1000)) return bad("cell_m", cell_m, "in [0.1, 1000]");
  if (!(layer_m >= 0.1 && layer_m <= 1000)) return bad("layer_m", layer_m, "in [0.1, 1000]");
  if (!(clearance_m >= 0 && clearance_m <= 100))
    return bad("clearance_m", clearance_m, "in [0, 100]");
  if (threads < 0 || threads > 1024) return bad("threads", threads, "in [0, 1024]");
  if (!(gt_slack_m >= 0 && gt_slack_m <= 1000)) return bad("gt_slack_m", gt_slack_m, "in [0, 1000]");
  return "";
}

namespace {
Obstacles make_clearance(const env::World& w, const CoverageOptions& o) {
  if (const auto e = o.validate(); !e.empty()) throw std::invalid_argument(e);
  return Obstacles(w.city, w.params.uav.z_min_m, o.clearance_m);
}
}  // namespace

Coverage::Coverage(const env::World& world, const CoverageOptions& options)
    : w_(&world), o_(options), clear_(make_clearance(world, options)) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto& m = world.los_model;
  th_ = m.threshold() * std::pow(10.0, o_.margin_db / 10.0);
  // rho1 = snr_scale * gain(d^2) >= th  <=>  d^2 <= snr_scale * gain(1) / th.
  range_los_ = std::sqrt(m.snr_scale() * m.gain(1.0, true) / th_);
  range_any_ = std::max(range_los_, std::sqrt(m.snr_scale() * m.gain(1.0, false) / th_));
  D_ = world.params.city.area_m;
  z_min_ = world.params.uav.z_min_m;
  z_max_ = world.params.uav.z_max_m;
  nx_ = ny_ = static_cast<int>(std::ceil(D_ / o_.cell_m - 1e-9)) + 1;
  dx_ = dy_ = D_ / (nx_ - 1);
  nl_ =
      z_max_ > z_min_ ? static_cast<int>(std::ceil((z_max_ - z_min_) / o_.layer_m - 1e-9)) + 1 : 1;
  dz_ = nl_ > 1 ? (z_max_ - z_min_) / (nl_ - 1) : 0.0;
  err_ = 0.5 * std::sqrt(dx_ * dx_ + dy_ * dy_ + dz_ * dz_);

  const int K = world.city.gt_count();
  regions_.resize(K);
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int nthreads = std::clamp(o_.threads > 0 ? o_.threads : hw, 1, std::max(1, K));
  std::atomic<int> next{0};
  auto work = [&] {
    for (int k; (k = next.fetch_add(1)) < K;) build_region(k);
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < nthreads; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  build_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

bool Coverage::wakes(int k, const Vec3& q) const {
  const auto& m = w_->los_model;
  const double th = m.threshold();
  if (m.rho1_los_only(q, k, true) < th) return false;
  if (m.rho1_los_only(q, k, false) >= th) return true;
  return w_->city.sees(k, q);
}

bool Coverage::serves(int k, const Vec3& q) const {
  if (!(q.x >= 0 && q.x <= D_ && q.y >= 0 && q.y <= D_ && q.z >= z_min_ && q.z <= z_max_))
    return false;
  const auto& m = w_->los_model;
  if (o_.gt_slack_m > 0) {
    // The SNR from gt_slack_m farther away on the ground.
    const Vec3 g = w_->city.gt(k);
    const double r = std::hypot(q.x - g.x, q.y - g.y) + o_.gt_slack_m;
    if (m.snr_scale() * m.gain(r * r + q.z * q.z, true) < th_) return false;
  }
  if (m.rho1_los_only(q, k, true) < th_) return false;
  if (!clear_.point_free(q)) return false;
  if (m.rho1_los_only(q, k, false) >= th_) return true;
  return w_->city.sees(k, q);
}

void Coverage::served_by(const Vec3& q, std::vector<int>& out) const {
  out.clear();
  for (int k = 0; k < gt_count(); ++k)
    if (serves(k, q)) out.push_back(k);
}

Coverage::Window Coverage::window(int k) const { return regions_[k].w; }

bool Coverage::member(const Region& r, int i, int j, int l) const {
  const int a = i - r.w.i0, b = j - r.w.j0;
  if (a < 0 || b < 0 || a >= r.w.wi || b >= r.w.wj || l < 0 || l >= nl_) return false;
  return r.bits[(static_cast<size_t>(l) * r.w.wj + b) * r.w.wi + a] != 0;
}

bool Coverage::node_serves(int k, int i, int j, int l) const {
  return member(regions_[k], i, j, l);
}

void Coverage::build_region(int k) {
  Region& r = regions_[k];
  const Vec3 g = w_->city.gt(k);
  // Widest horizontal reach: at the lowest layer.
  const double reach2 = range_any_ * range_any_ - z_min_ * z_min_;
  if (reach2 < 0) return;
  const double reach = std::sqrt(reach2);
  const int i0 = std::clamp(static_cast<int>(std::floor((g.x - reach) / dx_)), 0, nx_ - 1);
  const int i1 = std::clamp(static_cast<int>(std::ceil((g.x + reach) / dx_)), 0, nx_ - 1);
  const int j0 = std::clamp(static_cast<int>(std::floor((g.y - reach) / dy_)), 0, ny_ - 1);
  const int j1 = std::clamp(static_cast<int>(std::ceil((g.y + reach) / dy_)), 0, ny_ - 1);
  r.w = {i0, j0, i1 - i0 + 1, j1 - j0 + 1};
  r.bits.assign(static_cast<size_t>(nl_) * r.w.wi * r.w.wj, 0);
  for (int l = 0; l < nl_; ++l)
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i)
        if (serves(k, node(i, j, l))) {
          r.bits[(static_cast<size_t>(l) * r.w.wj + (j - j0)) * r.w.wi + (i - i0)] = 1;
          ++r.members;
        }
  // Boundary: member nodes with a non-member among their 26 neighbours inside the grid. The
  // nearest member node to an outside point is one of them (or within half a cell of it).
  for (int l = 0; l < nl_; ++l)
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        if (!member(r, i, j, l)) continue;
        bool edge = false;
        for (int c = -1; c <= 1 && !edge; ++c)
          for (int b = -1; b <= 1 && !edge; ++b)
            for (int a = -1; a <= 1 && !edge; ++a) {
              const int ii = i + a, jj = j + b, ll = l + c;
              if (ii < 0 || jj < 0 || ll < 0 || ii >= nx_ || jj >= ny_ || ll >= nl_) continue;
              edge = !member(r, ii, jj, ll);
            }
        if (edge) r.boundary.push_back(node(i, j, l));
      }
}

Coverage::Nearest Coverage::nearest(int k, const Vec3& p) const {
  const Region& r = regions_[k];
  Nearest out;
  if (r.members == 0) return out;
  out.found = true;
  if (serves(k, p)) {
    out.point = p;
    return out;
  }
  double best = std::numeric_limits<double>::infinity();
  for (const Vec3& q : r.boundary) {
    const double d2 = dist2(p, q);
    if (d2 < best) best = d2, out.point = q;
  }
  out.distance_m = std::sqrt(best);
  return out;
}

double Coverage::distance_lower_bound(int k, const Vec3& p) const {
  const Nearest n = nearest(k, p);
  if (!n.found) return std::numeric_limits<double>::infinity();
  return std::max(0.0, n.distance_m - err_);
}

nlohmann::json Coverage::stats() const {
  nlohmann::json j;
  j["margin_db"] = o_.margin_db;
  j["clearance_m"] = o_.clearance_m;
  j["wake_range_m"] = range_los_;
  j["grid"] = {{"nx", nx_},   {"ny", ny_},   {"layers", nl_},          {"dx_m", dx_},
               {"dy_m", dy_}, {"dz_m", dz_}, {"nearest_error_m", err_}};
  auto& nodes = j["region_nodes"] = nlohmann::json::array();
  auto& un = j["uncoverable"] = nlohmann::json::array();
  for (int k = 0; k < gt_count(); ++k) {
    nodes.push_back(regions_[k].members);
    if (!regions_[k].members) un.push_back(k);
  }
  j["build_s"] = build_s_;
  return j;
}

}  // namespace tdctm::plan
