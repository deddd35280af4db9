#include "ddpg/trainer.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "tdctm/util/atomic_file.hpp"
#include "tdctm/util/rng.hpp"

namespace tdctm::ddpg {

namespace {

constexpr char kCheckpointMagic[8] = {'T', 'D', 'C', 'T', 'M', 'C', 'K', 'P'};
constexpr char kActorMagic[8] = {'T', 'D', 'C', 'T', 'M', 'A', 'C', 'T'};
constexpr std::uint32_t kFormatVersion = 1;

std::uint64_t fnv1a(const char* p, size_t n, std::uint64_t h = 0xcbf29ce484222325ULL) {
  for (size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(p[i]);
    h *= 0x100000001b3ULL;
  }
  return h;
}

template <class T>
void put(std::string& out, T v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}

// magic | version u32 | header length u64 | header JSON | blob length u64 | blob | FNV-1a u64
std::string pack(const char (&magic)[8], const nlohmann::json& header, const std::string& blob) {
  std::string out(magic, 8);
  put(out, kFormatVersion);
  const std::string h = header.dump();
  put<std::uint64_t>(out, h.size());
  out += h;
  put<std::uint64_t>(out, blob.size());
  out += blob;
  put(out, fnv1a(out.data(), out.size()));
  return out;
}

std::pair<nlohmann::json, std::string> unpack_bytes(const std::string& d, const std::string& path,
                                                    const char (&magic)[8], const char* kind) {
  const std::string where = path + ": ";
  if (d.size() < 8 + 4 + 8 + 8 + 8)
    throw std::runtime_error(where + "truncated (" + std::to_string(d.size()) + " bytes)");
  if (std::memcmp(d.data(), magic, 8) != 0) {
    const bool other = std::memcmp(d.data(), +magic == +kActorMagic ? kCheckpointMagic : kActorMagic, 8) == 0;
    throw std::runtime_error(where + "not a tdctm " + kind +
                             (other ? " (it is the other kind of tdctm file)" : " file"));
  }
  std::uint32_t ver;
  std::memcpy(&ver, d.data() + 8, 4);
  if (ver != kFormatVersion)
    throw std::runtime_error(where + "format version " + std::to_string(ver) +
                             ", this tdctm reads version " + std::to_string(kFormatVersion));
  std::uint64_t stored;
  std::memcpy(&stored, d.data() + d.size() - 8, 8);
  if (fnv1a(d.data(), d.size() - 8) != stored)
    throw std::runtime_error(where + "checksum mismatch: the file is truncated or corrupted");
  size_t pos = 12;
  std::uint64_t hl, bl;
  std::memcpy(&hl, d.data() + pos, 8);
  pos += 8;
  if (hl > d.size() - pos - 16) throw std::runtime_error(where + "corrupted header length");
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(d.substr(pos, hl));
  } catch (const std::exception&) {
    throw std::runtime_error(where + "corrupted header");
  }
  pos += hl;
  std::memcpy(&bl, d.data() + pos, 8);
  pos += 8;
  if (bl != d.size() - pos - 8) throw std::runtime_error(where + "corrupted payload length");
  return {header, d.substr(pos, bl)};
}

std::pair<nlohmann::json, std::string> unpack(const std::string& path, const char (&magic)[8],
                                              const char* kind) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open the " + std::string(kind));
  std::ostringstream ss;
  ss << in.rdbuf();
  return unpack_bytes(ss.str(), path, magic, kind);
}

std::string num(double v) {
  if (!std::isfinite(v)) return "";
  char b[40];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

using Clock = std::chrono::steady_clock;

}  // namespace

std::pair<nlohmann::json, std::string> parse_file_bytes(const std::string& bytes,
                                                        const std::string& where,
                                                        bool checkpoint) {
  return checkpoint ? unpack_bytes(bytes, where, kCheckpointMagic, "checkpoint")
                    : unpack_bytes(bytes, where, kActorMagic, "actor");
}

