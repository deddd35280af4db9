#include "tdctm/env/env.hpp"

#include "tdctm/scenario/world_files.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "tdctm/util/rng.hpp"

namespace tdctm::env {

namespace {
constexpr double kTwoPi = 2 * std::numbers::pi;
constexpr std::uint64_t kStreamStart = 3;
}  // namespace

Realization make_realization(const scenario::Params& p, const city::City& c, int index) {
  Realization r;
  r.index = index;
  const auto idx = static_cast<std::uint64_t>(index);
  r.fading_seed = util::hash_draw(p.mission.seed, idx, 12);
  util::Rng rng(util::hash_draw(p.mission.seed, idx, 11), kStreamStart);
  const double D = p.city.area_m;
  for (int tries = 0;; ++tries) {
    r.start = {rng.uniform() * D, rng.uniform() * D, rng.uniform(p.uav.z_min_m, p.uav.z_max_m)};
    if (!c.inside_building(r.start)) break;
    if (tries > 100000) throw std::runtime_error("no start position outside the buildings");
  }
  return r;
}

Env::Env(const scenario::Params& p, const city::City& city, const channel::ChannelModel& model)
    : p_(&p),
      city_(&city),
      model_(&model),
      k_(city.gt_count()),
      served_(k_),
      broadcast_(k_),
      woken_(k_),
      woken_rho1_(k_),
      woken_gain_(k_),
      obs_(2 * k_ + 4),
      ws_(k_, p.channel.antennas),
      bits_(scenario::gt_file_bits(p, k_)) {}

bool Env::admissible(const Vec3& q) const {
  const double D = p_->city.area_m;
  if (!(q.x >= 0 && q.x <= D && q.y >= 0 && q.y <= D && q.z >= p_->uav.z_min_m &&
        q.z <= p_->uav.z_max_m))
    return false;
  return !city_->inside_building(q);
}

bool Env::admissible_move(const Vec3& from, const Vec3& to) const {
  return admissible(to) && city_->los(from, to);
}

void Env::reset(const Realization& r) {
  real_ = r;
  q_ = r.start;
  n_ = 0;
  zeta_ = 0;
  done_ = false;
  served_count_ = 0;
  last_service_n_ = 0;
  std::fill(served_.begin(), served_.end(), 0);
  std::fill(broadcast_.begin(), broadcast_.end(), 0);  // no broadcast before step 1
  info_ = StepInfo{};
  info_.position = q_;
  metrics_ = Metrics{};
  write_observation();
}

void Env::reset(const Realization& r, std::span<const unsigned char> served, int n_done) {
  if (static_cast<int>(served.size()) != k_)
    throw std::invalid_argument("Env::reset: " + std::to_string(served.size()) +
                                " served flags for " + std::to_string(k_) + " GTs");
  if (n_done < 0 || n_done >= p_->mission.max_steps)
    throw std::invalid_argument("Env::reset: steps done = " + std::to_string(n_done) +
                                ", allowed [0, " + std::to_string(p_->mission.max_steps) + ")");
  reset(r);
  n_ = n_done;
  for (int k = 0; k < k_; ++k) served_[k] = served[k] != 0;
  served_count_ = static_cast<int>(std::count(served_.begin(), served_.end(), 1));
  done_ = served_count_ == k_;
  write_observation();
}

void Env::follow(const Env& truth) {
  if (truth.k_ != k_)
    throw std::invalid_argument("Env::follow: " + std::to_string(truth.k_) + " GTs in the truth, " +
                                std::to_string(k_) + " here");
  real_ = truth.real_;
  q_ = truth.q_;
  n_ = truth.n_;
  zeta_ = truth.zeta_;
  done_ = truth.done_;
  served_count_ = truth.served_count_;
  last_service_n_ = truth.last_service_n_;
  served_ = truth.served_;
  broadcast_ = truth.broadcast_;
  woken_ = truth.woken_;
  info_ = truth.info_;
  info_.woken = std::span<const int>(woken_.data(), std::min(woken_.size(), truth.info_.woken.size()));
  metrics_ = truth.metrics_;
  write_observation();
}

void Env::write_observation() {
  for (int k = 0; k < k_; ++k) {
    obs_[k] = broadcast_[k];
    obs_[k_ + k] = served_[k];
  }
  obs_[2 * k_] = static_cast<float>(q_.x / p_->city.area_m);
  obs_[2 * k_ + 1] = static_cast<float>(q_.y / p_->city.area_m);
  obs_[2 * k_ + 2] = static_cast<float>(q_.z / p_->uav.z_max_m);
  obs_[2 * k_ + 3] = static_cast<float>(std::clamp(zeta_ / (k_ * p_->mission.kappa_cov),
                                                   -kZetaFeatureMax, kZetaFeatureMax));
}

const StepInfo& Env::step(const Action& a) {
  if (!std::isfinite(a.v) || !std::isfinite(a.phi) || !std::isfinite(a.theta))
    throw std::invalid_argument("action (v, phi, theta) = (" + std::to_string(a.v) + ", " +
                                std::to_string(a.phi) + ", " + std::to_string(a.theta) +
                                "): every component must be a finite number");
  if (done_) throw std::logic_error("step() called on a finished episode; call reset()");
  const auto& u = p_->uav;
  const auto& ms = p_->mission;
  const double v = std::clamp(a.v, 0.0, u.max_speed_mps);
  const double phi = std::clamp(a.phi, 0.0, std::numbers::pi);
  const double theta = a.theta - kTwoPi * std::floor(a.theta / kTwoPi);
  const double m = u.flight_time_s * v;
  const double sp = std::sin(phi);
  const Vec3 next{q_.x + m * sp * std::cos(theta), q_.y + m * sp * std::sin(theta),
                  q_.z + m * std::cos(phi)};
  ++n_;
  info_.n = n_;
  info_.moved = admissible_move(q_, next);
  double moved_m = 0, dz = 0;
  if (info_.moved) {
    moved_m = std::hypot(next.x - q_.x, next.y - q_.y);  // horizontal, for Zeng's level flight
    dz = next.z - q_.z;
    metrics_.flight_distance_m += dist(q_, next);
    q_ = next;
  } else {
    ++metrics_.violations;
  }
  info_.position = q_;

  // Broadcast to every GT (b_k enters the state); the woken set is the unserved ones.
  const auto n = static_cast<std::uint64_t>(n_);
  int woken = 0;
  const std::uint64_t key = channel::ChannelModel::step_key(real_.fading_seed, n);
  for (int k = 0; k < k_; ++k) {
    double g = 0;
    const auto b = model_->broadcast_keyed(q_, k, key, &g);
    broadcast_[k] = b.wakes;
    if (b.wakes && !served_[k]) {
      woken_[woken] = k;
      woken_rho1_[woken] = b.rho1;
      woken_gain_[woken] = g;
      ++woken;
    }
  }
  const auto sr = channel::serve(*model_, ws_, q_, woken_.data(), woken_rho1_.data(),
                                 woken_gain_.data(), woken, real_.fading_seed, n,
                                 bits_.data(), p_->channel.bandwidth_hz);
  // Numerical guard: a lone woken GT always has a finite hover time (its rho2 >= rho1 >=
  // rho_th > 0), so a non-finite one means a broken channel (a zero or NaN row); it must not
  // become an infinite mission time.
  if (!std::isfinite(sr.hover_s)) {
    done_ = true;
    throw std::runtime_error("step " + std::to_string(n_) + ": the hover time is " +
                             std::to_string(sr.hover_s) + " (a woken GT without a usable "
                             "channel); the episode is stopped");
  }
  for (int i = 0; i < woken; ++i) served_[woken_[i]] = 1;
  served_count_ += woken;
  if (woken > 0) last_service_n_ = n_;
  info_.woken = std::span<const int>(woken_.data(), woken);
  info_.groups = sr.groups;
  info_.hover_s = sr.hover_s;
  info_.duration_s = u.flight_time_s + sr.hover_s;
  info_.energy_j = step_energy_j(p_->energy, moved_m, dz, u.flight_time_s, sr.hover_s);

  const double kappa_dis = woken > 0 ? sr.hover_s : ms.kappa_dis;
  zeta_ += woken * ms.kappa_cov - kappa_dis - (info_.moved ? 0.0 : ms.boundary_penalty);
  info_.zeta = zeta_;
  info_.reward = pheromone_reward(zeta_, k_, ms.kappa_cov);
  info_.success = served_count_ == k_;
  if (info_.success && woken > 0) info_.reward += ms.max_steps - n_;
  info_.done = info_.success || n_ >= ms.max_steps;
  done_ = info_.done;

  ++metrics_.steps;
  metrics_.mission_time_s += info_.duration_s;
  metrics_.hover_time_s += sr.hover_s;
  metrics_.energy_j += info_.energy_j;
  metrics_.served = served_count_;
  metrics_.success = info_.success;
  write_observation();
  return info_;
}

double propulsion_power_w(const scenario::EnergyParams& e, double v) {
  const double v2 = v * v, v0sq = e.induced_velocity_mps * e.induced_velocity_mps;
  const double blade = e.blade_power_w * (1 + 3 * v2 / (e.tip_speed_mps * e.tip_speed_mps));
  const double induced =
      e.induced_power_w * std::sqrt(std::sqrt(1 + v2 * v2 / (4 * v0sq * v0sq)) - v2 / (2 * v0sq));
  const double parasite =
      0.5 * e.fuselage_drag_ratio * e.air_density * e.rotor_solidity * e.rotor_area_m2 * v2 * v;
  return blade + induced + parasite;
}

double step_energy_j(const scenario::EnergyParams& e, double horizontal_m, double dz_m,
                     double flight_time_s, double hover_s) {
  // P(0) = P0 + Pi exactly (eq. (12) at V = 0): no need to evaluate it every step.
  return propulsion_power_w(e, horizontal_m / flight_time_s) * flight_time_s +
         (e.blade_power_w + e.induced_power_w) * hover_s + e.weight_n * std::max(0.0, dz_m);
}

double pheromone_reward(double zeta, int k, double kappa_cov) {
  // r = 2 / (1 + exp(-zeta / (K kappa_cov))) - 1 = tanh(zeta / (2 K kappa_cov)): no exp to
  // overflow, and tanh(+-inf) = +-1.
  return std::tanh(zeta / (2.0 * k * kappa_cov));
}

RolloutResult rollout(Env& env, const Realization& r, const Policy& policy) {
  RolloutResult out;
  env.reset(r);
  out.trajectory.reserve(env.params().mission.max_steps + 1);
  out.trajectory.push_back({0, env.position(), 0, 0.0, 0.0, {}});
  while (!env.done()) {
    const auto& s = env.step(policy(env));
    out.trajectory.push_back(
        {s.n, s.position, env.served_count(), s.hover_s, env.metrics().mission_time_s,
         std::vector<int>(s.woken.begin(), s.woken.end()), env.metrics().energy_j});
  }
  out.metrics = env.metrics();
  return out;
}

}  // namespace tdctm::env
