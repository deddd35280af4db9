#include "ddpg/trainer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "tdctm/env/belief.hpp"
#include "tdctm/scenario/params.hpp"
#include "tdctm/util/atomic_file.hpp"
#include "tdctm/util/rng.hpp"
#include "tdctm/util/binary.hpp"
#include "tdctm/util/hash.hpp"

namespace tdctm::ddpg {

namespace {

constexpr char kCheckpointMagic[8] = {'T', 'D', 'C', 'T', 'M', 'C', 'K', 'P'};
constexpr char kActorMagic[8] = {'T', 'D', 'C', 'T', 'M', 'A', 'C', 'T'};
constexpr std::uint32_t kFormatVersion = 1;


// magic | version u32 | header length u64 | header JSON | blob length u64 | blob | FNV-1a u64
// (util/binary.hpp's fields and seal)
std::string pack(const char (&magic)[8], const nlohmann::json& header, const std::string& blob) {
  std::string out;
  util::ByteWriter w(out);
  w.bytes({magic, 8});
  w.pod(kFormatVersion);
  const std::string h = header.dump();
  w.u64(h.size());
  w.bytes(h);
  w.u64(blob.size());
  w.bytes(blob);
  w.seal();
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
  util::ByteReader r(std::string_view(d).substr(0, d.size() - 8), path);
  r.bytes(8);
  const auto ver = r.pod<std::uint32_t>();
  if (ver != kFormatVersion)
    throw std::runtime_error(where + "format version " + std::to_string(ver) +
                             ", this tdctm reads version " + std::to_string(kFormatVersion));
  if (!util::sealed(d))
    throw std::runtime_error(where + "checksum mismatch: the file is truncated or corrupted");
  const std::uint64_t hl = r.u64();
  if (hl > r.remaining() - 8) throw std::runtime_error(where + "corrupted header length");
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(r.bytes(hl));
  } catch (const std::exception&) {
    throw std::runtime_error(where + "corrupted header");
  }
  const std::uint64_t bl = r.u64();
  if (bl != r.remaining()) throw std::runtime_error(where + "corrupted payload length");
  return {header, std::string(r.bytes(bl))};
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

const nlohmann::json& identity_defaults() {
  static const nlohmann::json d = {{"envs", 1}, {"variant", "ddpg"},
                                   {"state", "paper"},   {"nearest", 8},
                                   {"action", "polar"},  {"vertical_scale", 0.5},
                                   {"shaping", 0.0},
                                   {"reward", "paper"},
                                   {"potential", "nearest"},
                                   {"keep_best", false}, {"stall", 0},
                                   {"los", false},
                                   {"stay_inside", false},
                                   {"rotate", false},
                                   {"path", false},
                                   {"path_exact", 0},
                                   {"path_spots", false},
                                   {"path_cover", 0},
                                   {"approach", false},
                                   {"lookahead", false},
                                   {"gt_noise_m", 0.0}};
  return d;
}

std::string definition_mismatch(const nlohmann::json& header, const nlohmann::json& mine) {
  const auto& d = identity_defaults();
  std::string out;
  auto field = [&](const nlohmann::json& j, const char* k) {
    return j.contains(k) ? j[k] : d.contains(k) ? d[k] : nlohmann::json();
  };
  for (const char* k : {"variant", "state", "nearest", "stall", "los", "rotate", "path", "path_spots", "approach",
                        "lookahead", "action", "vertical_scale", "stay_inside", "state_dim", "hidden"}) {
    if (std::string(k) == "nearest" && field(mine, "state") != "nearest") continue;
    const auto a = field(header, k), b = field(mine, k);
    if (a != b)
      out += (out.empty() ? "" : ", ") + std::string(k) + " is " + (a.is_null() ? "missing" : a.dump()) +
             " in the file, " + b.dump() + " here";
  }
  return out;
}

nlohmann::json general_ranges(const GeneralOptions& g, const scenario::Params& base) {
  nlohmann::json cities = nlohmann::json::array();
  for (const auto& name : g.cities) {
    scenario::Params q = base;
    scenario::apply_preset(q, name);
    cities.push_back({{"preset", name},
                      {"built_fraction", q.city.built_fraction},
                      {"buildings_per_km2", q.city.buildings_per_km2},
                      {"height_scale_m", q.city.height_scale_m},
                      {"height_min_m", q.city.height_min_m},
                      {"height_max_m", q.city.height_max_m},
                      {"layout", scenario::to_string(q.city.layout)}});
  }
  return {{"class", scenario::world_class_hash(base)},
          {"k_min", g.k_min},
          {"k_max", g.k_max},
          {"cities", cities}};
}

namespace {
std::string shortest(double v) {  // the shortest text that reads back as v
  std::ostringstream o;
  o.precision(15);
  o << v;
  return o.str();
}
// Each way p lies outside the ranges (their class aside), in the order K, city, GT file sizes.
std::vector<std::string> outside_ranges(const nlohmann::json& ranges, const scenario::Params& p) {
  std::vector<std::string> out;
  const int k = p.gts.count, lo = ranges.at("k_min"), hi = ranges.at("k_max");
  if (k < lo || k > hi)
    out.push_back("gts.count = " + std::to_string(k) + ", trained on [" + std::to_string(lo) +
                  ", " + std::to_string(hi) + "]");
  std::string names;
  bool generator_trained = false;
  for (const auto& c : ranges.at("cities")) {
    names += (names.empty() ? "" : ", ") + c.at("preset").get<std::string>();
    generator_trained = generator_trained ||
                        (c.at("built_fraction") == p.city.built_fraction &&
                         c.at("buildings_per_km2") == p.city.buildings_per_km2 &&
                         c.at("height_scale_m") == p.city.height_scale_m &&
                         c.at("height_min_m") == p.city.height_min_m &&
                         c.at("height_max_m") == p.city.height_max_m &&
                         c.at("layout") == scenario::to_string(p.city.layout));
  }
  if (!p.city.file.empty()) {
    // The file's city in the generator's terms: built share of the area, buildings per km2,
    // the range of heights.
    double built = 0, hmin = 0, hmax = 0;
    for (size_t i = 0; i < p.city.buildings.size(); ++i) {
      const auto& b = p.city.buildings[i];
      built += (b.x1 - b.x0) * (b.y1 - b.y0);
      hmin = i ? std::min(hmin, b.h) : b.h;
      hmax = i ? std::max(hmax, b.h) : b.h;
    }
    const double area = p.city.area_m * p.city.area_m;
    out.push_back("city.file = " + p.city.file + " (built share " + shortest(std::round(built / area * 1000) / 1000) +
                  ", " + shortest(std::round(p.city.buildings.size() / (area / 1e6) * 10) / 10) +
                  " buildings per km2, heights in [" + shortest(hmin) + ", " + shortest(hmax) +
                  "] m): trained on the generated cities of " + names);
  } else if (!generator_trained) {
    out.push_back("city generator of preset \"" + p.preset + "\" (built_fraction " +
                  shortest(p.city.built_fraction) + ", buildings_per_km2 " +
                  shortest(p.city.buildings_per_km2) + ", height_scale_m " +
                  shortest(p.city.height_scale_m) + ", heights in [" + shortest(p.city.height_min_m) +
                  ", " + shortest(p.city.height_max_m) + "] m, layout " +
                  scenario::to_string(p.city.layout) + "): trained on the cities of " + names);
  }
  for (const auto& g : p.gts.given)
    if (g.file_size_bits != 0 && g.file_size_bits != p.gts.file_size_bits) {
      out.push_back("gts.file (" + g.where + "): a GT with its own file size; trained on " +
                    shortest(p.gts.file_size_bits) + " bits for every GT");
      break;
    }
  return out;
}
}  // namespace

std::string general_class_mismatch(const nlohmann::json& ranges, const scenario::Params& p) {
  try {
    if (scenario::world_class_hash(p) != ranges.at("class").get<std::string>())
      return "another class of worlds: the channel, UAV, MDP, area or file size differ from "
             "those it was trained with (world class " + scenario::world_class_hash(p) +
             ", trained: " + ranges.at("class").get<std::string>() + ")";
  } catch (const nlohmann::json::exception& e) {
    return std::string("malformed ranges of a general actor: ") + e.what();
  }
  return "";
}

std::string general_mismatch(const nlohmann::json& ranges, const scenario::Params& p) {
  if (auto m = general_class_mismatch(ranges, p); !m.empty()) return m;
  try {
    const auto out = outside_ranges(ranges, p);
    return out.empty() ? "" : out.front();
  } catch (const nlohmann::json::exception& e) {
    return std::string("malformed ranges of a general actor: ") + e.what();
  }
}

std::string general_distance(const nlohmann::json& ranges, const scenario::Params& p) {
  try {
    std::string out;
    for (const auto& m : outside_ranges(ranges, p)) out += (out.empty() ? "" : "; ") + m;
    return out;
  } catch (const nlohmann::json::exception& e) {
    return std::string("malformed ranges of a general actor: ") + e.what();
  }
}

Trainer::Trainer(const env::World& world, const TrainOptions& options, std::uint64_t seed)
    : world_(world),
      o_(options),
      learner_(world.params, options.learner),
      seed_(seed),
      train_params_(world.params),
      eval_params_(world.params),
      env_(world.params, world.city, world.model) {
  // Training starts and fading draws come from their own seeds, never the evaluation's.
  train_params_.mission.seed = util::hash_draw(seed, 0x7a11);
  eval_params_.mission.seed = util::hash_draw(seed, 0xe7a1);
  o_.agent.state_dim = learner_.state_dim(world.city.gt_count());
  o_.agent.action_dim = 3;
  o_.agent.seed = util::hash_draw(seed, 0xa9e);
  agent_ = std::make_unique<DdpgAgent>(o_.agent);
  s_.resize(o_.agent.state_dim);
  s2_.resize(o_.agent.state_dim);
  u_.resize(3);
  if (o_.envs < 1) throw std::invalid_argument("envs must be >= 1");
  for (int i = 1; i < o_.envs; ++i) more_envs_.emplace_back(world.params, world.city, world.model);
  for (int i = 0; i < o_.envs; ++i)
  if (o_.general.on) {
    const auto& g = o_.general;
    if (o_.learner.state != StateKind::kNearest)
      throw std::invalid_argument("general=true needs state=nearest (its size does not depend on K)");
    if (g.k_min < 1 || g.k_max < g.k_min)
      throw std::invalid_argument("general: k_min = " + std::to_string(g.k_min) + ", k_max = " +
                                  std::to_string(g.k_max) + ", allowed: 1 <= k_min <= k_max");
    if (g.cities.empty()) throw std::invalid_argument("general: no city preset to train on");
    // general_ranges applies each preset: an unknown one throws, naming the allowed ones.
    if (const auto m = general_mismatch(general_ranges(g, world.params), world.params); !m.empty())
      throw std::invalid_argument("general=true: the scenario lies outside the ranges it trains "
                                  "on (" + m + ")");
    slot_worlds_.resize(static_cast<size_t>(o_.envs));
  }
  if (!(o_.gt_noise_m >= 0) || !std::isfinite(o_.gt_noise_m))
    throw std::invalid_argument("gt_noise_m = " + std::to_string(o_.gt_noise_m) +
                                ", allowed: a finite value >= 0 (m)");
  beliefs_.resize(static_cast<size_t>(o_.envs) + 1);
  seen_envs_.resize(static_cast<size_t>(o_.envs) + 1);
}

void Trainer::draw_belief(const env::World& truth, int slot, std::uint64_t stream,
                          std::uint64_t index) {
  const auto at = static_cast<size_t>(slot < 0 ? o_.envs : slot);
  beliefs_[at].reset();
  seen_envs_[at].reset();
  if (o_.gt_noise_m <= 0) return;
  const auto pick = [&](std::uint64_t what) { return util::hash_draw(seed_, stream, index, what); };
  scenario::Params p = truth.params;
  p.belief = {};
  p.belief.gt_sigma_m = o_.gt_noise_m * static_cast<double>(pick(6) >> 11) * 0x1.0p-53;
  p.belief.seed = pick(7);
  if (p.belief.is_truth()) return;
  beliefs_[at] = std::make_unique<env::World>(env::believed_params(p, truth.city));
  const auto& b = *beliefs_[at];
  seen_envs_[at] = std::make_unique<env::Env>(b.params, b.city, b.model);
}

const env::Env& Trainer::seen(int slot, const env::Env& e) {
  auto& s = seen_envs_[static_cast<size_t>(slot < 0 ? o_.envs : slot)];
  if (!s) return e;
  s->follow(e);
  return *s;
}

std::unique_ptr<env::World> Trainer::draw_world(std::uint64_t stream, std::uint64_t index) const {
  const auto& g = o_.general;
  scenario::Params q = world_.params;
  q.gts.file.clear();
  q.gts.given.clear();
  const auto pick = [&](std::uint64_t what) { return util::hash_draw(seed_, stream, index, what); };
  scenario::apply_preset(q, g.cities[pick(1) % g.cities.size()]);
  q.gts.count = g.k_min + static_cast<int>(pick(2) % static_cast<std::uint64_t>(g.k_max - g.k_min + 1));
  constexpr std::uint64_t kDrawn = 1ULL << 62;  // never a seed a scenario names (see GeneralOptions)
  q.city.seed = (pick(3) & (kDrawn - 1)) | kDrawn;
  q.gts.seed = (pick(4) & (kDrawn - 1)) | kDrawn;
  q.mission.seed = pick(5);
  return std::make_unique<env::World>(q);
}

env::Realization Trainer::start_episode(env::Env& e, int slot, int ep) {
  if (!o_.general.on) {
    draw_belief(world_, slot, 0x7a11, static_cast<std::uint64_t>(ep));
    return env::make_realization(train_params_, world_.city, ep);
  }
  auto& w = slot_worlds_[static_cast<size_t>(slot)];
  w = draw_world(0x7a11, static_cast<std::uint64_t>(ep));
  e = env::Env(w->params, w->city, w->model);
  draw_belief(*w, slot, 0x7a11, static_cast<std::uint64_t>(ep));
  return env::make_realization(w->params, w->city, ep);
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
  // Options beyond the paper are written only when not at the paper's value
  // (identity_defaults()), so that a paper-profile training has the same identity (and model
  // key) as before the options existed.
  const auto& d = identity_defaults();
  auto put_if = [&](const char* k, const nlohmann::json& v) {
    if (v != d[k]) id[k] = v;
  };
  put_if("envs", o_.envs);
  // The algorithm's own hyper-parameters (none for DDPG, so its identities are unchanged).
  const auto& ag = o_.agent;
  if (ag.variant == Variant::kTd3) {
    id["target_noise"] = ag.target_noise_std;
    id["target_clip"] = ag.target_noise_clip;
    id["policy_delay"] = ag.policy_delay;
  } else if (ag.variant == Variant::kSac) {
    id["init_alpha"] = ag.init_alpha;
    id["alpha_lr"] = ag.alpha_lr;
    if (!std::isnan(ag.target_entropy)) id["target_entropy"] = ag.target_entropy;
  }
  const auto& ns = o_.agent.noise_scale;
  const auto& l = o_.learner;
  const int vertical = l.action == ActionKind::kCartesian ? 2 : 1;
  if (static_cast<int>(ns.size()) > vertical && ns[vertical] != 1.0f) id["pitch_noise"] = ns[vertical];
  put_if("state", to_string(l.state));
  if (l.state == StateKind::kNearest) id["nearest"] = l.nearest;
  put_if("stall", l.stall);
  put_if("los", l.los);
  put_if("stay_inside", l.stay_inside);
  put_if("rotate", l.rotate);
  put_if("path", l.path);
  put_if("path_exact", l.path_exact);
  put_if("path_cover", l.path_cover);
  put_if("approach", l.approach);
  put_if("lookahead", l.lookahead);
  put_if("action", to_string(l.action));
  if (l.action == ActionKind::kCartesian) id["vertical_scale"] = l.vertical_scale;
  put_if("shaping", l.shaping);
  put_if("reward", to_string(l.reward));
  put_if("gt_noise_m", o_.gt_noise_m);
  if (o_.keep_best) {
    // What the choice depends on: how often and on how many starts it evaluates.
    id["keep_best"] = true;
    id["eval_every"] = o_.eval_every;
    id["eval_realizations"] = o_.eval_realizations;
  }
  if (l.shaping != 0) put_if("potential", to_string(l.potential));
  if (o_.general.on) {
    // A general actor belongs to the ranges it was trained on, not to one world.
    id["general"] = general_ranges(o_.general, world_.params);
    id["world_hash"] = "general-" + id["general"]["class"].get<std::string>();
  }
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
  const auto real = start_episode(env_, 0, episode_);
  env_.reset(real);
  const double noise = noise_at(episode_);
  const double gamma = o_.agent.gamma;
  EpisodeLog row;
  row.episode = episode_;
  row.noise_std = noise;
  double loss_sum = 0;
  int updates = 0;
  // What the actor observes and acts in, brought up to the truth once per step.
  const env::Env* view = &seen(0, env_);
  learner_.observe(*view, s_.data());
  double phi = learner_.potential(env_);
  while (!env_.done()) {
    agent_->act_explore(s_.data(), static_cast<float>(noise), u_.data());
    check_finite_action(u_.data(), "training");
    const auto& info = env_.step(learner_.action(*view, u_.data()));
    view = &seen(0, env_);
    learner_.observe(*view, s2_.data());
    const double phi2 = learner_.potential(env_);
    const double r = learner_.train_reward(info, phi, phi2, gamma);
    phi = phi2;
    // Terminal (no bootstrap) only when the mission is complete; a time-limit end bootstraps.
    agent_->store(s_.data(), u_.data(), static_cast<float>(r), s2_.data(), info.success);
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
  row.distance_m = m.flight_distance_m;
  row.gts = env_.gt_count();
  row.critic_loss = updates ? loss_sum / updates : std::numeric_limits<double>::quiet_NaN();
  log_.push_back(row);
  ++episode_;
}

void Trainer::round(int n) {
  struct Slot {
    env::Env* env;
    const env::Env* view;  // what its actor observes and acts in (seen())
    int index;             // the slot (its believed world, with gt_noise_m)
    EpisodeLog row;
    std::vector<float> s;
    double noise, phi = 0, loss_sum = 0;
    int updates = 0;
    bool stepped = false;  // took part in the current joint step
  };
  std::vector<Slot> slots;
  slots.reserve(n);
  const double gamma = o_.agent.gamma;
  for (int i = 0; i < n; ++i) {
    env::Env* e = i == 0 ? &env_ : &more_envs_[i - 1];
    const auto real = start_episode(*e, i, episode_ + i);
    e->reset(real);
    Slot sl{e, &seen(i, *e), i, {}, {}, noise_at(episode_ + i)};
    sl.row.episode = episode_ + i;
    sl.row.noise_std = sl.noise;
    sl.s.resize(o_.agent.state_dim);
    learner_.observe(*sl.view, sl.s.data());
    sl.phi = learner_.potential(*e);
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
      const auto& info = sl.env->step(learner_.action(*sl.view, u_.data()));
      sl.view = &seen(sl.index, *sl.env);
      learner_.observe(*sl.view, s2_.data());
      const double phi2 = learner_.potential(*sl.env);
      const double r = learner_.train_reward(info, sl.phi, phi2, gamma);
      sl.phi = phi2;
      agent_->store(sl.s.data(), u_.data(), static_cast<float>(r), s2_.data(), info.success);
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
    sl.row.distance_m = m.flight_distance_m;
    sl.row.gts = sl.env->gt_count();
    sl.row.critic_loss =
        sl.updates ? sl.loss_sum / sl.updates : std::numeric_limits<double>::quiet_NaN();
    log_.push_back(sl.row);
  }
  episode_ += n;
}

void Trainer::evaluate() {
  EvalLog e;
  e.episode = episode_;
  int ok = 0;
  double tsum = 0, rsum = 0, served = 0;
  if (o_.general.on && eval_worlds_.empty())
    for (int i = 0; i < o_.eval_realizations; ++i) eval_worlds_.push_back(draw_world(0xe7a1, i));
  for (int i = 0; i < o_.eval_realizations; ++i) {
    if (o_.general.on) {
      // The trainer's own held-out worlds: one start in each of eval_realizations worlds.
      const auto& w = *eval_worlds_[static_cast<size_t>(i)];
      env_ = env::Env(w.params, w.city, w.model);
      env_.reset(env::make_realization(w.params, w.city, i));
      draw_belief(w, -1, 0xe7a1, static_cast<std::uint64_t>(i));
    } else {
      env_.reset(env::make_realization(eval_params_, world_.city, i));
      draw_belief(world_, -1, 0xe7a1, static_cast<std::uint64_t>(i));
    }
    while (!env_.done()) {
      const env::Env& view = seen(-1, env_);
      learner_.observe(view, s_.data());
      agent_->act(s_.data(), u_.data());
      check_finite_action(u_.data(), "evaluation");
      rsum += env_.step(learner_.action(view, u_.data())).reward;
    }
    if (env_.metrics().success) ++ok, tsum += env_.metrics().mission_time_s;
    served += env_.metrics().served;
  }
  e.served_mean = o_.eval_realizations ? served / o_.eval_realizations : 0;
  e.success_rate = o_.eval_realizations ? double(ok) / o_.eval_realizations : 0;
  e.mission_time_mean_s = ok ? tsum / ok : std::numeric_limits<double>::quiet_NaN();
  e.reward_mean = o_.eval_realizations ? rsum / o_.eval_realizations : 0;
  if (o_.keep_best && o_.eval_realizations > 0) {
    const double t = ok ? tsum / ok : std::numeric_limits<double>::infinity();
    if (e.success_rate > best_success_ || (e.success_rate == best_success_ && t < best_time_s_)) {
      best_success_ = e.success_rate;
      best_time_s_ = t;
      best_episode_ = episode_;
      best_params_ = agent_->actor().params();
    }
  }
  evals_.push_back(e);
}

void Trainer::write_logs(const std::string& dir) const {
  std::string t =
      "episode,reward,steps,success,served,mission_time_s,noise_std,critic_loss,wall_s,"
      "distance_m,gts\n";
  for (const auto& r : log_)
    t += std::to_string(r.episode) + "," + num(r.reward) + "," + std::to_string(r.steps) + "," +
         (r.success ? "1" : "0") + "," + std::to_string(r.served) + "," + num(r.mission_time_s) +
         "," + num(r.noise_std) + "," + num(r.critic_loss) + "," + num(r.wall_s) + "," +
         num(r.distance_m) + "," + std::to_string(r.gts) + "\n";
  write_file_atomic(dir + "/train.csv", t);
  // env_steps: the environment steps trained before the evaluation (of the episodes before
  // it, from the episode log), the axis of sample efficiency.
  std::string e =
      "episode,success_rate,mission_time_mean_s,reward_mean,served_mean,wall_s,env_steps\n";
  std::int64_t steps = 0;
  size_t at = 0;
  for (const auto& r : evals_) {
    while (at < log_.size() && log_[at].episode < r.episode) steps += log_[at++].steps;
    e += std::to_string(r.episode) + "," + num(r.success_rate) + "," +
         num(r.mission_time_mean_s) + "," + num(r.reward_mean) + "," + num(r.served_mean) + "," +
         num(r.wall_s) + "," + std::to_string(steps) + "\n";
  }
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
    save_policy_actor(dir + "/actor.bin");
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
    if (crossed(o_.eval_every)) {
      evaluate();
      evals_.back().wall_s = wall_offset_ + elapsed();
    }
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

Mlp Trainer::policy_actor() const {
  Mlp m = agent_->actor();
  if (o_.keep_best && best_episode_ >= 0) m.params() = best_params_;
  return m;
}

void Trainer::save_policy_actor(const std::string& path) const {
  nlohmann::json id = identity();
  if (o_.keep_best && best_episode_ >= 0) {
    id["best_episode"] = best_episode_;
    std::ostringstream blob;
    agent_->save_actor_params(blob, best_params_);
    id["kind"] = "actor";
    write_file_atomic(path, pack(kActorMagic, id, blob.str()));
    return;
  }
  save_actor_file(path, *agent_, id);
}

void Trainer::save_checkpoint(const std::string& path) const {
  std::ostringstream blob;
  agent_->save(blob);
  nlohmann::json h = identity();
  if (best_episode_ >= 0)
    h["best"] = {{"episode", best_episode_}, {"success", best_success_},
                 {"time_s", std::isfinite(best_time_s_) ? best_time_s_ : -1.0},
                 {"params", std::vector<float>(best_params_.data(), best_params_.data() + best_params_.size())}};
  h["kind"] = "checkpoint";
  h["episode"] = episode_;
  h["wall_s"] = wall_offset_;
  auto& lg = h["log"] = nlohmann::json::array();
  for (const auto& r : log_)
    lg.push_back({r.episode, r.reward, r.steps, r.success, r.mission_time_s, r.noise_std,
                  std::isfinite(r.critic_loss) ? r.critic_loss : -1.0, r.wall_s, r.served,
                  r.distance_m, r.gts});
  auto& ev = h["evals"] = nlohmann::json::array();
  for (const auto& e : evals_)
    ev.push_back({e.episode, e.success_rate,
                  std::isfinite(e.mission_time_mean_s) ? e.mission_time_mean_s : -1.0,
                  e.reward_mean, e.served_mean, e.wall_s});
  write_file_atomic(path, pack(kCheckpointMagic, h, blob.str()));
}

void Trainer::load_checkpoint(const std::string& path) {
  auto [h, blob] = unpack(path, kCheckpointMagic, "checkpoint");
  const auto mine = identity();
  // keep_best and the evaluation settings change no step of the training (evaluations touch
  // no random stream and no replay), only which actor is deployed: a checkpoint resumes under
  // another choice.
  auto deploy_only = [](const std::string& k) {
    return k == "keep_best" || k == "eval_every" || k == "eval_realizations";
  };
  // Options written only when not at the paper's value count as that value when absent.
  for (const auto& [k, dv] : identity_defaults().items()) {
    if (deploy_only(k)) continue;
    const auto a = h.contains(k) ? h[k] : dv, b = mine.contains(k) ? mine[k] : dv;
    if (a != b)
      throw std::runtime_error(path + ": made for another training: " + k + " is " + a.dump() +
                               ", here " + b.dump());
  }
  for (const auto& [k, v] : mine.items())
    if (!deploy_only(k) && (!h.contains(k) || h[k] != v))
      throw std::runtime_error(path + ": made for another training: " + k + " is " +
                               (h.contains(k) ? h[k].dump() : "missing") + ", here " + v.dump() +
                               (k == "world_hash" ? " (another scenario)" : ""));
  std::istringstream in(blob);
  agent_->load(in);
  best_episode_ = -1;
  if (h.contains("best")) {
    const auto& b = h["best"];
    const auto p = b["params"].get<std::vector<float>>();
    if (static_cast<Index>(p.size()) != agent_->actor().num_params())
      throw std::runtime_error(path + ": the kept best actor has " + std::to_string(p.size()) +
                               " parameters, this actor " +
                               std::to_string(agent_->actor().num_params()));
    best_params_ = Eigen::Map<const Vector>(p.data(), static_cast<Index>(p.size()));
    best_episode_ = b["episode"];
    best_success_ = b["success"];
    best_time_s_ = b["time_s"].get<double>() < 0 ? std::numeric_limits<double>::infinity()
                                                 : b["time_s"].get<double>();
  }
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
    e.distance_m = r.size() > 9 ? r[9].get<double>() : 0.0;
    e.gts = r.size() > 10 ? r[10].get<int>() : world_.city.gt_count();  // older files: one world
    if (e.critic_loss < 0) e.critic_loss = std::numeric_limits<double>::quiet_NaN();
    log_.push_back(e);
  }
  evals_.clear();
  for (const auto& r : h["evals"]) {
    EvalLog e{r[0], r[1], r[2], r[3], r.size() > 4 ? r[4].get<double>() : 0.0,
              r.size() > 5 ? r[5].get<double>() : 0.0};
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
