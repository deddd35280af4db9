#include "tdctm/plan/obstacles.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace tdctm::plan {

Obstacles::Obstacles(const city::City& city, double z_min_m, double margin_m)
    : margin_m_(margin_m) {
  if (!(margin_m >= 0) || !std::isfinite(margin_m))
    throw std::invalid_argument("Obstacles: margin_m = " + std::to_string(margin_m) +
                                " must be finite and >= 0");
  for (const auto& b : city.buildings())
    if (b.h + margin_m >= z_min_m)
      boxes_.push_back(
          {b.x0 - margin_m, b.y0 - margin_m, b.x1 + margin_m, b.y1 + margin_m, b.h + margin_m});
}

bool Obstacles::point_free(const Vec3& q) const {
  for (const auto& b : boxes_)
    if (q.x >= b.x0 && q.x <= b.x1 && q.y >= b.y0 && q.y <= b.y1 && q.z >= 0 && q.z <= b.h)
      return false;
  return true;
}

bool Obstacles::segment_free(const Vec3& a, const Vec3& b) const {
  for (const auto& box : boxes_)
    if (city::segment_hits_box(a, b, box)) return false;
  return true;
}

double Obstacles::first_contact(const Vec3& a, const Vec3& b) const {
  double best = 1.0;
  const double p[3] = {a.x, a.y, a.z};
  const double d[3] = {b.x - a.x, b.y - a.y, b.z - a.z};
  for (const auto& box : boxes_) {
    const double lo[3] = {box.x0, box.y0, 0.0};
    const double hi[3] = {box.x1, box.y1, box.h};
    double t0 = 0.0, t1 = 1.0;
    bool hit = true;
    for (int i = 0; i < 3 && hit; ++i) {
      if (d[i] == 0.0) {
        hit = p[i] >= lo[i] && p[i] <= hi[i];
        continue;
      }
      double ta = (lo[i] - p[i]) / d[i], tb = (hi[i] - p[i]) / d[i];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      hit = t0 <= t1;
    }
    if (hit) best = std::min(best, t0);
  }
  return best;
}

bool Obstacles::fan_free(const Vec3& a, const Vec3& b, const Vec3& c, double step_m) const {
  if (boxes_.empty()) return true;
  const double len = dist(a, b);
  const int n = std::max(1, static_cast<int>(std::ceil(len / std::max(step_m, 1e-3))));
  for (int i = 0; i <= n; ++i) {
    const Vec3 p = a + (static_cast<double>(i) / n) * (b - a);
    if (!segment_free(p, c)) return false;
  }
  return true;
}

}  // namespace tdctm::plan
