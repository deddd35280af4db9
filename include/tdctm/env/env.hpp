// The mission MDP of docs/model.md section 6: reset(realization), step(action), the state vector, the
// reward and the facts of each step; and a rollout that plays a policy to the end.
// Model / workspace split: the Params, City and ChannelModel are shared read-only; an Env is
// one thread's workspace, and a step allocates nothing.
#pragma once
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "tdctm/channel/channel.hpp"
#include "tdctm/city/city.hpp"
#include "tdctm/scenario/params.hpp"

namespace tdctm::env {

// v in m/s, phi (pitch from +z) and theta (heading from +x) in radians.
struct Action {
  double v = 0, phi = 0, theta = 0;
};

// One realization of a scenario: the UAV's start and the fading seed (docs/model.md section 3 and 8).
struct Realization {
  int index = 0;
  Vec3 start;
  std::uint64_t fading_seed = 0;
};
// Realization `index` of the scenario: a pure function of (mission.seed, index).
Realization make_realization(const scenario::Params& p, const city::City& c, int index);

struct StepInfo {
  int n = 0;               // step index, from 1
  Vec3 position;           // after the move (or where the UAV stayed)
  bool moved = true;       // false exactly when the move was cancelled (a violation)
  std::span<const int> woken;  // GTs served in this step, by index
  int groups = 0;          // zero-forcing groups used
  double hover_s = 0;
  double duration_s = 0;   // delta_ft + hover
  double energy_j = 0;     // propulsion energy of the step (scenario::EnergyParams)
  double zeta = 0;
  double reward = 0;
  bool done = false;
  bool success = false;
};

struct Metrics {
  bool success = false;
  double mission_time_s = 0;
  int steps = 0;
  double flight_distance_m = 0;
  double hover_time_s = 0;
  int served = 0;
  int violations = 0;
  double energy_j = 0;  // propulsion energy, the sum over the steps
};

// Propulsion power (W) at horizontal speed v (m/s), Zeng et al. 2019 eq. (12).
double propulsion_power_w(const scenario::EnergyParams& e, double v);
// Energy (J) of one step: level flight at the step's horizontal speed (horizontal distance /
// delta_ft) for delta_ft, then hovering (speed 0) for the hover time, plus W max(dz, 0) for a
// climb (the vertical part of a step is priced as potential energy, none recovered downwards).
double step_energy_j(const scenario::EnergyParams& e, double horizontal_m, double dz_m,
                     double flight_time_s, double hover_s);

// The reward of docs/model.md section 6 without the completion bonus: 2 / (1 + exp(-zeta / (K kappa_cov))) - 1,
// computed as tanh(zeta / (2 K kappa_cov)); finite (in [-1, 1]) for every zeta but NaN.
double pheromone_reward(double zeta, int k, double kappa_cov);

// Bound of the state's zeta feature (never reached with sane parameters: 200 steps lose at
// most a few thousand pheromone units against K kappa_cov >= 10).
inline constexpr double kZetaFeatureMax = 1e6;

class Env {
 public:
  Env(const scenario::Params& p, const city::City& city, const channel::ChannelModel& model);

  void reset(const Realization& r);
  // A mission resumed part-way, for planners' models (a replanning planner predicts the rest
  // of a mission from where the UAV is): as reset(r), then the GTs with served[k] != 0 are
  // served already and the next step is step n_done + 1 (so N_max still ends the episode).
  // Metrics, the pheromone and the last service step count from here (0). Throws
  // std::invalid_argument if served has not one entry per GT or n_done is outside
  // [0, N_max).
  void reset(const Realization& r, std::span<const unsigned char> served, int n_done);
  // What a UAV in the truth observes, copied into this environment of a believed world
  // (docs/model.md section 10): its realization, position and step index, which GTs have
  // been broadcast to, woken and served, the pheromone, the last step's outcome and the
  // mission's metrics so far. Nothing of the truth's city, GT positions or channel is copied:
  // a policy given this environment reads its map and GTs from the belief. Throws
  // std::invalid_argument when the GT counts differ.
  void follow(const Env& truth);
  // Plays one step. The move is cancelled (a violation) unless admissible_move(position,
  // landing point) holds. v and phi are clipped into range, theta taken modulo 2 pi; a NaN or
  // infinite component throws std::invalid_argument (a caller error) and changes nothing. A
  // non-finite hover time (a woken GT without a usable channel) throws std::runtime_error
  // and ends the episode.
  const StepInfo& step(const Action& a);

  // State of docs/model.md section 6: [b_1..b_K, c_1..c_K, x/D, y/D, z/z_max, zeta/(K kappa_cov)], the last
  // clamped to +-kZetaFeatureMax so that it stays a finite float whatever zeta does.
  std::span<const float> observation() const { return obs_; }
  int state_dim() const { return 2 * k_ + 4; }

  const scenario::Params& params() const { return *p_; }
  const city::City& city() const { return *city_; }
  const channel::ChannelModel& model() const { return *model_; }
  const Realization& realization() const { return real_; }
  Vec3 position() const { return q_; }
  bool served(int k) const { return served_[k] != 0; }
  int served_count() const { return served_count_; }
  int gt_count() const { return k_; }
  int step_index() const { return n_; }
  // The step of the most recent service (a step that woke a GT); 0 before any.
  int last_service_step() const { return last_service_n_; }
  double zeta() const { return zeta_; }
  bool done() const { return done_; }
  const Metrics& metrics() const { return metrics_; }
  const StepInfo& last_step() const { return info_; }

  // Whether q lies in the flight box and outside every building.
  bool admissible(const Vec3& q) const;
  // Whether the straight flight from `from` (admissible) to `to` is allowed: `to` is
  // admissible and the closed segment between them meets no building box. (docs/model.md section 6 checks only
  // the landing point; a 50 m step can then jump across a 46 m wide building. README, "Model
  // decisions beyond docs/model.md".) Only where roofs reach the flight band does the segment part
  // cost anything: City::los stops at once on a segment above the tallest roof.
  bool admissible_move(const Vec3& from, const Vec3& to) const;

 private:
  void write_observation();

  const scenario::Params* p_;
  const city::City* city_;
  const channel::ChannelModel* model_;
  int k_;
  Realization real_;
  Vec3 q_;
  int n_ = 0;
  double zeta_ = 0;
  bool done_ = false;
  int served_count_ = 0;
  int last_service_n_ = 0;
  std::vector<unsigned char> served_, broadcast_;
  std::vector<int> woken_;
  std::vector<double> woken_rho1_, woken_gain_;
  std::vector<float> obs_;
  channel::ServiceWorkspace ws_;
  std::vector<double> bits_;  // D_k of each GT
  StepInfo info_;
  Metrics metrics_;
};

// A policy maps the environment's current state (observation, position, served flags) to an
// action.
using Policy = std::function<Action(const Env&)>;

struct TrajectoryPoint {
  int n = 0;
  Vec3 position;
  int served = 0;  // GTs served so far
  double hover_s = 0;
  double time_s = 0;  // mission time so far
  std::vector<int> woken;  // GTs served in this step, by index
  double energy_j = 0;     // propulsion energy so far
};

struct RolloutResult {
  Metrics metrics;
  std::vector<TrajectoryPoint> trajectory;  // from n = 0 (the start)
};

// Plays `policy` from the realization's start to the end of the episode.
RolloutResult rollout(Env& env, const Realization& r, const Policy& policy);

}  // namespace tdctm::env
