#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "tdctm/city/city.hpp"
#include "tdctm/scenario/load.hpp"
#include "tdctm/util/rng.hpp"

using namespace tdctm;
using city::Building;
using city::City;

namespace {
// One building [0,10] x [0,10] x [0,20] in a 100 m area.
City one_box() { return City(100.0, {{0, 0, 10, 10, 20}}, {}); }
}  // namespace

TEST(Los, OverBesideThroughGrazingCorner) {
  const City c = one_box();
  // Through the box.
  EXPECT_FALSE(c.los({-5, 5, 0}, {15, 5, 10}));
  // Over it: at x = 0 the segment is at z = 50, above the roof.
  EXPECT_TRUE(c.los({-5, 5, 0}, {5, 5, 100}));
  // Beside it.
  EXPECT_TRUE(c.los({-5, 15, 0}, {15, 15, 10}));
  // Grazing the roof edge x = 0, z = 20 exactly: the box is closed, so it blocks.
  EXPECT_FALSE(c.los({-10, 5, 0}, {10, 5, 40}));
  // Passing just above that edge.
  EXPECT_TRUE(c.los({-10, 5, 0}, {-0.5, 5, 40}));
  // Touching only the corner (10, 10, 20) of the roof.
  EXPECT_FALSE(c.los({20, 0, 20}, {0, 20, 20}));
  // Along a wall face (y = 10) at ground level: boundary contact blocks.
  EXPECT_FALSE(c.los({-5, 10, 1}, {15, 10, 1}));
  // A GT beside a wall, looking away from it.
  EXPECT_TRUE(c.los({10.5, 5, 0}, {50, 5, 100}));
  // A GT beside a wall, looking over it at a steep angle: blocked.
  EXPECT_FALSE(c.los({10.5, 5, 0}, {-50, 5, 100}));
  // The oracle agrees on each.
  EXPECT_TRUE(c.los_brute({-5, 5, 0}, {5, 5, 100}));
  EXPECT_FALSE(c.los_brute({20, 0, 20}, {0, 20, 20}));
}

TEST(Los, InsideAndFootprint) {
  const City c = one_box();
  EXPECT_TRUE(c.inside_building({5, 5, 20}));
  EXPECT_TRUE(c.inside_building({10, 10, 0}));
  EXPECT_FALSE(c.inside_building({5, 5, 20.01}));
  EXPECT_FALSE(c.inside_building({10.01, 5, 5}));
  EXPECT_TRUE(c.on_footprint(0, 0));
  EXPECT_FALSE(c.on_footprint(11, 0));
}

namespace {
void compare_with_oracle(const City& c, int n, double z_top, std::uint64_t seed) {
  util::Rng r(seed);
  const double D = c.area_m();
  int blocked = 0;
  for (int i = 0; i < n; ++i) {
    // Half from a ground point to the air (GT to UAV), half between arbitrary points.
    Vec3 a{r.uniform(-0.1 * D, 1.1 * D), r.uniform(-0.1 * D, 1.1 * D), 0.0};
    if (i % 2) a.z = r.uniform(0, z_top);
    const Vec3 b{r.uniform(0, D), r.uniform(0, D), r.uniform(0, z_top)};
    const bool fast = c.los(a, b), slow = c.los_brute(a, b);
    ASSERT_EQ(fast, slow) << "segment " << i << " (" << a.x << "," << a.y << "," << a.z
                          << ") - (" << b.x << "," << b.y << "," << b.z << ")";
    // blockers(): exactly the buildings the segment meets, ascending.
    std::vector<int> hits, oracle;
    c.blockers(a, b, hits);
    for (int k = 0; k < static_cast<int>(c.buildings().size()); ++k)
      if (city::segment_hits_box(a, b, c.buildings()[k])) oracle.push_back(k);
    ASSERT_EQ(hits, oracle) << "segment " << i;
    blocked += !slow;
  }
  // The test means something only if both outcomes occur often.
  EXPECT_GT(blocked, n / 20);
  EXPECT_LT(blocked, n - n / 20);
}
}  // namespace

TEST(Los, FastAgreesWithOracleDefaultCity) {
  const auto p = scenario::load_scenario("");
  const City c(p);
  compare_with_oracle(c, 100000, 130.0, 42);
}

