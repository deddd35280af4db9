// The line-of-sight probability of a city known by its statistics (city/los_probability.hpp):
// the closed form by hand, and the model against the line of sight of cities the generator
// draws (GTs in the streets, UAVs in the flight band).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "tdctm/city/city.hpp"
#include "tdctm/city/los_probability.hpp"
#include "tdctm/util/rng.hpp"

namespace tdctm {
namespace {

TEST(LosProbability, ClosedFormByHand) {
  scenario::CityParams c;  // the paper's: alpha 0.3, beta 144, lambda 50, heights in [10, 50]
  const city::LosProbability p(c);
  EXPECT_NEAR(p.crossings_per_m(), 4 * std::sqrt(0.3 * 144) / (std::acos(-1.0) * 0.7) / 1000,
              1e-15);
  // E[min(H, z)] for z >= 50: 10 + integral_10^50 exp(-h^2 / 5000) dh.
  const double s = 50 * std::sqrt(2.0);
  const double tail = 50 * std::sqrt(std::acos(-1.0) / 2) * (std::erf(50 / s) - std::erf(10 / s));
  EXPECT_NEAR(p.mean_height_below(100), 10 + tail, 1e-12);
  EXPECT_NEAR(p.mean_height_below(5), 5, 1e-12);  // below h_min every building is taller
  // P at r = 100 m, z = 100 m: exp(-sqrt(alpha beta) / 1000 * 100 * E / 100).
  EXPECT_NEAR(p(100, 100), std::exp(-p.crossings_per_m() * (10 + tail)), 1e-12);
  EXPECT_DOUBLE_EQ(p(0, 80), 1.0);
  EXPECT_NEAR(p(p.radius_m(0.8, 90), 90), 0.8, 1e-12);
  // No buildings: always in sight.
  c.built_fraction = 0;
  EXPECT_DOUBLE_EQ(city::LosProbability(c)(500, 80), 1.0);
}

// Empirical line of sight in drawn cities (grid and clusters layouts, 20 city seeds, GTs drawn
// as the generator draws them, UAVs uniform in the band) in bins of ground distance, against
// the model's mean over the same pairs. The model ignores the layout; it must stay within 0.1
// of the frequency in every bin of the paper's ranges.
TEST(LosProbability, MatchesGeneratedCities) {
  for (auto layout : {scenario::Layout::kGrid, scenario::Layout::kClusters}) {
    constexpr int kBins = 8;
    constexpr double kBin = 25.0;  // m of ground distance
    double seen[kBins] = {}, model[kBins] = {}, n[kBins] = {};
    scenario::Params p;
    p.city.layout = layout;
    const city::LosProbability prob(p.city);
    util::Rng rng(7, 1);
    for (std::uint64_t seed = 1; seed <= 20; ++seed) {
      p.city.seed = seed;
      p.gts.seed = seed;
      p.gts.count = 40;
      const city::City c(p);
      for (int k = 0; k < c.gt_count(); ++k)
        for (int t = 0; t < 200; ++t) {
          const double r = rng.uniform(0, kBins * kBin), a = rng.uniform(0, 6.283185307179586);
          const double z = rng.uniform(p.uav.z_min_m, p.uav.z_max_m);
          const Vec3 g = c.gt(k), q{g.x + r * std::cos(a), g.y + r * std::sin(a), z};
          if (q.x < 0 || q.y < 0 || q.x > c.area_m() || q.y > c.area_m()) continue;
          const int b = static_cast<int>(r / kBin);
          seen[b] += c.los(g, q);
          model[b] += prob(r, z);
          n[b] += 1;
        }
    }
    for (int b = 0; b < kBins; ++b) {
      const double f = seen[b] / n[b], m = model[b] / n[b];
      std::printf("layout %d, r in [%g, %g) m: seen %.3f, model %.3f (%g pairs)\n",
                  static_cast<int>(layout), b * kBin, (b + 1) * kBin, f, m, n[b]);
      EXPECT_NEAR(f, m, 0.1) << "bin " << b;
    }
  }
}

}  // namespace
}  // namespace tdctm
