#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include "tdctm/plan/subset_dp.hpp"

using tdctm::plan::SubsetTour;

namespace {

// Points on a line: step = |x_p - x_q|.
std::vector<float> line_steps(const std::vector<float>& x) {
  const size_t P = x.size();
  std::vector<float> s(P * P);
  for (size_t p = 0; p < P; ++p)
    for (size_t q = 0; q < P; ++q) s[p * P + q] = std::fabs(x[p] - x[q]);
  return s;
}

float no_visit(int, std::uint32_t) { return 0.0f; }
float no_end(int) { return 0.0f; }

}  // namespace

// Two targets; points at x = -1 (serves target 0), 4 (target 1), 2 (both); the tour starts at 0.
TEST(SubsetTour, SolvesALineByHand) {
  const std::vector<float> x = {-1, 4, 2};
  const std::vector<std::uint32_t> cover = {0b01, 0b10, 0b11};
  const auto step = line_steps(x);
  auto from0 = [&](int q) { return std::fabs(x[q]); };

  // No visiting cost: the point serving both, 2 m away (points 0 then 2: 4).
  SubsetTour t;
  ASSERT_TRUE(t.fill(2, cover, step, no_visit, no_end));
  float cost = 0;
  EXPECT_EQ(t.next(0, from0, no_visit, &cost), 2);
  EXPECT_FLOAT_EQ(cost, 2.0f);
  EXPECT_FLOAT_EQ(t.to_go(0b01, 0), 3.0f);  // from x = -1, target 0 served: on to x = 2
  EXPECT_EQ(t.to_go(0b01, 1), SubsetTour::kInf) << "point 1's target is not in the set";

  // One per target served, 5 more at point 2: points 0 then 1 cost 1 + 1 + 5 + 1 = 8, point 2
  // alone 2 + 2 + 5 = 9, points 1 then 0 4 + 1 + 5 + 1 = 11.
  auto visit = [](int q, std::uint32_t fresh) {
    return static_cast<float>(std::popcount(fresh)) + (q == 2 ? 5.0f : 0.0f);
  };
  ASSERT_TRUE(t.fill(2, cover, step, visit, no_end));
  EXPECT_EQ(t.next(0, from0, visit, &cost), 0);
  EXPECT_FLOAT_EQ(cost, 8.0f);
  EXPECT_EQ(t.next(0b01, [&](int q) { return std::fabs(x[q] + 1); }, visit, &cost), 1);
  EXPECT_FLOAT_EQ(cost, 6.0f);
  EXPECT_EQ(t.next(0b11, from0, visit), -1) << "nothing left to serve";

  // And back to 0: point 2 alone 9 + 2 = 11 beats 0 then 1 (8 + 4) and 1 then 0 (11 + 1).
  ASSERT_TRUE(t.fill(2, cover, step, visit, [&](int p) { return std::fabs(x[p]); }));
  EXPECT_EQ(t.next(0, from0, visit, &cost), 2);
  EXPECT_FLOAT_EQ(cost, 11.0f);
}

TEST(SubsetTour, RefusesATargetNoPointServes) {
  SubsetTour t;
  EXPECT_FALSE(t.fill(2, {0b01, 0b01}, line_steps({0, 1}), no_visit, no_end));
  EXPECT_TRUE(t.empty());
}

// Against every sequence of distinct points on random planar instances (visiting cost and
// the way back included): the walk of next() costs the least.
TEST(SubsetTour, WalkIsTheLeastOfEverySequence) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0, 10);
  for (int trial = 0; trial < 30; ++trial) {
    const int n = 1 + trial % 4, P = 2 + trial % 5;
    std::vector<float> px(P), py(P), vc(P);
    std::vector<std::uint32_t> cover(P);
    for (int p = 0; p < P; ++p) {
      px[p] = u(rng), py[p] = u(rng), vc[p] = u(rng) / 5;
      cover[p] = std::uniform_int_distribution<std::uint32_t>(1, (1u << n) - 1)(rng);
    }
    std::uint32_t any = 0;
    for (std::uint32_t c : cover) any |= c;
    cover[0] |= ((1u << n) - 1) & ~any;  // every target served by some point
    std::vector<float> step(static_cast<size_t>(P) * P);
    auto dist = [&](float ax, float ay, float bx, float by) { return std::hypot(ax - bx, ay - by); };
    for (int p = 0; p < P; ++p)
      for (int q = 0; q < P; ++q) step[static_cast<size_t>(p) * P + q] = dist(px[p], py[p], px[q], py[q]);
    auto visit = [&](int q, std::uint32_t fresh) { return vc[q] * std::popcount(fresh); };
    auto end = [&](int p) { return dist(px[p], py[p], 5, 5); };
    SubsetTour t;
    ASSERT_TRUE(t.fill(n, cover, step, visit, end)) << trial;

    // Brute force: every sequence of points (a point may come back), each serving something new.
    const std::uint32_t full = (1u << n) - 1;
    double best = 1e30;
    std::function<void(int, std::uint32_t, double)> go = [&](int at, std::uint32_t S, double c) {
      if (S == full) {
        best = std::min(best, c + end(at));
        return;
      }
      for (int q = 0; q < P; ++q)
        if (const std::uint32_t fresh = cover[q] & ~S)
          go(q, S | fresh,
             c + (at < 0 ? dist(5, 5, px[q], py[q]) : step[static_cast<size_t>(at) * P + q]) +
                 visit(q, fresh));
    };
    go(-1, 0, 0);

    double walked = 0;
    std::uint32_t S = 0;
    int at = -1;
    float predicted = 0;
    for (int hops = 0; S != full; ++hops) {
      ASSERT_LT(hops, n) << trial;
      auto from = [&](int q) {
        return at < 0 ? dist(5, 5, px[q], py[q]) : step[static_cast<size_t>(at) * P + q];
      };
      float c = 0;
      const int q = t.next(S, from, visit, &c);
      if (hops == 0) predicted = c;
      ASSERT_GE(q, 0) << trial;
      const std::uint32_t fresh = cover[q] & ~S;
      walked += from(q) + visit(q, fresh);
      S |= fresh, at = q;
    }
    walked += end(at);
    EXPECT_NEAR(walked, best, 1e-4 * best) << trial;
    EXPECT_NEAR(predicted, best, 1e-4 * best) << trial;
  }
}
