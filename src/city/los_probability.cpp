#include "tdctm/city/los_probability.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tdctm::city {

LosProbability::LosProbability(const scenario::CityParams& c)
    : per_m_(4 * std::sqrt(c.built_fraction * c.buildings_per_km2) /
             (std::acos(-1.0) * (1 - std::min(c.built_fraction, 0.999))) / 1000.0),
      scale_(c.height_scale_m),
      h_min_(c.height_min_m),
      h_max_(c.height_max_m) {}

double LosProbability::mean_height_below(double z) const {
  // E[min(H, z)] = integral_0^z P(H > h) dh, with P(H > h) = 1 below h_min, the Rayleigh
  // tail exp(-h^2 / (2 lambda^2)) in [h_min, h_max), 0 from h_max.
  if (z <= 0) return 0;
  const double lo = std::min(z, h_min_);
  const double hi = std::min(z, h_max_);
  double tail = 0;
  if (hi > h_min_ && scale_ > 0) {
    const double s = scale_ * std::sqrt(2.0);
    tail = scale_ * std::sqrt(std::acos(-1.0) / 2) * (std::erf(hi / s) - std::erf(h_min_ / s));
  }
  return lo + tail;
}

double LosProbability::operator()(double r_m, double z_m) const {
  if (r_m <= 0) return 1;
  if (z_m <= 0) return 0;
  return std::exp(-per_m_ * r_m * mean_height_below(z_m) / z_m);
}

double LosProbability::radius_m(double p, double z_m) const {
  const double rate = per_m_ * mean_height_below(z_m) / std::max(z_m, 1e-12);
  if (rate <= 0) return std::numeric_limits<double>::infinity();
  return -std::log(std::clamp(p, 1e-300, 1.0)) / rate;
}

}  // namespace tdctm::city
