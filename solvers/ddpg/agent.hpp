// The off-policy actor-critic learners on the hand-written network module in nn.hpp: DDPG
// (Lillicrap et al. 2016; Algorithm 1 of the paper, docs/model.md section 7), TD3 (Fujimoto et
// al. 2018) and SAC (Haarnoja et al. 2018, with automatic entropy tuning). They share the
// replay, the networks, the checkpoints and the actor files (agent.cpp); each algorithm's
// update is its own file (ddpg_td3.cpp: DDPG and TD3, which extends it; sac.cpp: SAC). No
// environment code: the caller acts, stores transitions and calls update() once per
// environment step.
#pragma once

#include <array>
#include <cstdint>
#include <iosfwd>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "ddpg/nn.hpp"
#include "ddpg/replay.hpp"
#include "tdctm/util/rng.hpp"

namespace tdctm::ddpg {

enum class Variant {
  kDdpg,  // one critic; critic step, actor step and soft target update every update
  kTd3,   // twin critics (min target), target policy smoothing, delayed actor and targets
  kSac,   // a squashed Gaussian actor, twin critics (min target) with the entropy term, a
          // temperature alpha tuned towards a target entropy; every update steps all three
};
const char* to_string(Variant v);

struct AgentOptions {
  // Length of the state vector (84 for K = 40 ground terminals). Must be set.
  Index state_dim = 0;
  // Length of the action vector; actions live in [-1, 1]^action_dim.
  Index action_dim = 3;
  // Hidden layer widths of both actor and critic (ReLU). Wider fits more, costs quadratically.
  std::vector<Index> hidden = {200, 200};
  // Transitions per update. Larger batches give smoother gradients and better GEMM efficiency
  // but cost proportionally more per update.
  Index batch_size = 256;
  // Discount factor of the Bellman target.
  float gamma = 0.99f;
  // Polyak factor of the soft target update; smaller is more stable and slower to track.
  float tau = 0.005f;
  // Adam learning rates (the paper gives none; these are the usual DDPG values).
  double actor_lr = 1e-4;
  double critic_lr = 1e-3;
  // Replay capacity in transitions; memory is about 4 * (2 state_dim + action_dim + 2) bytes
  // per transition (87 MB for state_dim 84 and the default 125000), allocated up front.
  Index replay_capacity = 125000;
  // Updates start once the buffer holds MORE than this many transitions.
  Index warmup = 2000;
  Variant variant = Variant::kDdpg;
  // TD3 only: target policy smoothing noise (std, and clip of the noise), and the number of
  // critic updates per actor and target update.
  float target_noise_std = 0.2f;
  float target_noise_clip = 0.5f;
  int policy_delay = 2;
  // SAC only: the temperature alpha at the start, the Adam learning rate of log alpha, and the
  // target entropy (NaN: -action_dim, Haarnoja et al.'s heuristic).
  double init_alpha = 1.0;
  double alpha_lr = 3e-4;
  double target_entropy = std::numeric_limits<double>::quiet_NaN();
  // Last layers of actor and critic start uniform in +-final_layer_init (DDPG's 3e-3, so the
  // first policy is near u = 0: half speed, level flight, and the first Q near 0); 0 gives
  // them the fan-in bound of the other layers.
  double final_layer_init = 3e-3;
  // Exploration noise per action component, as a factor on noise_std (empty: 1 for all).
  std::vector<float> noise_scale;
  // Seed of every random draw of the agent (initialisation, sampling, noise).
  std::uint64_t seed = 0;

