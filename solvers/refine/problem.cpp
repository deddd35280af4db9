#include "refine/problem.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "tdctm/channel/channel.hpp"

namespace tdctm::refine::detail {

namespace {
constexpr double kPi = std::numbers::pi;
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

Problem::Problem(const env::World& world, const RefineInput& in, const RefineOptions& o,
                 std::vector<Group> groups, const std::vector<double>& r2)
    : world_(&world),
      start_(in.start),
      n_(static_cast<int>(in.points.size())),
      groups_(std::move(groups)) {
  const auto& p = world.params;
  const auto& m = world.los_model;
  const double r = m.los_range_m() * std::pow(10.0, -o.margin_db / 20.0);
  v_ = p.uav.max_speed_mps;
  eps_ = o.smoothing_m;
  hover_ = o.hover == "zf";
  for (const auto& g : groups_) {
    double b = 0;
    for (int k : g.gts) b = std::max(b, world.file_bits[k]);
    group_bits_.push_back(b);
  }
  bandwidth_hz_ = p.channel.bandwidth_hz;
  // gain(d2, true) * d2 is C_los; snr_scale * C_los / d^2 is rho1 with LoS.
  snr_c_los_ = m.snr_scale() * m.gain(1.0, true);
  n_t_ = m.antennas();
  lo_.resize(3 * n_);
  hi_.resize(3 * n_);
  for (int k = 0; k < n_; ++k) {
    lo_[3 * k] = lo_[3 * k + 1] = 0;
    hi_[3 * k] = hi_[3 * k + 1] = p.city.area_m;
    lo_[3 * k + 2] = p.uav.z_min_m;
    hi_[3 * k + 2] = p.uav.z_max_m;
  }
  for (int k = 0; k < n_; ++k)
    for (int j : in.gts[k]) cons_.push_back({k, j, r2.empty() ? r * r : r2[cons_.size()]});
  size_t kmax = 1;
  for (const auto& g : groups_) kmax = std::max(kmax, g.gts.size());
  h_.resize(kmax * n_t_);
  gram_.resize(kmax * kmax);
  linv_.resize(kmax * kmax);
  ginv_.resize(kmax * kmax);
  p_.resize(kmax * kmax);
  b_.resize(kmax * kmax);
  dlna_.resize(3 * kmax);
  dth_.resize(3 * kmax);
}

double Problem::flight_time(const double* x, double* grad) const {
  double t = 0;
  Vec3 prev = start_;
  for (int k = 0; k < n_; ++k) {
    const Vec3 q{x[3 * k], x[3 * k + 1], x[3 * k + 2]};
    const Vec3 d = q - prev;
    const double s = std::sqrt(dot(d, d) + eps_ * eps_);
    t += (s - eps_) / v_;
    if (grad) {
      const double c = 1.0 / (v_ * s);
      grad[3 * k] += c * d.x;
      grad[3 * k + 1] += c * d.y;
      grad[3 * k + 2] += c * d.z;
      if (k > 0) {
        grad[3 * k - 3] -= c * d.x;
        grad[3 * k - 2] -= c * d.y;
        grad[3 * k - 1] -= c * d.z;
      }
    }
    prev = q;
  }
  return t;
}

// The value follows channel::zf_group_snr step for step (the same channel::gram_cholesky,
// then trace(G^-1) = ||L^-1||_F^2), so it agrees with it to rounding. Gradient:
// with G = H H^H and T = trace(G^-1), dT = -trace(G^-2 dG) = -2 Re trace(H^H G^-2 dH). Row k of
// H is a_k exp(j pi m theta_k), so dH[k][m] = H[k][m] (d ln a_k + j pi m d theta_k) and
//   dT = -2 sum_k ( (G^-1)_kk d ln a_k - pi Im(S_k) d theta_k ),
//   S_k = sum_l (G^-2)_lk B_kl,  B_kl = sum_m m H[k][m] conj(H[l][m]).
double Problem::group_hover(int gi, const Vec3& q, double* grad3) const {
  const auto& g = groups_[gi].gts;
  const int K = static_cast<int>(g.size());
  const int N = n_t_;
  for (int k = 0; k < K; ++k) {
    const Vec3 w = gt(g[k]);
    const Vec3 diff = q - w;
    const double d2 = dot(diff, diff);
    const double d = std::sqrt(d2);
    const double theta = (w.x - q.x) / d;
    const double amp = std::sqrt(snr_c_los_ / d2);
    for (int m = 0; m < N; ++m) h_[k * N + m] = std::polar(amp, kPi * m * theta);
    if (grad3) {
      // ln a = const - ln d; theta = (w.x - x) / d.
      const double c3 = (w.x - q.x) / (d2 * d);
      dlna_[3 * k] = -diff.x / d2;
      dlna_[3 * k + 1] = -diff.y / d2;
      dlna_[3 * k + 2] = -diff.z / d2;
      dth_[3 * k] = -1.0 / d - c3 * diff.x;
      dth_[3 * k + 1] = -c3 * diff.y;
      dth_[3 * k + 2] = -c3 * diff.z;
    }
  }
  // Gram matrix and its Cholesky factor, as in zf_group_snr; singular: no finite hover time.
  if (!channel::gram_cholesky(h_.data(), K, N, gram_.data())) return kInf;
  // L^-1 (lower), column by column; T = ||L^-1||_F^2.
  double tr = 0;
  for (int c = 0; c < K; ++c)
    for (int i = 0; i < K; ++i) {
      if (i < c) {
        linv_[i * K + c] = 0;
        continue;
      }
      cd s = (i == c) ? cd(1.0) : cd(0.0);
      for (int p = c; p < i; ++p) s -= gram_[i * K + p] * linv_[p * K + c];
      linv_[i * K + c] = s / gram_[i * K + i].real();
      tr += std::norm(linv_[i * K + c]);
    }
  if (!(tr > 0) || !std::isfinite(tr)) return kInf;
  const double rho2 = K / tr;
  const double lg = std::log2(1 + rho2);
  const double c_bits = group_bits_[gi] / bandwidth_hz_;
  const double hover = c_bits / lg;
  if (!grad3) return hover;

  // G^-1 = L^-H L^-1: (G^-1)_ab = sum_i conj(Linv_ia) Linv_ib.
  for (int a = 0; a < K; ++a)
    for (int b = 0; b < K; ++b) {
      cd s = 0;
      for (int i = std::max(a, b); i < K; ++i) s += std::conj(linv_[i * K + a]) * linv_[i * K + b];
      ginv_[a * K + b] = s;
    }
  for (int a = 0; a < K; ++a)
    for (int b = 0; b < K; ++b) {
      cd s = 0;
      for (int i = 0; i < K; ++i) s += ginv_[a * K + i] * ginv_[i * K + b];
      p_[a * K + b] = s;
    }
  for (int k = 0; k < K; ++k)
    for (int l = 0; l < K; ++l) {
      cd s = 0;
      for (int m = 1; m < N; ++m)
        s += static_cast<double>(m) * h_[k * N + m] * std::conj(h_[l * N + m]);
      b_[k * K + l] = s;
    }
  double dt[3] = {0, 0, 0};
  for (int k = 0; k < K; ++k) {
    cd s = 0;
    for (int l = 0; l < K; ++l) s += p_[l * K + k] * b_[k * K + l];
    const double gkk = ginv_[k * K + k].real();
    for (int c = 0; c < 3; ++c)
      dt[c] += -2.0 * (gkk * dlna_[3 * k + c] - kPi * s.imag() * dth_[3 * k + c]);
  }
  // hover = c / log2(1 + K / T): d hover / dT = c K / (T^2 (1 + rho2) ln 2 log2(1 + rho2)^2).
  const double dh_dt = c_bits * K / (tr * tr * (1 + rho2) * std::numbers::ln2 * lg * lg);
  for (int c = 0; c < 3; ++c) grad3[c] = dh_dt * dt[c];
  return hover;
}

double Problem::objective(const double* x, double* grad) const {
  ++evaluations;
  if (grad) std::fill(grad, grad + num_vars(), 0.0);
  double f = flight_time(x, grad);
  if (!hover_) return f;
  for (int gi = 0; gi < static_cast<int>(groups_.size()); ++gi) {
    const int k = groups_[gi].point;
    const Vec3 q{x[3 * k], x[3 * k + 1], x[3 * k + 2]};
    double g3[3];
    const double h = group_hover(gi, q, grad ? g3 : nullptr);
    if (!std::isfinite(h)) return kInf;
    f += h;
    if (grad)
      for (int c = 0; c < 3; ++c) grad[3 * k + c] += g3[c];
  }
  return f;
}

void Problem::constraint_values(const double* x, double* c, double* jac) const {
  for (size_t j = 0; j < cons_.size(); ++j) {
    const int k = cons_[j].point;
    const Vec3 d = Vec3{x[3 * k], x[3 * k + 1], x[3 * k + 2]} - gt(cons_[j].gt);
    const double r2 = cons_[j].r2;
    c[j] = dot(d, d) / r2 - 1.0;
    if (jac) {
      jac[3 * j] = 2 * d.x / r2;
      jac[3 * j + 1] = 2 * d.y / r2;
      jac[3 * j + 2] = 2 * d.z / r2;
    }
  }
}

namespace {
// Position of entry (a, b), b <= a, in a packed lower triangle of 3 x 3.
int tri(int a, int b) { return a * (a + 1) / 2 + b; }
}  // namespace

void Problem::hessian_structure(int* row, int* col) const {
  for (int k = 0; k < n_; ++k)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b <= a; ++b) {
        row[6 * k + tri(a, b)] = 3 * k + a;
        col[6 * k + tri(a, b)] = 3 * k + b;
      }
  for (int k = 1; k < n_; ++k)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        row[6 * n_ + 9 * (k - 1) + 3 * a + b] = 3 * k + a;
        col[6 * n_ + 9 * (k - 1) + 3 * a + b] = 3 * (k - 1) + b;
      }
}

