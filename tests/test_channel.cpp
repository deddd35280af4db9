#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "tdctm/channel/channel.hpp"
#include "tdctm/scenario/load.hpp"
#include "tdctm/util/rng.hpp"

using namespace tdctm;
using channel::cd;

TEST(Pathloss, HandComputed) {
  // 20 log10(4 pi / c) = -147.5522...; 20 log10(2e9) = 186.0206...
  const double fs = 20 * std::log10(4 * std::numbers::pi / 299792458.0) + 20 * std::log10(2e9);
  EXPECT_NEAR(fs, 38.4684, 1e-3);
  EXPECT_NEAR(channel::pathloss_db(100, 2e9, 0.1), 40 + fs + 0.1, 1e-12);
  EXPECT_NEAR(channel::pathloss_db(1000, 2e9, 21), 60 + fs + 21, 1e-12);
  EXPECT_NEAR(channel::pathloss_db(1, 2e9, 0), fs, 1e-12);
}

TEST(Channel, GainMatchesPathloss) {
  const auto p = scenario::load_scenario("");
  const city::City c(100.0, {}, {{0, 0}});
  const channel::ChannelModel m(p, c);
  for (double d : {80.0, 150.0, 400.0}) {
    EXPECT_NEAR(-10 * std::log10(m.gain(d * d, true)), channel::pathloss_db(d, 2e9, 0.1), 1e-9);
    EXPECT_NEAR(-10 * std::log10(m.gain(d * d, false)), channel::pathloss_db(d, 2e9, 21), 1e-9);
  }
  EXPECT_NEAR(10 * std::log10(m.snr_scale()), 85.0, 1e-9);  // 10 dBm - (-75 dBm)
}

TEST(Channel, ScatterIsCounterBasedAndUnitPower) {
  // Pure function of (seed, n, k, m).
  EXPECT_EQ(channel::ChannelModel::scatter(1, 5, 3, 2), channel::ChannelModel::scatter(1, 5, 3, 2));
  EXPECT_NE(channel::ChannelModel::scatter(1, 5, 3, 2), channel::ChannelModel::scatter(1, 6, 3, 2));
  EXPECT_NE(channel::ChannelModel::scatter(1, 5, 3, 2), channel::ChannelModel::scatter(2, 5, 3, 2));
  double pw = 0, re = 0, re2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const cd z = channel::ChannelModel::scatter(7, i, i % 13, i % 5);
    pw += std::norm(z);
    re += z.real();
    re2 += z.real() * z.real();
  }
  EXPECT_NEAR(pw / n, 1.0, 0.01);     // E|g~|^2 = 1
  EXPECT_NEAR(re / n, 0.0, 0.01);
  EXPECT_NEAR(re2 / n, 0.5, 0.01);    // real part N(0, 1/2)
}

TEST(Channel, LosOnlyFadingIsSteeringVector) {
  auto p = scenario::load_scenario("");
  p.channel.fading = scenario::Fading::kLosOnly;
  const city::City c(100.0, {}, {{0, 0}});
  const channel::ChannelModel m(p, c);
  const double theta = 0.3;
  for (int a = 0; a < 12; ++a) {
    const cd g = m.fading_element(1, 1, 0, a, theta);
    EXPECT_NEAR(g.real(), std::cos(std::numbers::pi * a * theta), 1e-15);
    EXPECT_NEAR(g.imag(), std::sin(std::numbers::pi * a * theta), 1e-15);
  }
}

namespace {
std::vector<cd> random_channel(int k, int nt, std::uint64_t seed) {
  util::Rng r(seed);
  std::vector<cd> h(static_cast<size_t>(k) * nt);
  for (auto& x : h) x = {r.normal(), r.normal()};
  return h;
}
}  // namespace

TEST(ZeroForcing, DiagonalAndEqualSnr) {
  for (int k : {1, 2, 5, 12}) {
    const int nt = 12;
    const auto h = random_channel(k, nt, 100 + k);
    const auto w = channel::zf_precoder(h, k, nt);  // N_t x k, column-major
    // H W = xi I: off-diagonal below 1e-9 of the diagonal; every stream's gain equal.
    std::vector<cd> hw(k * k);
    double diag = 0;
    for (int i = 0; i < k; ++i)
      for (int j = 0; j < k; ++j) {
        cd s = 0;
        for (int m = 0; m < nt; ++m) s += h[i * nt + m] * w[j * nt + m];
        hw[i * k + j] = s;
        if (i == j) diag = std::abs(s);
      }
    for (int i = 0; i < k; ++i)
      for (int j = 0; j < k; ++j) {
        if (i == j)
          EXPECT_NEAR(std::abs(hw[i * k + j]), diag, 1e-9 * diag);
        else
          EXPECT_LT(std::abs(hw[i * k + j]), 1e-9 * diag);
      }
    // Power normalisation: trace(W W^H) = K_g.
    double tr = 0;
    for (const auto& x : w) tr += std::norm(x);
    EXPECT_NEAR(tr, k, 1e-9 * k);
    // The fast path: rho2 = xi^2 (rows already scaled by sqrt(P / sigma^2)).
    std::vector<cd> gram(nt * nt), linv(nt * nt);
    const double rho2 = channel::zf_group_snr(h.data(), k, nt, gram.data(), linv.data());
    EXPECT_NEAR(rho2, diag * diag, 1e-9 * diag * diag);
  }
}

TEST(ZeroForcing, SingleUserIsMaximumRatio) {
  const auto h = random_channel(1, 12, 3);
  double n2 = 0;
  for (const auto& x : h) n2 += std::norm(x);
  std::vector<cd> gram(144), linv(144);
  EXPECT_NEAR(channel::zf_group_snr(h.data(), 1, 12, gram.data(), linv.data()), n2, 1e-12 * n2);
}

TEST(ZeroForcing, SingularGroupHasZeroSnr) {
  auto h = random_channel(2, 4, 9);
  for (int m = 0; m < 4; ++m) h[4 + m] = 2.0 * h[m];  // parallel rows
  std::vector<cd> gram(16), linv(16);
  EXPECT_EQ(channel::zf_group_snr(h.data(), 2, 4, gram.data(), linv.data()), 0.0);
  // More rows than antennas is singular too.
  const auto h3 = random_channel(3, 2, 1);
  EXPECT_EQ(channel::zf_group_snr(h3.data(), 3, 2, gram.data(), linv.data()), 0.0);
}

TEST(Channel, WakeBoundIsNeverWrong) {
  // GTs beyond wake_d2_max never wake, whatever the draw; GTs inside it sometimes do.
  const auto p = scenario::load_scenario("");
  const city::City c(1000.0, {}, {{500, 500}});
  const channel::ChannelModel m(p, c);
  const double r = std::sqrt(m.wake_d2_max());
  EXPECT_GT(r, 209.0);  // the los_only radius at 0 dB is ~209.6 m
  int woke = 0;
  for (int n = 1; n < 20000; ++n) {
    const double d = 150 + (n % 100);  // 150 .. 249 m
    woke += m.broadcast({500 + d, 500, 0.0}, 0, 3, n).wakes;
  }
  EXPECT_GT(woke, 0);
  EXPECT_FALSE(m.broadcast({500 + r * 1.0001, 500, 0}, 0, 3, 1).wakes);
}