void write_file_atomic(const std::string& path, const std::string& content) {
  util::write_file_atomic(path, content);
}

env::Action action_of(const float* u, double v_max) {
  return {(u[0] + 1.0) / 2.0 * v_max, (u[1] + 1.0) / 2.0 * std::numbers::pi,
          (u[2] + 1.0) * std::numbers::pi};
}

Trainer::Trainer(const env::World& world, const TrainOptions& options, std::uint64_t seed)
    : world_(world),
      o_(options),
      seed_(seed),
      train_params_(world.params),
      eval_params_(world.params),
      env_(world.params, world.city, world.model) {
  // Training starts and fading draws come from their own seeds, never the evaluation's.
  train_params_.mission.seed = util::hash_draw(seed, 0x7a11);
  eval_params_.mission.seed = util::hash_draw(seed, 0xe7a1);
  o_.agent.state_dim = env_.state_dim();
  o_.agent.action_dim = 3;
  o_.agent.seed = util::hash_draw(seed, 0xa9e);
  agent_ = std::make_unique<DdpgAgent>(o_.agent);
  s_.resize(env_.state_dim());
  s2_.resize(env_.state_dim());
  u_.resize(3);
  if (o_.envs < 1) throw std::invalid_argument("envs must be >= 1");
  for (int i = 1; i < o_.envs; ++i) more_envs_.emplace_back(world.params, world.city, world.model);
}

nlohmann::json Trainer::base_identity() const {
  const auto& a = o_.agent;
  return {{"world_hash", world_.world_hash},
          {"seed", seed_},
          {"state_dim", a.state_dim},
          {"hidden", a.hidden},
          {"variant", to_string(a.variant)},
          {"batch", a.batch_size},
          {"gamma", a.gamma},
          {"tau", a.tau},
          {"actor_lr", a.actor_lr},
          {"critic_lr", a.critic_lr},
          {"replay", a.replay_capacity},
          {"warmup", a.warmup},
          {"noise_std", o_.noise_std},
          {"noise_decay", o_.noise_decay},
          {"final_init", a.final_layer_init}};
}

nlohmann::json Trainer::identity() const {
  nlohmann::json id = base_identity();
  // These two are written only when not at their default, so that a training using neither
  // option has the same identity (and model key) as before the options existed.
  if (o_.envs != 1) id["envs"] = o_.envs;
  const auto& ns = o_.agent.noise_scale;
  if (ns.size() > 1 && ns[1] != 1.0f) id["pitch_noise"] = ns[1];
  return id;
}

void Trainer::check_finite_action(const float* u, const char* phase) const {
  if (std::isfinite(u[0]) && std::isfinite(u[1]) && std::isfinite(u[2])) return;
  throw std::runtime_error(std::string("ddpg ") + phase + " diverged in episode " +
                           std::to_string(episode_) + ", step " +
                           std::to_string(env_.step_index() + 1) +
                           ": the actor returned a non-finite action (lower the learning "
                           "rates; the last checkpoint is from before)");
}

void Trainer::episode() {
  const auto real = env::make_realization(train_params_, world_.city, episode_);
  env_.reset(real);
  const double noise = o_.noise_std * std::pow(o_.noise_decay, episode_);
  const double vmax = world_.params.uav.max_speed_mps;
  EpisodeLog row;
  row.episode = episode_;
  row.noise_std = noise;
  double loss_sum = 0;
  int updates = 0;
  auto obs = env_.observation();
  std::copy(obs.begin(), obs.end(), s_.begin());
  while (!env_.done()) {
    agent_->act_explore(s_.data(), static_cast<float>(noise), u_.data());
    check_finite_action(u_.data(), "training");
    const auto& info = env_.step(action_of(u_.data(), vmax));
    obs = env_.observation();
    std::copy(obs.begin(), obs.end(), s2_.begin());
    agent_->store(s_.data(), u_.data(), static_cast<float>(info.reward), s2_.data(), info.success);
    if (agent_->update()) {
      loss_sum += agent_->last_critic_loss();
      ++updates;
    }
    row.reward += info.reward;
    std::swap(s_, s2_);
  }
  const auto& m = env_.metrics();
  row.steps = m.steps;
  row.success = m.success;
  row.mission_time_s = m.mission_time_s;
  row.served = m.served;
  row.critic_loss = updates ? loss_sum / updates : std::numeric_limits<double>::quiet_NaN();
  log_.push_back(row);
  ++episode_;
}

