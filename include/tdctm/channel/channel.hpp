// The channel and the service of one step (docs/model.md sections 4 and 5): path loss, Rician fading
// drawn by a counter-based generator, broadcast wake-up, greedy zero-forcing groups, rates
// and hover time. The model is immutable; the workspace holds every buffer of a step.
#pragma once
#include <cmath>
#include <complex>
#include <cstdint>
#include <vector>

#include "tdctm/city/city.hpp"
#include "tdctm/scenario/params.hpp"

namespace tdctm::channel {

using cd = std::complex<double>;

// Free-space path loss plus excess loss, in dB (docs/model.md section 4).
double pathloss_db(double distance_m, double carrier_hz, double eta_db);

class ChannelModel {
 public:
  ChannelModel(const scenario::Params& p, const city::City& city);

  const city::City& city() const { return *city_; }
  scenario::Fading fading() const { return fading_; }
  int antennas() const { return n_t_; }
  double tx_power_w() const { return p_w_; }
  double noise_w() const { return noise_w_; }
  double threshold() const { return th_; }  // rho_th, linear

  // Linear power gain 10^(-PL/10) at squared distance d2 (LoS or not).
  double gain(double d2, bool los) const { return (los ? c_los_ : c_nlos_) / d2; }
  // Element m of the Rayleigh part g~_k of GT k at step n: CN(0, 1), a pure function of
  // (fading seed, n, k, m). Its squared modulus is -ln(u1) exactly (Box-Muller in polar form).
  static cd scatter(std::uint64_t fading_seed, std::uint64_t n, int k, int m);
  // The counter-based bits behind it: a key per (seed, step), then 64 bits per (k, j), where
  // j = 2m gives u1 (the radius) and j = 2m + 1 gives u2 (the phase) of element m.
  static std::uint64_t step_key(std::uint64_t fading_seed, std::uint64_t n);
  static std::uint64_t element_bits(std::uint64_t key, int k, int j);
  // Element m of g_k (rician: sqrt(G/(G+1)) a_k[m] + sqrt(1/(G+1)) g~_k[m]; los_only: a_k[m]).
  cd fading_element(std::uint64_t fading_seed, std::uint64_t n, int k, int m,
                    double theta) const;

  // Broadcast SNR rho1 of GT k from q at step n, and whether it wakes (rho1 >= rho_th). The
  // line-of-sight query is skipped when the GT cannot wake even with line of sight.
  struct Broadcast {
    bool wakes;
    double rho1;  // 0 when decided without computing it
  };
  // (snr_gain, when given, receives P/sigma^2 * 10^(-PL/10) of the link when rho1 is computed.)
  Broadcast broadcast(const Vec3& q, int k, std::uint64_t fading_seed, std::uint64_t n,
                      double* snr_gain = nullptr) const;
  // The same with the step's key (step_key(fading_seed, n)) computed once for all GTs.
  Broadcast broadcast_keyed(const Vec3& q, int k, std::uint64_t key,
                            double* snr_gain = nullptr) const;
  // rho1 in the los_only mode with an explicit LoS flag (tdctm inspect, planners).
  double rho1_los_only(const Vec3& q, int k, bool los) const;

  // Distance (m) within which a GT with line of sight wakes in the los_only mode:
  // sqrt(P/sigma^2 * 10^(-(FSPL(1 m) + eta_LoS)/10) / rho_th).
  double los_range_m() const { return std::sqrt(snr_scale_ * c_los_ / th_); }
  // Squared distance beyond which no GT can wake, whatever the fading draw (the largest
  // |g_k[0]|^2 that 53-bit uniforms can produce) and with line of sight.
  double wake_d2_max() const { return wake_d2_max_; }

 private:
  const city::City* city_;
  scenario::Fading fading_;
  int n_t_;
  double c_los_, c_nlos_;  // gain * d^2
  double p_w_, noise_w_, th_;
  double ric_los_, ric_scatter_;  // sqrt(G/(G+1)), sqrt(1/(G+1))
  double wake_d2_max_;
  double u1_bin_scale_ = 0;
  std::vector<double> u1_max_;
  double snr_scale_;  // P / sigma^2
 public:
  double snr_scale() const { return snr_scale_; }
};

// Per-thread buffers for the service of one step (no allocation per step).
struct ServiceWorkspace {
  explicit ServiceWorkspace(int gts = 0, int antennas = 1);
  std::vector<cd> h;         // woken GTs' channels, row-major (GT, antenna), scaled by sqrt(P/sigma^2)
  std::vector<int> order;    // woken GTs by decreasing rho1
  std::vector<double> rho1;  // of the woken GTs
  std::vector<int> group_of; // group index of each woken GT (position in order)
  std::vector<int> members;  // group g's members at [g * N_t, g * N_t + size)
  std::vector<int> sizes;
  std::vector<double> hover;  // hover time of each group
  std::vector<double> bits;   // largest file size D_k among each group's members
  std::vector<cd> cand;       // rows of a candidate group, N_t x N_t
  std::vector<cd> gram, linv; // N_t x N_t scratch
  int antennas = 1;
};

struct ServiceResult {
  int groups = 0;
  double hover_s = 0;
};

// Serves the woken GTs (indices gts[0..count), with broadcast SNRs rho1[] and SNR gains
// snr_gain[] = P/sigma^2 * 10^(-PL/10)) from q at step n:
// groups them greedily by docs/model.md section 5.3, zero-forces each group, and returns the groups and the
// total hover time. Every woken GT is served (a lone GT always has a finite hover time).
// file_bits[k] is GT k's file size D_k (indexed by GT, not by position in gts): zero-forcing
// gives every member of a group the same rho2, so a group's hover time max_k D_k / R_k is its
// largest file over their common rate.
ServiceResult serve(const ChannelModel& m, ServiceWorkspace& ws, const Vec3& q, const int* gts,
                    const double* rho1, const double* snr_gain, int count, std::uint64_t fading_seed, std::uint64_t n,
                    const double* file_bits, double bandwidth_hz);

// G = H H^H (k x k, Hermitian) of the channel rows H (k x N_t, row-major), factored in place
// into its Cholesky factor G = L L^H: L is left in gram's lower triangle (row-major, k x k),
// with a real diagonal. False when G is numerically singular (a pivot at or below 1e-12 of
// the largest diagonal) or not finite; gram then holds no usable factor.
bool gram_cholesky(const cd* h, int k, int n_t, cd* gram);

// rho2 of a zero-forcing group with channel rows H (k x N_t, row-major, already scaled by
// sqrt(P/sigma^2)): K_g / trace((H H^H)^-1); 0 when H H^H is singular. (docs/model.md section 5.4: the paper's
// normalisation gives every stream rho2 = P xi^2 / sigma^2 = this.)
double zf_group_snr(const cd* h, int k, int n_t, cd* gram, cd* linv);

// The full zero-forcing precoder W = xi H^H (H H^H)^-1 (N_t x k, column-major), for tests.
std::vector<cd> zf_precoder(const std::vector<cd>& h_rows, int k, int n_t);

}  // namespace tdctm::channel