bool Problem::hessian_values(const double* x, double obj_factor, const double* lambda,
                             double* values) const {
  std::fill(values, values + hessian_nnz(), 0.0);
  auto diag = [&](int k, int a, int b, double v) {
    if (b <= a) values[6 * k + tri(a, b)] += v;  // the upper triangle is implied
  };
  // Legs: f = (s - eps) / v with s = sqrt(|d|^2 + eps^2), d = q_k - q_{k-1}:
  // d2f / dd2 = (I / s - d d^T / s^3) / v, with signs + + on the diagonal blocks, - across.
  Vec3 prev = start_;
  for (int k = 0; k < n_; ++k) {
    const Vec3 q{x[3 * k], x[3 * k + 1], x[3 * k + 2]};
    const Vec3 d = q - prev;
    const double s = std::sqrt(dot(d, d) + eps_ * eps_);
    const double dv[3] = {d.x, d.y, d.z};
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        const double h = obj_factor * ((a == b ? 1.0 / s : 0.0) - dv[a] * dv[b] / (s * s * s)) / v_;
        diag(k, a, b, h);
        if (k > 0) {
          diag(k - 1, a, b, h);
          values[6 * n_ + 9 * (k - 1) + 3 * a + b] -= h;
        }
      }
    prev = q;
  }
  // Range constraints: c = |q - w|^2 / r2 - 1 has Hessian 2 I / r2.
  for (size_t j = 0; j < cons_.size(); ++j)
    for (int a = 0; a < 3; ++a) diag(cons_[j].point, a, a, lambda[j] * 2 / cons_[j].r2);
  if (!hover_ || obj_factor == 0) return true;
  constexpr double kStep = 1e-3;
  for (int gi = 0; gi < static_cast<int>(groups_.size()); ++gi) {
    const int k = groups_[gi].point;
    const Vec3 q{x[3 * k], x[3 * k + 1], x[3 * k + 2]};
    double jac[3][3];  // jac[c][a] = d grad_a / d q_c
    for (int c = 0; c < 3; ++c) {
      Vec3 qp = q, qm = q;
      (c == 0 ? qp.x : c == 1 ? qp.y : qp.z) += kStep;
      (c == 0 ? qm.x : c == 1 ? qm.y : qm.z) -= kStep;
      double gp[3], gm[3];
      if (!std::isfinite(group_hover(gi, qp, gp)) || !std::isfinite(group_hover(gi, qm, gm)))
        return false;
      for (int a = 0; a < 3; ++a) jac[c][a] = (gp[a] - gm[a]) / (2 * kStep);
    }
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b <= a; ++b) diag(k, a, b, obj_factor * 0.5 * (jac[a][b] + jac[b][a]));
  }
  return true;
}

}  // namespace tdctm::refine::detail