void Trainer::round(int n) {
  struct Slot {
    env::Env* env;
    EpisodeLog row;
    std::vector<float> s;
    double noise, loss_sum = 0;
    int updates = 0;
    bool stepped = false;  // took part in the current joint step
  };
  std::vector<Slot> slots;
  slots.reserve(n);
  const double vmax = world_.params.uav.max_speed_mps;
  for (int i = 0; i < n; ++i) {
    env::Env* e = i == 0 ? &env_ : &more_envs_[i - 1];
    e->reset(env::make_realization(train_params_, world_.city, episode_ + i));
    Slot sl{e, {}, {}, o_.noise_std * std::pow(o_.noise_decay, episode_ + i)};
    sl.row.episode = episode_ + i;
    sl.row.noise_std = sl.noise;
    const auto obs = e->observation();
    sl.s.assign(obs.begin(), obs.end());
    slots.push_back(std::move(sl));
  }
  for (bool any = true; any;) {
    any = false;
    // One joint step: every running environment acts and stores its transition, in index
    // order (so one thread gives one result), then one update.
    for (auto& sl : slots) {
      sl.stepped = !sl.env->done();
      if (!sl.stepped) continue;
      agent_->act_explore(sl.s.data(), static_cast<float>(sl.noise), u_.data());
      check_finite_action(u_.data(), "training");
      const auto& info = sl.env->step(action_of(u_.data(), vmax));
      const auto obs = sl.env->observation();
      std::copy(obs.begin(), obs.end(), s2_.begin());
      agent_->store(sl.s.data(), u_.data(), static_cast<float>(info.reward), s2_.data(),
                    info.success);
      sl.row.reward += info.reward;
      std::copy(s2_.begin(), s2_.end(), sl.s.begin());
      any = true;
    }
    if (any && agent_->update())
      for (auto& sl : slots)
        if (sl.stepped) {
          // Every episode that took part in this joint step shares its critic loss.
          sl.loss_sum += agent_->last_critic_loss();
          ++sl.updates;
        }
  }
  for (auto& sl : slots) {
    const auto& m = sl.env->metrics();
    sl.row.steps = m.steps;
    sl.row.success = m.success;
    sl.row.mission_time_s = m.mission_time_s;
    sl.row.served = m.served;
    sl.row.critic_loss =
        sl.updates ? sl.loss_sum / sl.updates : std::numeric_limits<double>::quiet_NaN();
    log_.push_back(sl.row);
  }
  episode_ += n;
}

void Trainer::evaluate() {
  EvalLog e;
  e.episode = episode_;
  const double vmax = world_.params.uav.max_speed_mps;
  int ok = 0;
  double tsum = 0, rsum = 0;
  for (int i = 0; i < o_.eval_realizations; ++i) {
    env_.reset(env::make_realization(eval_params_, world_.city, i));
    while (!env_.done()) {
      auto obs = env_.observation();
      std::copy(obs.begin(), obs.end(), s_.begin());
      agent_->act(s_.data(), u_.data());
      check_finite_action(u_.data(), "evaluation");
      rsum += env_.step(action_of(u_.data(), vmax)).reward;
    }
    if (env_.metrics().success) ++ok, tsum += env_.metrics().mission_time_s;
  }
  e.success_rate = o_.eval_realizations ? double(ok) / o_.eval_realizations : 0;
  e.mission_time_mean_s = ok ? tsum / ok : std::numeric_limits<double>::quiet_NaN();
  e.reward_mean = o_.eval_realizations ? rsum / o_.eval_realizations : 0;
  evals_.push_back(e);
}

