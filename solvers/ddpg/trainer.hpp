// The training loop of DRL-TDCTM (Algorithm 1 of the paper), composed from steps (after
// RLtools): episode -> periodic evaluation -> checkpoint -> log. Checkpoints are versioned,
// checksummed files written atomically; resuming from one continues bit-for-bit.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ddpg/agent.hpp"
#include "tdctm/env/env.hpp"
#include "tdctm/env/world.hpp"
#include "tdctm/harness/budget.hpp"

namespace tdctm::ddpg {

struct TrainOptions {
  int episodes = 8000;         // M
  double noise_std = 0.6;      // exploration std on u (variance 0.36)
  double noise_decay = 0.999;  // per episode
  int eval_every = 100;        // episodes between evaluations without noise (0 = never)
  int eval_realizations = 5;   // fixed evaluation starts
  int checkpoint_every = 200;  // episodes between checkpoints (needs a folder)
  // Environments stepped together (beyond the paper, which has 1). With envs = N, N episodes
  // run side by side; each joint step stores N transitions and makes one update, so updates
  // per transition fall to 1/N (as with vectorised environments in Stable-Baselines3).
  int envs = 1;
  AgentOptions agent;          // state_dim is set from the world
};

struct EpisodeLog {
  int episode = 0;
  double reward = 0;  // accumulated reward
  int steps = 0;
  bool success = false;
  double mission_time_s = 0;
  int served = 0;  // GTs served by the end of the episode
  double noise_std = 0;
  double critic_loss = 0;  // mean over the episode's updates (NaN if none)
  double wall_s = 0;       // since the start of training (this process)
};

struct EvalLog {
  int episode = 0;
  double success_rate = 0;
  double mission_time_mean_s = 0;  // over successful evaluation runs (NaN if none)
  double reward_mean = 0;
};

// Maps the actor's u in [-1, 1]^3 to (v, phi, theta) (SPEC 7).
env::Action action_of(const float* u, double v_max);

class Trainer {
 public:
  Trainer(const env::World& world, const TrainOptions& options, std::uint64_t seed);

  // Trains until options.episodes are done or the budget stops it. Writes train.csv,
  // eval.csv, checkpoint.bin and actor.bin into dir (if not empty) every checkpoint_every
  // episodes and at the end. Returns the number of episodes done in total.
  int run(const harness::Budget& budget, const std::string& dir, bool progress);

  // The complete state (agent, episode counter, logs) and the world it belongs to.
  void save_checkpoint(const std::string& path) const;
  // Throws std::runtime_error for a truncated, corrupted, foreign or mismatched file.
  void load_checkpoint(const std::string& path);

  DdpgAgent& agent() { return *agent_; }
  int episodes_done() const { return episode_; }
  const std::vector<EpisodeLog>& log() const { return log_; }
  const std::vector<EvalLog>& evals() const { return evals_; }
  double env_steps_per_s() const { return steps_per_s_; }
  // The header every file of this training carries: world hash, options, seed.
  nlohmann::json identity() const;
  nlohmann::json base_identity() const;  // identity() without the options added later

 private:
  void episode();
  void round(int n);  // n episodes side by side (envs > 1)
  void evaluate();
  // Numerical guard: a diverged actor stops training with a clear error, not a NaN step.
  void check_finite_action(const float* u, const char* phase) const;
  void write_logs(const std::string& dir) const;

  const env::World& world_;
  TrainOptions o_;
  std::uint64_t seed_;
  scenario::Params train_params_, eval_params_;  // their mission.seed differs from the world's
  std::unique_ptr<DdpgAgent> agent_;
  env::Env env_;
  std::vector<env::Env> more_envs_;  // envs - 1 more, for round()
  int episode_ = 0;
  std::vector<EpisodeLog> log_;
  std::vector<EvalLog> evals_;
  std::vector<float> s_, s2_, u_;
  double steps_per_s_ = 0, wall_offset_ = 0;
};

// Actor files: the actor alone, with the identity of its training (world hash, options).
void save_actor_file(const std::string& path, DdpgAgent& agent, const nlohmann::json& identity);
// Loads into agent; returns the identity. Throws std::runtime_error (what is wrong).
nlohmann::json load_actor_file(const std::string& path, DdpgAgent& agent);

// Loads the actor of an actor file or of a full checkpoint into the trainer's agent; returns
// the file's identity header. Throws std::runtime_error, first of all when the file was
// trained for another world than world_hash.
nlohmann::json load_actor_or_checkpoint(const std::string& path, Trainer& trainer,
                                        const std::string& world_hash);

// Checks a checkpoint (or actor) file given as bytes: magic, format version, checksum,
// lengths and header JSON; returns {header, payload}. Throws std::runtime_error.
std::pair<nlohmann::json, std::string> parse_file_bytes(const std::string& bytes,
                                                        const std::string& where, bool checkpoint);

// Writes content to path through a temporary file and a rename (never half a file).
void write_file_atomic(const std::string& path, const std::string& content);

}  // namespace tdctm::ddpg