  // True if usable; otherwise false with a message naming the field, its value and the bound.
  bool is_valid(std::string* error) const;
};

// Critic regression for one batch: L = mean((Q(x) - y)^2), x = [s; a] (critic_in, one column per
// sample), y the targets (1 x batch). Leaves dL/dtheta in ws.grads(); dq is 1 x batch scratch.
float critic_loss_and_grad(const Mlp& critic, MlpWorkspace& ws, const ConstMatrixRef& critic_in,
                           const ConstMatrixRef& y, Matrix& dq);

// Actor objective for one batch: L = -mean Q(s, mu(s)). The top actor.in_dim() rows of
// critic_in hold s; its bottom rows are overwritten with mu(s). Leaves dL/dphi in
// actor_ws.grads() (back through the critic to its action inputs, then through the actor); the
// critic's own parameter gradients are not computed. dq is 1 x batch scratch.
float actor_loss_and_grad(const Mlp& actor, MlpWorkspace& actor_ws, const Mlp& critic,
                          MlpWorkspace& critic_ws, MatrixRef critic_in, Matrix& dq);

// TD3's target policy smoothing: out = clip(a_next + clip(N(0, (s_i sigma)^2), -s_i clip,
// s_i clip), -1, 1) per output i, with s_i = noise_scale[i] (1 where absent), the scale of
// that output's exploration noise. out may alias a block of another matrix.
void smooth_target_actions(const Matrix& a_next, const std::vector<float>& noise_scale,
                           float sigma, float clip, util::Rng& rng, MatrixRef out);

// SAC's squashed Gaussian policy (as CleanRL writes it). The actor's output holds, per sample,
// action_dim means m, then action_dim raw values r whose log standard deviations are
// l = kSacLogStdMin + (kSacLogStdMax - kSacLogStdMin) (tanh r + 1) / 2. A sample is
// a = tanh(m + exp(l) eps) for standard normal eps, and its log density (of a on (-1, 1)^n)
//   log pi = sum_i [ -eps_i^2 / 2 - l_i - log(2 pi) / 2 - log(1 - a_i^2 + kSacSquashEps) ].
inline constexpr float kSacLogStdMin = -5.0f, kSacLogStdMax = 2.0f, kSacSquashEps = 1e-6f;
// out: 2 action_dim x batch (the actor's output); eps: action_dim x batch. Writes a and log pi
// (1 x batch).
void sac_sample(const ConstMatrixRef& out, const ConstMatrixRef& eps, MatrixRef a, MatrixRef logp);
// The gradient with respect to the actor's output of a loss L(a, log pi) with the sample's
// noise eps held fixed (the reparameterisation): from da = dL/da (action_dim x batch) and
// dlogp = dL/dlog pi (1 x batch) into dout (2 action_dim x batch).
void sac_sample_backward(const ConstMatrixRef& out, const ConstMatrixRef& eps,
                         const ConstMatrixRef& a, const ConstMatrixRef& da,
                         const ConstMatrixRef& dlogp, MatrixRef dout);
// The deterministic action of an actor's output y (one sample): y itself for an actor whose
// last layer is tanh (DDPG, TD3), tanh of the means for SAC's Gaussian head (the last layer is
// linear, and out_dim / 2 actions). Writes action_dim(actor) floats.
void deterministic_action(const Mlp& actor, const float* y, float* u);
inline Index action_dim_of(const Mlp& actor) {
  return actor.activations().back() == Activation::kTanh ? actor.out_dim() : actor.out_dim() / 2;
}

// One agent is used by one thread at a time (its networks share one GEMM scratch). With OpenMP
// its matrix products use Eigen::nbThreads() threads; results do not depend on that number.
class DdpgAgent {
 public:
  // Builds the networks (targets as copies), optimisers, replay buffer and every buffer of the
  // update. Throws std::invalid_argument if !options.is_valid().
  explicit DdpgAgent(const AgentOptions& options);
  DdpgAgent(const DdpgAgent&) = delete;  // would share the scratch; save()/load() to clone
  DdpgAgent& operator=(const DdpgAgent&) = delete;
  DdpgAgent(DdpgAgent&&) = default;
  DdpgAgent& operator=(DdpgAgent&&) = default;

  // Deterministic policy mu(state): state_dim floats in, action_dim floats in [-1, 1] out.
  void act(const float* state, float* action_out);
  // mu(state) + N(0, noise_std^2) per component, clipped to [-1, 1] (the agent's noise stream).
  void act_explore(const float* state, float noise_std, float* action_out);
  // action += N(0, (noise_scale_i noise_std)^2) per component, clipped to [-1, 1].
  void add_noise(float noise_std, float* action);
  // Adds a transition. done: next_state is a true terminal (mission complete), after which the
  // target does not bootstrap; a time-limit truncation is NOT done.
  void store(const float* state, const float* action, float reward, const float* next_state,
             bool done);
  // True once the buffer holds more than options().warmup transitions.
  bool ready() const;
  // If ready(): samples a batch, takes one critic step (both critics for TD3) towards
  // y = r + gamma (1 - done) Q'(s', mu'(s')), then (every update for DDPG, every
  // policy_delay-th for TD3) one actor step on -Q(s, mu(s)) and a soft update of all targets.
  // SAC: both critics towards y = r + gamma (1 - done) (min_i Q'_i(s', a') - alpha log pi(a'|s'))
  // with a' ~ pi(s'), one actor step on mean(alpha log pi(a|s) - min_i Q_i(s, a)) with
  // a ~ pi(s) reparameterised, one step of log alpha on -mean(log alpha (log pi + H)) (H the
  // target entropy), and a soft update of the target critics (SAC has no target actor; the
  // agent's target actor stays a copy of the initial one and is unused).
  // Returns whether it updated. Allocates nothing.
  bool update();