void Trainer::write_logs(const std::string& dir) const {
  std::string t =
      "episode,reward,steps,success,served,mission_time_s,noise_std,critic_loss,wall_s\n";
  for (const auto& r : log_)
    t += std::to_string(r.episode) + "," + num(r.reward) + "," + std::to_string(r.steps) + "," +
         (r.success ? "1" : "0") + "," + std::to_string(r.served) + "," + num(r.mission_time_s) +
         "," + num(r.noise_std) + "," +
         num(r.critic_loss) + "," + num(r.wall_s) + "\n";
  write_file_atomic(dir + "/train.csv", t);
  std::string e = "episode,success_rate,mission_time_mean_s,reward_mean\n";
  for (const auto& r : evals_)
    e += std::to_string(r.episode) + "," + num(r.success_rate) + "," +
         num(r.mission_time_mean_s) + "," + num(r.reward_mean) + "\n";
  write_file_atomic(dir + "/eval.csv", e);
}

int Trainer::run(const harness::Budget& budget, const std::string& dir, bool progress) {
  const auto t0 = Clock::now();
  long steps = 0;
  double last_print = -1;
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  // The checkpoint first, then the logs: each file is renamed into place whole, so whenever
  // the process dies (even by SIGKILL) train.csv holds no episode the checkpoint does not, and
  // --resume, which rewrites the logs from the checkpoint, neither duplicates nor skips a row.
  auto save_all = [&] {
    if (dir.empty()) return;
    save_checkpoint(dir + "/checkpoint.bin");
    write_logs(dir);
    save_actor_file(dir + "/actor.bin", *agent_, identity());
  };
  const int start_episode = episode_;
  while (episode_ < o_.episodes && !budget.should_stop(episode_ - start_episode)) {
    const int before = episode_;
    if (o_.envs == 1) episode();
    else round(std::min(o_.envs, o_.episodes - episode_));
    for (auto it = log_.end() - (episode_ - before); it != log_.end(); ++it) {
      steps += it->steps;
      it->wall_s = wall_offset_ + elapsed();
    }
    // With envs > 1 a round may step over a multiple of the period: act once when crossed.
    auto crossed = [&](int every) { return every > 0 && episode_ / every > before / every; };
    if (crossed(o_.eval_every)) evaluate();
    if (!dir.empty() && crossed(o_.checkpoint_every)) save_all();
    const double el = elapsed();
    steps_per_s_ = el > 0 ? steps / el : 0;
    if (progress && (el - last_print > 0.5 || episode_ == o_.episodes)) {
      last_print = el;
      const int n = std::min<int>(100, static_cast<int>(log_.size()));
      double rsum = 0;
      int ok = 0;
      for (int i = static_cast<int>(log_.size()) - n; i < static_cast<int>(log_.size()); ++i)
        rsum += log_[i].reward, ok += log_[i].success;
      const double per_ep = el / (episode_ - start_episode);
      std::fprintf(stderr,
                   "\rtrain episode %d/%d  reward %.2f  success %3.0f%% (last %d)  %.0f steps/s"
                   "  %.0f s, ~%.0f s left   ",
                   episode_, o_.episodes, n ? rsum / n : 0.0, n ? 100.0 * ok / n : 0.0, n,
                   steps_per_s_, el, per_ep * (o_.episodes - episode_));
      std::fflush(stderr);
    }
  }
  if (progress) std::fprintf(stderr, "\n");
  wall_offset_ += elapsed();
  save_all();
  return episode_;
}

