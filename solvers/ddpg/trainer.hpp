// The training loop of DRL-TDCTM (Algorithm 1 of the paper), composed from steps (after
// RLtools): episode -> periodic evaluation -> checkpoint -> log. Checkpoints are versioned,
// checksummed files written atomically; resuming from one continues bit-for-bit.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ddpg/agent.hpp"
#include "ddpg/learner.hpp"
#include "tdctm/env/env.hpp"
#include "tdctm/env/world.hpp"
#include "tdctm/harness/budget.hpp"

namespace tdctm::ddpg {

// Training over a class of worlds instead of one: every episode flies a freshly
// drawn world: a city generator among `cities` (preset names), a city seed, K uniform in
// [k_min, k_max] and a GT seed, all drawn from the training seed, with the scenario's channel,
// UAV, MDP, area and file size. Drawn seeds have bit 62 set, so no world a user names with a
// seed below 2^62 (the scenarios' 1, 2, ...) is ever trained on. Needs a state whose size does
// not depend on K (state=nearest).
struct GeneralOptions {
  bool on = false;
  int k_min = 10, k_max = 40;
  std::vector<std::string> cities = {"paper", "urban"};
};

// The ranges of a general training in the class of worlds of `base`:
// {"class": world_class_hash, "k_min", "k_max", "cities": [{"preset", the generator's values}]}.
nlohmann::json general_ranges(const GeneralOptions& g, const scenario::Params& base);
// "" when the world of p lies inside the ranges; else what lies outside, naming the key, its
// value and what the ranges allow.
std::string general_mismatch(const nlohmann::json& ranges, const scenario::Params& p);
// "" when the world of p is of the ranges' class of worlds (channel, UAV, MDP, area, default
// file size); else how it differs. Inside the class, K, the city and the GT layout may differ.
std::string general_class_mismatch(const nlohmann::json& ranges, const scenario::Params& p);
// Every way the world of p lies outside the ranges, joined by "; " ("" = inside): K against
// the range trained on, a city from a file (its built share, density and heights) or of
// another generator against the cities trained on, GTs with their own file sizes.
std::string general_distance(const nlohmann::json& ranges, const scenario::Params& p);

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
  // Keep the actor of the best evaluation (most evaluation missions completed, then the shortest
  // mean mission time; beyond the paper, which keeps the last), as Stable-Baselines3's
  // EvalCallback keeps its best model. The evaluation starts are the trainer's own, disjoint
  // from compare's realizations, so the choice never sees the test.
  bool keep_best = false;
  // Training under wrong GT positions (beyond the paper): with gt_noise_m > 0 each episode
  // (and each evaluation start) flies the truth while the actor observes and acts in a
  // believed world whose GTs are moved as belief.gt_sigma_m moves them (docs/model.md
  // section 10), with a sigma drawn uniformly in [0, gt_noise_m] per episode. The actor then
  // meets in training what it meets when flown under such a belief: a GT that stays asleep
  // where it was said to be. The reward is the truth's.
  double gt_noise_m = 0;
  GeneralOptions general;      // one world (the paper's way) unless general.on
  AgentOptions agent;          // state_dim is set from the world
  LearnerOptions learner;      // the state, the action map and the reward shaping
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
  double distance_m = 0;   // flown in the episode
  int gts = 0;             // K of the episode's world (general training: drawn per episode)
};

struct EvalLog {
  int episode = 0;
  double success_rate = 0;
  double mission_time_mean_s = 0;  // over successful evaluation runs (NaN if none)
  double reward_mean = 0;
  double served_mean = 0;          // GTs served per evaluation run
  double wall_s = 0;               // training wall time when it was taken
};


// The identity fields a training writes only when they differ from the paper's value, so that
// a paper-profile file keeps the identity (and model key) it had before the option existed;
// an absent field reads as this value.
const nlohmann::json& identity_defaults();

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
  // The actor to deploy: the best evaluation's if keep_best and one was taken, else the last.
  Mlp policy_actor() const;
  int best_episode() const { return best_episode_; }
  // Writes policy_actor() as an actor file with this training's identity (and best_episode
  // when the best evaluation's actor is kept).
  void save_policy_actor(const std::string& path) const;
  const Learner& learner() const { return learner_; }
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
  double noise_at(int episode) const {
    return o_.noise_std * std::pow(o_.noise_decay, episode);
  }
  // Numerical guard: a diverged actor stops training with a clear error, not a NaN step.
  void check_finite_action(const float* u, const char* phase) const;
  void write_logs(const std::string& dir) const;
  // general.on: world `index` of a stream (training episodes, evaluation starts).
  std::unique_ptr<env::World> draw_world(std::uint64_t stream, std::uint64_t index) const;
  // general.on: the environment `e` of slot `slot` rebound to a freshly drawn world for
  // episode `ep`; returns the realization to reset to. Otherwise the realization of the world.
  env::Realization start_episode(env::Env& e, int slot, int ep);
  // gt_noise_m > 0: the believed world of slot `slot` (or of the evaluation, slot -1) drawn
  // for `truth` (stream, index), and the environment that follows the truth in it.
  void draw_belief(const env::World& truth, int slot, std::uint64_t stream, std::uint64_t index);
  // What the actor of slot `slot` observes and acts in: the believed environment, brought up to
  // the truth `e` (Env::follow), or `e` itself without GT noise.
  const env::Env& seen(int slot, const env::Env& e);

  const env::World& world_;
  TrainOptions o_;
  Learner learner_;
  std::uint64_t seed_;
  scenario::Params train_params_, eval_params_;  // their mission.seed differs from the world's
  std::unique_ptr<DdpgAgent> agent_;
  env::Env env_;
  std::vector<env::Env> more_envs_;  // envs - 1 more, for round()
  std::vector<std::unique_ptr<env::World>> slot_worlds_;  // general.on: each slot's world
  std::vector<std::unique_ptr<env::World>> eval_worlds_;  // general.on: built at the first evaluation
  // gt_noise_m > 0: per slot (the last one: the evaluation's) the believed world and the
  // environment that follows the truth in it; null when the episode's sigma is 0.
  std::vector<std::unique_ptr<env::World>> beliefs_;
  std::vector<std::unique_ptr<env::Env>> seen_envs_;
  Vector best_params_;
  int best_episode_ = -1;
  double best_success_ = -1, best_time_s_ = 0;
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

// "" when a file with this identity header holds a network of the state and action definition
// that `mine` (a Trainer::identity()) asks for; else what differs (state, nearest, action,
// state_dim, hidden), so that an actor of another definition is refused by name before its
// bytes are read into a network of another shape (path_spots, no option any more, is
// compared so that a file trained with it is refused). path_exact and path_cover are not
// compared: they say how the same quantity (the open path's order) is computed, so an actor of
// `path` may be flown with other values (docs/general.md: the shipped path actors, trained with 2-opt
// paths, fly faster with exact ones); a shipped general actor is still flown with its header's.
std::string definition_mismatch(const nlohmann::json& header, const nlohmann::json& mine);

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