  // Critic loss of the last update (for TD3 the sum over both critics) and the last actor loss
  // (-mean Q); NaN before the first.
  float last_critic_loss() const { return last_critic_loss_; }
  float last_actor_loss() const { return last_actor_loss_; }
  // SAC's temperature alpha = exp(log alpha) (0 for DDPG and TD3).
  double alpha() const;
  std::int64_t num_updates() const { return updates_; }
  std::int64_t num_actor_updates() const { return actor_updates_; }
  // Floating-point operations of the matrix products of one update (averaged over the TD3
  // policy-delay cycle); element-wise work is not counted.
  double flops_per_update() const;

  // The complete training state (networks, targets, Adam moments and step counts, replay
  // contents and position, random streams, counters) in a checksummed binary format; load()
  // continues bit-for-bit. Hyperparameters that do not change shapes (gamma, tau, learning rates,
  // warm-up, noise) are not stored: they are this agent's options. load() throws
  // std::runtime_error, leaving the agent unchanged, if the stream is truncated, corrupted, of
  // another format version, or of other dimensions (state_dim, action_dim, hidden, variant,
  // batch_size, replay_capacity).
  void save(std::ostream& out) const;
  void load(std::istream& in);
  // The actor's parameters alone (same header scheme, its own magic). load_actor() also sets the
  // target actor to the loaded actor, as at construction.
  void save_actor(std::ostream& out) const;
  // The same file with other actor parameters (of this actor's shape), e.g. a kept snapshot.
  void save_actor_params(std::ostream& out, const Vector& params) const;
  void load_actor(std::istream& in);

  const AgentOptions& options() const { return options_; }
  int num_critics() const { return options_.variant == Variant::kDdpg ? 1 : 2; }
  const Mlp& actor() const { return actor_; }
  const Mlp& target_actor() const { return target_actor_; }
  const Mlp& critic(int i = 0) const { return critics_[i]; }
  const Mlp& target_critic(int i = 0) const { return target_critics_[i]; }
  const Adam& actor_optimizer() const { return actor_opt_; }
  const Adam& critic_optimizer(int i = 0) const { return critic_opts_[i]; }
  const ReplayBuffer& replay() const { return replay_; }
  // Stream of replay sampling and TD3 target noise, and stream of exploration noise.
  const util::Rng& update_rng() const { return rng_; }
  const util::Rng& explore_rng() const { return explore_rng_; }

 private:
  AgentOptions options_;
  Index state_dim_;
  Index action_dim_;
  std::shared_ptr<GemmScratch> scratch_;
  Mlp actor_;
  Mlp target_actor_;
  std::vector<Mlp> critics_;
  std::vector<Mlp> target_critics_;
  Adam actor_opt_;
  std::vector<Adam> critic_opts_;
  ReplayBuffer replay_;
  util::Rng rng_;
  util::Rng explore_rng_;
  // Workspaces, one per network and batch size.
  MlpWorkspace actor_ws_;
  MlpWorkspace target_actor_ws_;
  std::vector<MlpWorkspace> critic_ws_;
  std::vector<MlpWorkspace> target_critic_ws_;
  MlpWorkspace act_ws_;  // batch of one, for act()
  // Batch buffers: [s; a] for the critic step (then [s; mu(s)] for the actor step), [s'; a'].
  Matrix critic_in_;
  Matrix target_in_;
  Matrix rewards_;
  Matrix dones_;
  Matrix y_;
  Matrix dq_;
  // SAC: log alpha and its optimiser; the noise of a batch, the sampled actions, their log
  // densities, dL/da, the gradient at the actor's output, and a second dq.
  Vector log_alpha_;
  Adam alpha_opt_;
  Matrix eps_, a_pi_, logp_, da_, dout_, dq2_;
  Matrix act_eps_;  // one sample's noise (act_explore)
  bool update_ddpg_td3();
  bool update_sac();
  std::int64_t updates_ = 0;
  std::int64_t actor_updates_ = 0;
  float last_critic_loss_;
  float last_actor_loss_;
};

}  // namespace tdctm::ddpg