void Trainer::save_checkpoint(const std::string& path) const {
  std::ostringstream blob;
  agent_->save(blob);
  nlohmann::json h = identity();
  h["kind"] = "checkpoint";
  h["episode"] = episode_;
  h["wall_s"] = wall_offset_;
  auto& lg = h["log"] = nlohmann::json::array();
  for (const auto& r : log_)
    lg.push_back({r.episode, r.reward, r.steps, r.success, r.mission_time_s, r.noise_std,
                  std::isfinite(r.critic_loss) ? r.critic_loss : -1.0, r.wall_s, r.served});
  auto& ev = h["evals"] = nlohmann::json::array();
  for (const auto& e : evals_)
    ev.push_back({e.episode, e.success_rate,
                  std::isfinite(e.mission_time_mean_s) ? e.mission_time_mean_s : -1.0,
                  e.reward_mean});
  write_file_atomic(path, pack(kCheckpointMagic, h, blob.str()));
}

void Trainer::load_checkpoint(const std::string& path) {
  auto [h, blob] = unpack(path, kCheckpointMagic, "checkpoint");
  const auto mine = identity();
  // Options written only when not at their default (envs) count as their default when absent.
  for (const char* k : {"envs", "pitch_noise"})
    if (h.value(k, 1.0) != mine.value(k, 1.0))
      throw std::runtime_error(path + ": made for another training: " + k + " is " +
                               h.value(k, nlohmann::json(1)).dump() + ", here " +
                               mine.value(k, nlohmann::json(1)).dump());
  for (const auto& [k, v] : mine.items())
    if (!h.contains(k) || h[k] != v)
      throw std::runtime_error(path + ": made for another training: " + k + " is " +
                               (h.contains(k) ? h[k].dump() : "missing") + ", here " + v.dump() +
                               (k == "world_hash" ? " (another scenario)" : ""));
  std::istringstream in(blob);
  agent_->load(in);
  episode_ = h["episode"];
  wall_offset_ = h["wall_s"];
  log_.clear();
  for (const auto& r : h["log"]) {
    EpisodeLog e;
    e.episode = r[0];
    e.reward = r[1];
    e.steps = r[2];
    e.success = r[3];
    e.mission_time_s = r[4];
    e.noise_std = r[5];
    e.critic_loss = r[6];
    e.wall_s = r[7];
    e.served = r.size() > 8 ? r[8].get<int>() : 0;
    if (e.critic_loss < 0) e.critic_loss = std::numeric_limits<double>::quiet_NaN();
    log_.push_back(e);
  }
  evals_.clear();
  for (const auto& r : h["evals"]) {
    EvalLog e{r[0], r[1], r[2], r[3]};
    if (e.mission_time_mean_s < 0) e.mission_time_mean_s = std::numeric_limits<double>::quiet_NaN();
    evals_.push_back(e);
  }
}

void save_actor_file(const std::string& path, DdpgAgent& agent, const nlohmann::json& identity) {
  std::ostringstream blob;
  agent.save_actor(blob);
  nlohmann::json h = identity;
  h["kind"] = "actor";
  write_file_atomic(path, pack(kActorMagic, h, blob.str()));
}

nlohmann::json load_actor_file(const std::string& path, DdpgAgent& agent) {
  auto [h, blob] = unpack(path, kActorMagic, "actor");
  std::istringstream in(blob);
  agent.load_actor(in);
  return h;
}

nlohmann::json load_actor_or_checkpoint(const std::string& path, Trainer& trainer,
                                        const std::string& world_hash) {
  std::ifstream in(path, std::ios::binary);
  char magic[8] = {};
  in.read(magic, 8);
  const bool full = in && std::memcmp(magic, kCheckpointMagic, 8) == 0;
  auto [h, blob] = full ? unpack(path, kCheckpointMagic, "checkpoint")
                        : unpack(path, kActorMagic, "actor");
  // The world comes first: a policy of another world is refused before its shapes are.
  if (h.value("world_hash", std::string("?")) != world_hash)
    throw std::runtime_error(path + ": trained for world " + h.value("world_hash", std::string("?")) +
                             ", this scenario's world is " + world_hash +
                             " (another city, GT layout, channel or MDP)");
  std::istringstream b(blob);
  if (full) trainer.agent().load(b);
  else trainer.agent().load_actor(b);
  return h;
}

}  // namespace tdctm::ddpg