TEST(Los, FastAgreesWithOracleHighRiseCity) {
  scenario::Overrides o;
  o.preset = "high-rise";
  const auto p = scenario::load_scenario("", o);
  const City c(p);
  ASSERT_GT(c.max_height_m(), p.uav.z_min_m);  // roofs reach the flight band
  compare_with_oracle(c, 100000, 300.0, 43);
}

TEST(Los, FastAgreesWithOracleOnGridLines) {
  // Segments along building walls and cell boundaries, where rounding matters most.
  const auto p = scenario::load_scenario("");
  const City c(p);
  util::Rng r(5);
  for (int i = 0; i < 20000; ++i) {
    const auto& b = c.buildings()[r.below(c.buildings().size())];
    const double xs[] = {b.x0, b.x1, (b.x0 + b.x1) / 2};
    const double ys[] = {b.y0, b.y1, (b.y0 + b.y1) / 2};
    const Vec3 a{xs[r.below(3)], ys[r.below(3)], r.uniform(0, 60)};
    const Vec3 e{i % 3 ? a.x : r.uniform(0, 1000), i % 3 == 1 ? r.uniform(0, 1000) : a.y,
                 r.uniform(0, 130)};
    ASSERT_EQ(c.los(a, e), c.los_brute(a, e)) << i;
  }
}

TEST(CityGenerator, GridCountFractionAndHeights) {
  const auto p = scenario::load_scenario("");
  const City c(p);
  ASSERT_EQ(c.buildings().size(), 144u);
  double area = 0;
  for (const auto& b : c.buildings()) {
    area += (b.x1 - b.x0) * (b.y1 - b.y0);
    EXPECT_GE(b.h, 10.0);
    EXPECT_LE(b.h, 50.0);
    EXPECT_NEAR(b.x1 - b.x0, 1000.0 / 12 * std::sqrt(0.3), 1e-9);
  }
  EXPECT_NEAR(area / 1e6, 0.3, 1e-9);
  ASSERT_EQ(c.gt_count(), 25);
  for (const auto& g : c.gts()) {
    EXPECT_FALSE(c.on_footprint(g.x, g.y));
    EXPECT_GE(g.x, 0);
    EXPECT_LE(g.x, 1000);
  }
}

TEST(CityGenerator, RayleighMeanBeforeClip) {
  auto p = scenario::load_scenario("");
  double sum = 0;
  size_t n = 0;
  for (std::uint64_t s = 1; s <= 200; ++s) {
    p.city.seed = s;
    const City c(p);
    for (double h : c.raw_heights()) sum += h, ++n;
  }
  const double expect = 50.0 * std::sqrt(std::numbers::pi / 2);
  EXPECT_NEAR(sum / n, expect, 0.02 * expect);
}

TEST(CityGenerator, DependsOnlyOnItsSeed) {
  auto p = scenario::load_scenario("");
  const City a(p);
  p.gts.seed = 9;
  p.gts.count = 40;
  const City b(p);
  ASSERT_EQ(a.buildings().size(), b.buildings().size());
  for (size_t i = 0; i < a.buildings().size(); ++i) EXPECT_EQ(a.buildings()[i].h, b.buildings()[i].h);
  p.city.seed = 2;
  const City d(p);
  int same = 0;
  for (size_t i = 0; i < a.buildings().size(); ++i) same += a.buildings()[i].h == d.buildings()[i].h;
  EXPECT_LT(same, 100);  // many heights are clipped at 50 m, so some coincide
}

TEST(CityGenerator, Clusters) {
  auto p = scenario::load_scenario("");
  p.city.layout = scenario::Layout::kClusters;
  const City c(p);
  ASSERT_EQ(c.buildings().size(), 144u);  // 9 clusters of 4 x 4
  double area = 0;
  const double road = scenario::cluster_road_width_m(p.city);
  const double cluster = (1000 - 2 * road) / 3;
  for (const auto& b : c.buildings()) {
    area += (b.x1 - b.x0) * (b.y1 - b.y0);
    // No building on a road.
    for (int r = 1; r <= 2; ++r) {
      const double lo = r * cluster + (r - 1) * road, hi = lo + road;
      EXPECT_TRUE(b.x1 <= lo || b.x0 >= hi);
      EXPECT_TRUE(b.y1 <= lo || b.y0 >= hi);
    }
  }
  EXPECT_NEAR(area / 1e6, 0.3, 1e-9);
}
