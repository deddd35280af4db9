// The line-of-sight probability of a city known only by its generator's statistics
// (docs/model.md section 10): the building model of ITU-R P.1410 (a share alpha of the land
// built on, beta buildings per km^2, heights of the generator's law), in its continuous form.
//
// P.1410 counts m = floor(r sqrt(alpha beta) - 1) buildings on a link of ground length r (km)
// and multiplies the chances that each is lower than the ray where it stands. At the ranges
// of this problem (a GT wakes within about 200 m) that count is 0 or 1, so the discrete form
// says "always in sight" below 150 m in the paper's city. The continuous form here takes the
// points where a ray enters a building as a Poisson stream along its ground track, each
// building blocking when it is taller than the ray where the ray enters it: for a UAV at
// altitude z and ground distance r,
//   P_LoS = exp(-c * r * E[min(H, z)] / z),
// with H the generator's height: Rayleigh of scale lambda clipped to [h_min, h_max]
// (docs/model.md section 2). The entry rate c is that of square footprints of side
// s = sqrt(alpha / beta) in any direction (Cauchy-Crofton: perimeter density / pi, i.e.
// 4 s beta / pi) per metre of open ground (a GT stands outside every building, and a ray
// enters a building only from open ground: / (1 - alpha)):
//   c = 4 sqrt(alpha beta) / (pi (1 - alpha)) per km,
// 1.82 times P.1410's sqrt(alpha beta) at alpha = 0.3. With P.1410's own rate the model is too
// optimistic by 0.1 to 0.25 at 25-200 m in the generator's cities; with c it is within 0.1
// (test LosProbability.MatchesGeneratedCities, which prints both).
#pragma once
#include "tdctm/scenario/params.hpp"

namespace tdctm::city {

class LosProbability {
 public:
  explicit LosProbability(const scenario::CityParams& c);
  // P(a GT sees a UAV at ground distance r_m and altitude z_m). 1 at r = 0.
  double operator()(double r_m, double z_m) const;
  // E[min(H, z)] of the generator's height law (m).
  double mean_height_below(double z_m) const;
  // Building entries per metre of a ray's ground track: c / 1000.
  double crossings_per_m() const { return per_m_; }
  // The largest ground distance at altitude z_m with P_LoS >= p (0 < p <= 1).
  double radius_m(double p, double z_m) const;

 private:
  double per_m_ = 0, scale_ = 1, h_min_ = 0, h_max_ = 0;
};

}  // namespace tdctm::city
