#include "tdctm/channel/channel.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "tdctm/util/rng.hpp"

namespace tdctm::channel {

namespace {
constexpr double kC = 299792458.0;
constexpr double kPi = std::numbers::pi;
double db_to_lin(double db) { return std::pow(10.0, db / 10.0); }
}  // namespace

double pathloss_db(double d, double f, double eta_db) {
  return 20 * std::log10(d) + 20 * std::log10(f) + 20 * std::log10(4 * kPi / kC) + eta_db;
}

ChannelModel::ChannelModel(const scenario::Params& p, const city::City& city)
    : city_(&city), fading_(p.channel.fading), n_t_(p.channel.antennas) {
  const auto& c = p.channel;
  const double fs = kC / (4 * kPi * c.carrier_hz);  // free space: gain = fs^2 / d^2
  c_los_ = fs * fs / db_to_lin(c.eta_los_db);
  c_nlos_ = fs * fs / db_to_lin(c.eta_nlos_db);
  p_w_ = db_to_lin(c.tx_power_dbm - 30);
  noise_w_ = db_to_lin(c.noise_dbm - 30);
  th_ = db_to_lin(c.snr_threshold_db);
  snr_scale_ = p_w_ / noise_w_;
  const double g = db_to_lin(c.rician_factor_db);
  ric_los_ = std::sqrt(g / (g + 1));
  ric_scatter_ = std::sqrt(1 / (g + 1));
  // The largest |g_k[0]|: u1 >= 2^-53 bounds |g~|^2 = -ln(u1) by 53 ln 2.
  const double gmax = fading_ == scenario::Fading::kRician
                          ? ric_los_ + ric_scatter_ * std::sqrt(53 * std::numbers::ln2)
                          : 1.0;
  wake_d2_max_ = snr_scale_ * std::max(c_los_, c_nlos_) * gmax * gmax / th_ * (1 + 1e-9);
  // u1_max_[i]: at squared distance d2_i = i / scale, waking needs |g0| >= s d with
  // s = sqrt(th / (snr cmax)), so r = sqrt(-ln u1) >= t = (s d - a) / b, i.e. u1 <= exp(-t^2).
  const int bins = 4096;
  u1_bin_scale_ = bins / wake_d2_max_;
  u1_max_.assign(bins, 1.0);
  const double s = std::sqrt(th_ / (snr_scale_ * std::max(c_los_, c_nlos_)));
  for (int i = 0; i < bins; ++i) {
    const double d = std::sqrt(i / u1_bin_scale_);
    const double t = (s * d - ric_los_) / ric_scatter_;
    // A relative margin of 1e-9 keeps rounding from rejecting a GT the exact test would wake.
    if (t > 0) u1_max_[i] = std::min(1.0, std::exp(-t * t) * (1 + 1e-9));
  }
}

std::uint64_t ChannelModel::step_key(std::uint64_t seed, std::uint64_t n) {
  return util::mix64(util::mix64(seed ^ 0x243f6a8885a308d3ULL) ^ n);
}

std::uint64_t ChannelModel::element_bits(std::uint64_t key, int k, int j) {
  return util::mix64(util::mix64(key ^ static_cast<std::uint64_t>(k)) ^
                     (static_cast<std::uint64_t>(j) + 0x13198a2e03707344ULL));
}

cd ChannelModel::scatter(std::uint64_t seed, std::uint64_t n, int k, int m) {
  const std::uint64_t key = step_key(seed, n);
  const double u1 = util::to_unit_open0(element_bits(key, k, 2 * m));
  const double u2 = util::to_unit(element_bits(key, k, 2 * m + 1));
  const double r = std::sqrt(-std::log(u1));
  double sn, cs;
  sincos(2 * kPi * u2, &sn, &cs);
  return {r * cs, r * sn};
}

cd ChannelModel::fading_element(std::uint64_t seed, std::uint64_t n, int k, int m,
                                double theta) const {
  const double ph = kPi * m * theta;
  const cd a{std::cos(ph), std::sin(ph)};
  if (fading_ == scenario::Fading::kLosOnly) return a;
  return ric_los_ * a + ric_scatter_ * scatter(seed, n, k, m);
}

ChannelModel::Broadcast ChannelModel::broadcast(const Vec3& q, int k, std::uint64_t seed,
                                                std::uint64_t n, double* snr_gain) const {
  return broadcast_keyed(q, k, step_key(seed, n), snr_gain);
}

ChannelModel::Broadcast ChannelModel::broadcast_keyed(const Vec3& q, int k, std::uint64_t key,
                                                      double* snr_gain) const {
  const Vec3 w = city_->gt(k);
  const double d2 = dist2(q, w);
  if (d2 > wake_d2_max_) return {false, 0.0};
  const double cmax_snr = snr_scale_ * std::max(c_los_, c_nlos_) / d2;
  double g0sq = 1.0;  // |g_k[0]|^2; a_k[0] = 1
  if (fading_ == scenario::Fading::kRician) {
    // The radius of g~_k[0] comes from u1 alone; if even the best phase cannot wake the GT,
    // the phase (a second draw and a sin/cos) is never computed. Same value as scatter().
    const double u1 = util::to_unit_open0(element_bits(key, k, 0));
    // Table of the largest u1 that can still wake a GT at this distance (conservative:
    // evaluated at the near edge of the bin): most far GTs are rejected without a log.
    const auto bin = static_cast<size_t>(d2 * u1_bin_scale_);
    if (bin < u1_max_.size() && u1 > u1_max_[bin]) return {false, 0.0};
    const double r = std::sqrt(-std::log(u1));
    const double gmax = ric_los_ + ric_scatter_ * r;
    if (cmax_snr * gmax * gmax < th_) return {false, 0.0};
    const double u2 = util::to_unit(element_bits(key, k, 1));
    double sn, cs;
    sincos(2 * kPi * u2, &sn, &cs);
    g0sq = std::norm(cd(ric_los_ + ric_scatter_ * r * cs, ric_scatter_ * r * sn));
  }
  const double best = cmax_snr * g0sq;
  if (best < th_) return {false, best};
  const bool los = c_los_ == c_nlos_ || city_->sees(k, q);
  const double sg = snr_scale_ * gain(d2, los);
  if (snr_gain) *snr_gain = sg;
  const double rho1 = sg * g0sq;
  return {rho1 >= th_, rho1};
}

double ChannelModel::rho1_los_only(const Vec3& q, int k, bool los) const {
  return snr_scale_ * gain(dist2(q, city_->gt(k)), los);
}

ServiceWorkspace::ServiceWorkspace(int gts, int n_t)
    : h(static_cast<size_t>(gts) * n_t),
      order(gts),
      rho1(gts),
      group_of(gts),
      members(static_cast<size_t>(gts) * n_t),
      sizes(gts),
      hover(gts),
      bits(gts),
      cand(static_cast<size_t>(n_t) * n_t),
      gram(static_cast<size_t>(n_t) * n_t),
      linv(static_cast<size_t>(n_t) * n_t),
      antennas(n_t) {}

bool gram_cholesky(const cd* h, int k, int n_t, cd* gram) {
  // Gram matrix G = H H^H, lower triangle.
  double dmax = 0;
  for (int i = 0; i < k; ++i)
    for (int j = 0; j <= i; ++j) {
      cd s = 0;
      for (int m = 0; m < n_t; ++m) s += h[i * n_t + m] * std::conj(h[j * n_t + m]);
      gram[i * k + j] = s;
      if (i == j) dmax = std::max(dmax, s.real());
    }
  if (!(dmax > 0) || !std::isfinite(dmax)) return false;
  // Cholesky in place (lower triangle); a pivot below 1e-12 of the largest diagonal means
  // H H^H is numerically singular.
  for (int j = 0; j < k; ++j) {
    double d = gram[j * k + j].real();
    for (int p = 0; p < j; ++p) d -= std::norm(gram[j * k + p]);
    if (!(d > 1e-12 * dmax)) return false;
    const double ljj = std::sqrt(d);
    gram[j * k + j] = ljj;
    for (int i = j + 1; i < k; ++i) {
      cd s = gram[i * k + j];
      for (int p = 0; p < j; ++p) s -= gram[i * k + p] * std::conj(gram[j * k + p]);
      gram[i * k + j] = s / ljj;
    }
  }
  return true;
}

double zf_group_snr(const cd* h, int k, int n_t, cd* gram, cd* linv) {
  if (!gram_cholesky(h, k, n_t, gram)) return 0.0;
  // trace(G^-1) = ||L^-1||_F^2; L^-1 by forward substitution, column by column.
  double tr = 0;
  for (int c = 0; c < k; ++c) {
    for (int i = c; i < k; ++i) {
      cd s = (i == c) ? cd(1.0) : cd(0.0);
      for (int p = c; p < i; ++p) s -= gram[i * k + p] * linv[p];
      linv[i] = s / gram[i * k + i].real();
      tr += std::norm(linv[i]);
    }
  }
  if (!(tr > 0) || !std::isfinite(tr)) return 0.0;
  return k / tr;
}

std::vector<cd> zf_precoder(const std::vector<cd>& h_rows, int k, int n_t) {
  using M = Eigen::Matrix<cd, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::Map<const M> H(h_rows.data(), k, n_t);
  const Eigen::MatrixXcd Hp = H.adjoint() * (H * H.adjoint()).inverse();
  const double xi = std::sqrt(k / (Hp * Hp.adjoint()).trace().real());
  const Eigen::MatrixXcd W = xi * Hp;
  return {W.data(), W.data() + W.size()};
}

ServiceResult serve(const ChannelModel& m, ServiceWorkspace& ws, const Vec3& q, const int* gts,
                    const double* rho1, const double* snr_gain, int count,
                    std::uint64_t seed, std::uint64_t n, const double* file_bits,
                    double bandwidth_hz) {
  ServiceResult res;
  if (count == 0) return res;
  const int nt = m.antennas();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  auto hover_of = [&](double rho2, double bits) {
    return rho2 > 0 ? bits / (bandwidth_hz * std::log2(1 + rho2)) : kInf;
  };
  // Channel rows, scaled by sqrt(P/sigma^2) so that rho2 needs no further constants.
  for (int i = 0; i < count; ++i) {
    const int k = gts[i];
    const Vec3 w = m.city().gt(k);
    const double d = dist(q, w);
    const double theta = (w.x - q.x) / d;
    const double amp = std::sqrt(snr_gain[i]);
    for (int a = 0; a < nt; ++a) ws.h[i * nt + a] = amp * m.fading_element(seed, n, k, a, theta);
    ws.order[i] = i;
  }
  // Decreasing rho1, ties by lower index: an insertion sort (stable, allocation-free; the
  // woken set of one step is small).
  for (int i = 1; i < count; ++i) {
    const int v = ws.order[i];
    int j = i;
    for (; j > 0 && rho1[ws.order[j - 1]] < rho1[v]; --j) ws.order[j] = ws.order[j - 1];
    ws.order[j] = v;
  }
  int groups = 0;
  auto group_snr = [&](int g, int extra) {
    const int sz = ws.sizes[g];
    for (int r = 0; r < sz; ++r)
      std::copy_n(&ws.h[ws.members[g * nt + r] * nt], nt, &ws.cand[r * nt]);
    int rows = sz;
    if (extra >= 0) std::copy_n(&ws.h[extra * nt], nt, &ws.cand[rows++ * nt]);
    return zf_group_snr(ws.cand.data(), rows, nt, ws.gram.data(), ws.linv.data());
  };
  for (int oi = 0; oi < count; ++oi) {
    const int i = ws.order[oi];
    int best_g = -1;
    double best_cost = kInf, best_hover = kInf;
    const double bits_i = file_bits[gts[i]];
    for (int g = 0; g < groups; ++g) {
      if (ws.sizes[g] >= nt) continue;
      const double hv = hover_of(group_snr(g, i), std::max(ws.bits[g], bits_i));
      const double cost = hv - ws.hover[g];
      if (cost < best_cost) best_g = g, best_cost = cost, best_hover = hv;
    }
    const double alone = hover_of(
        zf_group_snr(&ws.h[i * nt], 1, nt, ws.gram.data(), ws.linv.data()), bits_i);
    if (alone < best_cost || best_g < 0) {
      best_g = groups++;
      ws.sizes[best_g] = 0;
      ws.bits[best_g] = 0;
      best_hover = alone;
    }
    ws.members[best_g * nt + ws.sizes[best_g]++] = i;
    ws.bits[best_g] = std::max(ws.bits[best_g], bits_i);
    ws.hover[best_g] = best_hover;
    ws.group_of[i] = best_g;
  }
  res.groups = groups;
  for (int g = 0; g < groups; ++g) res.hover_s += ws.hover[g];
  return res;
}

}  // namespace tdctm::channel
