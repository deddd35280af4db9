// The paper's DRL-TDCTM as a solver: its preparation trains DDPG (or loads a matching actor:
// a given file, one shipped under results/models/, or one cached by an earlier run), and its
// policy is the actor without noise.
//
// Four solvers share this class, so that a row's name says what decided and how it learnt:
//   ddpg       the network decides from an observation of the UAV's own state and the GTs'
//              positions and service flags: no planner output, no map query.
//   td3, sac   the same observation, action map, reward, shaping, replay, networks, training
//              loop and actor files; trained by TD3 or SAC instead of DDPG (agent.hpp).
//   ddpg+path  the observation is built by planning pieces at every decision (the order of a
//              path over the unserved GTs, approach points and spots that see a GT on the city
//              map, the spot tour); a hybrid of a planner and a network. Its network-free rule
//              baseline is solver path-rule (path_rule.cpp).
#include <Eigen/Core>
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <span>
#include <sstream>
#include <iostream>

#include "ddpg/trainer.hpp"
#include "tdctm/harness/solver.hpp"
#include "tdctm/util/hash.hpp"

#ifndef TDCTM_SOURCE_DIR_STR
#define TDCTM_SOURCE_DIR_STR "."
#endif

namespace tdctm::harness {

namespace {

namespace fs = std::filesystem;

// Where trained actors are kept for reuse, the same from any working directory: the user's
// cache directory ($XDG_CACHE_HOME/tdctm, else $HOME/.cache/tdctm), else out/cache.
std::string default_cache_dir() {
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/tdctm";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/tdctm";
  return "out/cache";
}

#ifndef TDCTM_INSTALLED_MODELS_STR
#define TDCTM_INSTALLED_MODELS_STR ""
#endif
// The shipped actors: results/models of the source tree this tdctm was built from, or, for an
// installed tdctm whose source tree is gone, the installed copy (cmake --install).
std::string default_models_dir() {
  const std::string source = TDCTM_SOURCE_DIR_STR "/results/models";
  std::error_code ec;
  if (std::filesystem::is_directory(source, ec) || std::string(TDCTM_INSTALLED_MODELS_STR).empty())
    return source;
  return TDCTM_INSTALLED_MODELS_STR;
}

struct DdpgSolverOptions {
  ddpg::TrainOptions train;
  int hidden = 200;
  long seed = 1;
  std::string out;         // training folder (train.csv, checkpoints); "" = none
  bool resume = false;     // continue from out/checkpoint.bin
  std::string checkpoint;  // an actor or checkpoint file to use instead of training
  std::string models_dir = default_models_dir();
  std::string cache_dir = default_cache_dir();
  bool progress = true;
};

// The options that make an observation read a planner's output or the city map: solver
// ddpg+path takes them, solver ddpg refuses them.
constexpr const char* kPlannerFields[] = {"los", "path", "path_exact", "path_cover",
                                          "approach", "lookahead"};
bool is_planner_field(const char* k) {
  return std::any_of(std::begin(kPlannerFields), std::end(kPlannerFields),
                     [&](const char* p) { return std::string(p) == k; });
}
// Those an actor file's header (or an identity) turns on, as "key=value, ..."; "" = none.
// path_spots, no option any more, still names a file trained with it.
std::string planner_fields(const nlohmann::json& h) {
  std::string out;
  auto add = [&](const char* k) {
    if (h.contains(k) && h[k] != false && h[k] != 0)
      out += (out.empty() ? "" : ", ") + std::string(k) + "=" + h[k].dump();
  };
  for (const char* k : kPlannerFields) add(k);
  add("path_spots");
  return out;
}
bool planner_free(const nlohmann::json& h) { return planner_fields(h).empty(); }

class Ddpg final : public Solver {
 public:
  enum class Kind { kNetwork, kPathAssisted };
  // algorithm: the learner of solver ddpg, td3 or sac (ddpg+path: DDPG).
  explicit Ddpg(Kind kind = Kind::kNetwork, ddpg::Variant algorithm = ddpg::Variant::kDdpg)
      : kind_(kind),
        algorithm_(algorithm),
        set_(kind == Kind::kPathAssisted ? "ddpg+path" : ddpg::to_string(algorithm)) {
    auto& t = o_.train;
    auto& a = t.agent;
    set_.add("episodes", &t.episodes, 0, 100000000, "training episodes M (paper: 8000)");
    set_.refuse("variant", "the learning algorithm is the solver's name: ddpg, td3 or sac");
    if (algorithm == ddpg::Variant::kSac) {
      // CleanRL's SAC defaults for what is SAC's own: the policy's learning rate 3e-4 and the
      // temperature's 1e-3 (its q_lr), alpha from 1. Everything else is ddpg's.
      a.actor_lr = 3e-4;
      a.alpha_lr = 1e-3;
      set_.add("init_alpha", &a.init_alpha, 1e-9, 1e9, "SAC: the entropy temperature at the start");
      set_.add("alpha_lr", &a.alpha_lr, 0, 1, "SAC: learning rate of log alpha (0 = alpha fixed)");
    }
    if (algorithm == ddpg::Variant::kTd3) {
      set_.add("target_noise", &target_noise_, 0, 10, "TD3: target policy smoothing noise std");
      set_.add("target_clip", &target_clip_, 0, 10, "TD3: clip of the smoothing noise");
      set_.add("policy_delay", &a.policy_delay, 1, 1000, "TD3: critic updates per actor update");
    }
    set_.add("noise", &t.noise_std, 0, 10, "exploration noise std on u (paper: 0.6)");
    set_.add("noise_decay", &t.noise_decay, 0, 1, "noise factor per episode (paper: 0.999)");
    set_.add("actor_lr", &a.actor_lr, 1e-12, 1, "actor learning rate (Adam)");
    set_.add("critic_lr", &a.critic_lr, 1e-12, 1, "critic learning rate (Adam)");
    set_.add("batch", &batch_, 1, 1 << 20, "minibatch size");
    set_.add("gamma", &gamma_, 0, 1, "discount factor");
    set_.add("tau", &tau_, 1e-9, 1, "soft target update rate");
    set_.add("replay", &replay_, 1, 100000000, "replay capacity (transitions)");
    set_.add("warmup", &warmup_, 0, 100000000, "updates start once the replay holds more than this");
    set_.add("hidden", &o_.hidden, 1, 100000, "width of both hidden layers");
    set_.add("seed", &o_.seed, 0, std::numeric_limits<long>::max(), "training seed");
    set_.add("eval_every", &t.eval_every, 0, 100000000, "episodes between evaluations (0 = none)");
    set_.add("eval_realizations", &t.eval_realizations, 0, 100000, "starts per evaluation");
    set_.add("checkpoint_every", &t.checkpoint_every, 1, 100000000, "episodes between checkpoints");
    set_.add("out", &o_.out, {}, "training folder: train.csv, eval.csv, checkpoint.bin, actor.bin");
    set_.add("resume", &o_.resume, "continue from OUT/checkpoint.bin");
    set_.add("checkpoint", &o_.checkpoint, {}, "actor or checkpoint file to use instead of training");
    set_.add("models_dir", &o_.models_dir, {}, "folder of shipped actors (by world hash)");
    set_.add("cache_dir", &o_.cache_dir, {}, "folder where trained actors are kept and reused; '' = off");
    set_.add("progress", &o_.progress, "progress bar on stderr");
    set_.add("envs", &t.envs, 1, 4096,
             "environments stepped together; one update per joint step (paper: 1)");
    set_.add("final_init", &final_init_, 0, 1,
             "last layers start uniform in +-this (DDPG's 3e-3; 0 = fan-in like the others)");
    set_.add("threads", &threads_, 1, 256, "threads of the network products while training");
    set_.add("profile", &profile_, {"tdctm", "paper", "general"},
             "paper = Algorithm 1 exactly (docs/model.md sections 6-7); tdctm = the options that "
             "complete the mission (README); general = tdctm plus the recipe of the shipped "
             "general actor (a fresh world per episode, docs/general.md); an option given "
             "explicitly overrides its profile value");
    set_.add("state", &state_, {"paper", "nearest"},
             "state: the paper's flags and position, or the M nearest unserved GTs as relative "
             "vectors with the UAV's own facts (fixed size)");
    set_.add("nearest", &t.learner.nearest, 1, ddpg::LearnerOptions::kMaxNearest,
             "state=nearest: how many unserved GTs the state lists");
    set_.add("stall", &t.learner.stall, 0, 100000,
             "state=nearest: add min(1, steps since the last service / stall) to the state "
             "(0 = off)");
    set_.add("action", &action_, {"polar", "cartesian"},
             "actor output read as (v, pitch, heading) (paper) or as a displacement (dx, dy, dz)");
    set_.add("stay_inside", &t.learner.stay_inside,
             "action=cartesian: cut a move that would leave the flight box back to its face "
             "(docs/general.md)");
    set_.add("rotate", &t.learner.rotate,
             "state=nearest, action=cartesian: GT vectors and the action's horizontal part in a "
             "frame turned toward the nearest unserved GT (docs/general.md)");
    if (kind_ == Kind::kPathAssisted) {
    set_.add("los", &t.learner.los,
             "state=nearest: add each listed GT's line-of-sight flag from the city map (docs/general.md)");
    set_.add("path", &t.learner.path,
             "state=nearest: list the unserved GTs in the order of a short open path from the "
             "UAV (nearest neighbour + 2-opt, every step) instead of nearest first; with rotate "
             "the frame turns toward the path's first GT (docs/general.md)");
    set_.add("path_exact", &t.learner.path_exact, 0, ddpg::LearnerOptions::kMaxPathExact,
             "path: the shortest open path (exact, Held-Karp) while at most this many GTs are "
             "unserved, instead of nearest neighbour + 2-opt (0 = off; docs/general.md)");
    set_.add("path_cover", &t.learner.path_cover, 0, ddpg::LearnerOptions::kMaxPathCover,
             "path: while at most this many GTs are unserved, list them in the order of the "
             "shortest tour over spots that serve them (one spot may serve several), and with "
             "approach give each its spot as approach point (0 = off; docs/general.md)");
    set_.add("approach", &t.learner.approach,
             "state=nearest: each listed GT's approach point (the nearest spot in its wake range "
             "that sees it on the city map) in the state; with rotate the frame turns toward the "
             "first one's (docs/general.md)");
    set_.add("lookahead", &t.learner.lookahead,
             "approach and path: each listed GT's approach point on the way to the next listed "
             "one (least way through it) instead of the nearest");
    } else {
      for (const char* k : kPlannerFields)
        set_.refuse(k, "it makes each decision read a planner's output or the city map, and "
                       "solver ddpg decides by its network alone; that is solver ddpg+path "
                       "(rule baseline: path-rule)");
    }
    set_.add("vertical_scale", &t.learner.vertical_scale, 1e-6, 1,
             "action=cartesian: vertical reach per step as a share of a full step");
    set_.add("shaping", &t.learner.shaping, 0, 1e6,
             "weight of the potential-based shaping term (see potential; paper: 0)");
    set_.add("potential", &potential_, {"nearest", "tour"},
             "shaping potential: GTs left and the way to the nearest, or the spanning tree of "
             "the UAV and the GTs left (an estimate of the flight left)");
    set_.add("keep_best", &t.keep_best,
             "deploy the actor of the best evaluation on the trainer's own starts (paper: the last)");
    set_.add("gt_noise_m", &t.gt_noise_m, 0, 1000,
             "train under wrong GT positions: each episode's actor observes GTs moved by a "
             "sigma drawn in [0, gt_noise_m] per axis (as belief.gt_sigma_m moves them) while "
             "the truth is flown and rewards (docs/general.md; 0 = the true positions)");
    set_.add("general", &t.general.on,
             "train over a class of worlds (a fresh city, K and GT layout per episode) and use "
             "the actor for any scenario inside those ranges (state=nearest)");
    set_.add("k_min", &t.general.k_min, 1, 100000, "general=true: smallest K trained on");
    set_.add("k_max", &t.general.k_max, 1, 100000, "general=true: largest K trained on");
    set_.add("cities", &cities_, {},
             "general=true: city presets trained on, joined by '+' (e.g. paper+urban)");
    set_.add("reward", &reward_, {"paper", "time"},
             "reward trained on: the paper's pheromone level and completion bonus, or the "
             "mission's cost (minus the step's duration in flight steps)");
    // What each option changes (OptionSet::tag): untagged options are the algorithm's. The
    // state and action definition and the worlds trained on, then the flight options (how a
    // trained actor's observation is built at flight time, no training changes with them),
    // then the run's plumbing.
    set_.tag({"profile", "state", "nearest", "stall", "action", "stay_inside", "rotate",
              "vertical_scale", "general", "k_min", "k_max", "cities", "gt_noise_m"},
             OptionKind::kDefinition);
    if (kind_ == Kind::kPathAssisted) {
      set_.tag({"los", "path", "approach", "lookahead"}, OptionKind::kDefinition);
      set_.tag({"path_exact", "path_cover"}, OptionKind::kFlight);
    }
    set_.tag({"episodes", "out", "resume", "checkpoint", "models_dir", "cache_dir", "progress",
              "checkpoint_every", "threads"},
             OptionKind::kRun);
    finalize_options();
  }
  // Fills every profile option not given explicitly from the profile (the constructor applies
  // the default profile, so `tdctm solvers` lists its values).
  void finalize_options() override {
    struct Value {
      const char* key;
      std::string paper, tdctm;
    };
    static const Value kProfile[] = {
        {"state", "paper", "nearest"},     {"nearest", "8", "8"},            {"stall", "0", "10"},
        {"action", "polar", "cartesian"},  {"vertical_scale", "0.5", "0.5"},
        {"reward", "paper", "time"},       {"shaping", "0", "1"},
        {"potential", "nearest", "tour"},  {"critic_lr", "0.001", "0.0003"},
        {"envs", "1", "4"},                {"gamma", "0.99", "0.99"},
        {"keep_best", "false", "false"},
        {"eval_realizations", "5", "25"},
    };
    const bool paper = profile_ == "paper";
    for (const auto& v : kProfile)
      if (!set_.was_set(v.key)) set_.set(v.key, paper ? v.paper : v.tdctm, /*explicit_choice=*/false);
    // ddpg+path: the recipe of its shipped general actor (the frame, the box, the path, the
    // approach points on the way on) and the flight options its figures are flown with (the
    // exact path while at most 14 GTs are unserved, the spot tour while at most 10 are).
    static const std::pair<const char*, const char*> kPathProfile[] = {
        {"rotate", "true"},   {"stay_inside", "true"}, {"path", "true"},      {"approach", "true"},
        {"lookahead", "true"}, {"path_exact", "14"},   {"path_cover", "10"}};
    if (kind_ == Kind::kPathAssisted)
      for (const auto& [k, v] : kPathProfile)
        if (!set_.was_set(k)) set_.set(k, v, /*explicit_choice=*/false);
    // profile=general: the training recipe of the shipped general actor of this solver's kind
    // (ddpg: the planner-free one; ddpg+path: trained with 2-opt paths and no spot tour, and
    // flown with path_exact=14, path_cover=10 by plain ddpg+path).
    static const std::pair<const char*, const char*> kGeneral[] = {
        {"general", "true"}, {"rotate", "true"}, {"stay_inside", "true"}, {"keep_best", "true"},
        {"episodes", "10000"}};
    static const std::pair<const char*, const char*> kPathGeneral[] = {
        {"general", "true"}, {"keep_best", "true"}, {"path_exact", "0"}, {"path_cover", "0"},
        {"episodes", "30000"}};
    if (profile_ == "general")
      for (const auto& [k, v] : kind_ == Kind::kPathAssisted ? std::span(kPathGeneral) : std::span(kGeneral))
        if (!set_.was_set(k)) set_.set(k, v, /*explicit_choice=*/false);
    if (!o_.checkpoint.empty()) adopt_definition(o_.checkpoint);
  }
  // A given actor file (checkpoint=FILE) brings its state and action definition and its
  // network width: each of those options not given explicitly takes the file's value. An
  // explicit one that differs, an unreadable file, or a file of the other solver's kind is
  // refused by preflight, which names them.
  void adopt_definition(const std::string& path) {
    nlohmann::json h;
    try {
      h = load_actor_header(path);
    } catch (const std::runtime_error&) {
      return;
    }
    if (!kind_mismatch(h).empty()) return;
    const auto& d = ddpg::identity_defaults();
    // The details a general actor brings (kOwnFields) with the state and action kinds; not
    // the flight options (path_exact, path_cover), nor for ddpg the planner options it refuses.
    std::vector<const char*> keys = {"state", "action", "gt_noise_m"};
    keys.insert(keys.end(), std::begin(kOwnFields), std::end(kOwnFields));
    for (const char* k : keys) {
      if (kind_ == Kind::kNetwork ? is_planner_field(k) : set_.kind(k) == OptionKind::kFlight) continue;
      if (set_.was_set(k)) continue;
      const auto& v = h.contains(k) ? h[k] : d[k];
      set_.set(k, v.is_string() ? v.get<std::string>() : v.dump(), /*explicit_choice=*/false);
    }
    // The hidden layers are one width (hidden=N); a file of another shape is refused later.
    if (!set_.was_set("hidden") && h.contains("hidden") && h["hidden"].is_array() &&
        !h["hidden"].empty() && h["hidden"][0].is_number_integer())
      set_.set("hidden", h["hidden"][0].dump(), /*explicit_choice=*/false);
  }
  Capabilities capabilities() const override {
    return {true, true, o_.train.learner.reads_city_map(), false};
  }
  OptionSet& options() override { return set_; }
  std::string validate_options() const override {
    if (o_.resume && o_.out.empty()) return "resume needs out=FOLDER (where checkpoint.bin is)";
    if (std::string err; !learner_options().is_valid(&err)) return err;
    if (o_.train.general.on) {
      if (state_ != "nearest") return "general=true needs state=nearest (its size does not depend on K)";
      if (o_.train.general.k_min > o_.train.general.k_max)
        return "k_min = " + std::to_string(o_.train.general.k_min) + " is above k_max = " +
               std::to_string(o_.train.general.k_max);
      const auto names = scenario::preset_names();
      for (const auto& c : split_cities())
        if (std::find(names.begin(), names.end(), c) == names.end()) {
          std::string allowed;
          for (const auto& n : names) allowed += (allowed.empty() ? "" : ", ") + n;
          return "cities: unknown preset \"" + c + "\"; allowed: " + allowed + " (joined by '+')";
        }
    }
    if (warmup_ >= replay_) return "warmup (" + std::to_string(warmup_) + ") must be < replay (" + std::to_string(replay_) + ")";
    return "";
  }

  std::string preflight(const env::World& w) const override {
    if (o_.checkpoint.empty()) return "";
    std::ifstream in(o_.checkpoint, std::ios::binary);
    if (!in) return "checkpoint " + o_.checkpoint + ": cannot open the file";
    std::ostringstream ss;
    ss << in.rdbuf();
    const std::string bytes = ss.str();
    try {
      const bool full = bytes.rfind("TDCTMCKP", 0) == 0;
      const auto h = ddpg::parse_file_bytes(bytes, o_.checkpoint, full).first;
      if (const auto m = kind_mismatch(h); !m.empty()) return "checkpoint " + o_.checkpoint + ": " + m;
      if (h.contains("general")) {
        if (const auto m = general_refusal(h, w.params); !m.empty())
          return "checkpoint " + o_.checkpoint + ": a general actor, and this scenario lies outside "
                 "the ranges it was trained on: " + m;
      } else if (h.value("world_hash", std::string("?")) != w.world_hash)
        return "checkpoint " + o_.checkpoint + ": trained for world " +
               h.value("world_hash", std::string("?")) + ", this scenario's world is " +
               w.world_hash + " (another city, GT layout, channel or MDP)";
      if (const auto d = ddpg::definition_mismatch(h, definition_identity(w)); !d.empty())
        return "checkpoint " + o_.checkpoint + ": another state or action definition (" + d +
               "); a file brings its own definition, so leave out the options given against it (its "
               "header: " + h.dump() + ")";
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  }

  // Loads a matching actor (a given file, a shipped or a cached one), or trains one.
  Summary prepare(const env::World& w, const Budget& budget) override {
    resolve();
    Eigen::setNbThreads(threads_);
    struct Restore {
      ~Restore() { Eigen::setNbThreads(1); }
    } restore;
    ddpg::Trainer trainer(w, o_.train, static_cast<std::uint64_t>(o_.seed));
    const auto id = trainer.identity();
    // A general training's world_hash is "general-CLASS" (any world inside its ranges).
    const std::string key = id.value("world_hash", w.world_hash) + "-" + options_key(id) + ".actor";
    if (auto found = find_actor(w, trainer, id, key)) return *found;
    if (o_.resume) {
      trainer.load_checkpoint(o_.out + "/checkpoint.bin");
      if (o_.progress)
        std::cerr << set_.solver() << ": resuming at episode " << trainer.episodes_done() << " from "
                  << o_.out << "/checkpoint.bin\n";
    }
    const std::string because = o_.resume ? "" : why_no_actor(w, id);
    if (!o_.resume && o_.progress) {
      std::cerr << set_.solver() << ": training " << o_.train.episodes << " episodes for world " << w.world_hash
                << ", since " << because
                << ". The bar shows the time left; to fly without training, cap it with --budget "
                   "SECONDS, choose a planner (greedy, aco, ompl), or give an actor with "
                   "checkpoint=FILE\n";
    }
    auto s = train(w, budget, trainer, key);
    if (!o_.resume) s.extra["trained_because"] = because;
    return s;
  }

  // Why no actor could be flown without training: the options asked for a training, or no
  // shipped or cached actor is of this world, and why each shipped general actor does not fit
  // (its kind, its ranges or its definition).
  std::string why_no_actor(const env::World& w, const nlohmann::json& id) const {
    if (!training_options_default())
      return "options that shape a training were given (only run and flight options keep the "
             "shipped actors)";
    std::string out = "no shipped or cached actor is of this world with this definition";
    const auto files = shipped_files("general-");
    if (files.empty()) return out + ", and " + o_.models_dir + " holds no general actor";
    for (const auto& f : files) {
      std::string m;
      try {
        const auto h = load_actor_header(f);
        m = shipped_kind_mismatch(h);
        if (m.empty() && h.contains("general")) m = general_refusal(h, w.params);
        if (m.empty()) m = ddpg::definition_mismatch(h, with_own_fields(id, h));
        if (m.empty() && !same_gt_noise(h, id))
          m = "trained with gt_noise_m = " + h.value("gt_noise_m", nlohmann::json(0.0)).dump() +
              ", asked for " + id.value("gt_noise_m", nlohmann::json(0.0)).dump();
      } catch (const std::runtime_error& e) {
        m = e.what();
      }
      out += "; " + fs::path(f).filename().string() + ": " + (m.empty() ? "fits" : m);
    }
    return out;
  }

  // The actor to fly without training, in order: the given file, a shipped or cached actor of
  // this world and definition, then (with no training option given) a shipped actor of this
  // world trained with other options, and a shipped general actor that may fly it (general_refusal).
  std::optional<Summary> find_actor(const env::World& w, ddpg::Trainer& trainer,
                                    const nlohmann::json& id, const std::string& key) {
    if (!o_.checkpoint.empty()) return use_actor(w, trainer, key, o_.checkpoint, "the given actor");
    if (o_.resume) return std::nullopt;
    if (const auto p = fs::path(o_.models_dir) / key; fs::exists(p))
      return use_actor(w, trainer, key, p.string(), "shipped actor");
    if (const auto p = fs::path(o_.cache_dir) / key; !o_.cache_dir.empty() && fs::exists(p))
      return use_actor(w, trainer, key, p.string(), "cached actor");
    // With no training option given, a shipped actor of this world is used whatever options
    // trained it (they are in its header and printed): the shipped models are the toolkit's
    // answer for the default scenarios. Asking for any training option asks for that training.
    if (!training_options_default()) return std::nullopt;
    if (const auto p = shipped_for_world(w.world_hash, id); !p.empty()) {
      auto r = use_actor(w, trainer, key, p, "shipped actor");
      const auto h = load_actor_header(p);
      std::string differs;
      for (const auto& [k, v] : h.items())
        if (k != "world_hash" && k != "kind" && k != "general" && (!id.contains(k) || id[k] != v))
          differs += (differs.empty() ? "" : ", ") + k + "=" + v.dump();
      if (!differs.empty()) {
        r.message += "; trained with " + differs;
        r.extra["trained_with"] = differs;
        if (o_.progress) std::cerr << set_.solver() << ": the shipped actor was trained with " << differs << "\n";
      }
      return r;
    }
    // No actor of this world: a shipped general actor that may fly it (general_refusal).
    if (const auto p = shipped_general(w.params, id); !p.empty())
      return use_actor(w, trainer, key, p, "shipped actor", /*own_definition=*/true);
    return std::nullopt;
  }

  // Flies the actor file at `path`. The world first (another world's file is refused as such),
  // then the definition; a general actor's world is any inside its ranges. own_definition: a
  // shipped general actor found for an unseen world is flown with the state and action
  // details it was trained with (kOwnFields), whatever this solver's options say.
  Summary use_actor(const env::World& w, ddpg::Trainer& trainer, const std::string& key,
                    const std::string& path, const std::string& what, bool own_definition = false) {
    const auto header = load_actor_header(path);
    if (const auto m = kind_mismatch(header); !m.empty()) throw std::runtime_error(path + ": " + m);
    std::string world = w.world_hash;
    if (header.contains("general")) {
      if (const auto m = general_refusal(header, w.params); !m.empty())
        throw std::runtime_error(path + ": a general actor, and this scenario lies outside the "
                                 "ranges it was trained on: " + m);
      world = header.value("world_hash", std::string("?"));
    }
    auto options = o_.train;
    if (own_definition)
      options.learner = with_own_fields(options.learner, header,
                                        /*keep_flight=*/kind_ == Kind::kPathAssisted);
    // The file is read into a trainer of its own definition (its network's input size).
    std::optional<ddpg::Trainer> own;
    if (own_definition) own.emplace(w, options, static_cast<std::uint64_t>(o_.seed));
    ddpg::Trainer& reader = own ? *own : trainer;
    if (header.value("world_hash", std::string("?")) == world)
      if (const auto d = ddpg::definition_mismatch(header, reader.identity()); !d.empty())
        throw std::runtime_error(path + ": another state or action definition (" + d + ")");
    const auto h = ddpg::load_actor_or_checkpoint(path, reader, world);
    ddpg::Mlp deployed = reader.agent().actor();
    // A full checkpoint of a keep_best training deploys its kept actor, as its actor.bin does.
    if (o_.train.keep_best && h.contains("best")) {
      const auto p = h["best"]["params"].get<std::vector<float>>();
      if (static_cast<Eigen::Index>(p.size()) == deployed.num_params())
        deployed.params() = Eigen::Map<const ddpg::Vector>(p.data(), deployed.num_params());
    }
    actor_ = std::make_shared<ddpg::Mlp>(std::move(deployed));
    learner_ = std::make_shared<ddpg::Learner>(w.params, options.learner);
    Summary s;
    s.progress_label = "episode_return";
    s.message = "using " + what + " " + path + " (world " + w.world_hash + ")";
    if (header.contains("general")) {
      s.message += "; a general actor: " + describe_ranges(header["general"]);
      if (const auto d = ddpg::general_distance(header["general"], w.params); !d.empty()) {
        s.message += "; this scenario lies outside those ranges (" + d + "), and the actor flies "
                     "it as it is: its observation (the nearest unserved GTs, its own state) "
                     "has the same size at any K and reads no map; ddpg:episodes=8000 trains "
                     "one for this world instead";
        s.extra["outside_ranges"] = d;
      }
    }
    // What is flown is this solver's options with the file's own definition: recorded as
    // the run's options (meta.json, SQLite), so they tell what decided; the message names
    // every option the file changed.
    const auto asked = set_.to_json();
    o_.train.learner = options.learner;
    if (own_definition) {
      std::string own_fields;
      const auto flown = set_.to_json();
      for (const auto& [k, v] : flown.items())
        if (asked.contains(k) && asked[k] != v)
          own_fields += (own_fields.empty() ? "" : ", ") + k + "=" + v.dump();
      if (!own_fields.empty()) s.message += "; flown with its own " + own_fields;
    }
    s.extra["actor"] = path;
    s.extra["source"] = what;
    // The seed that trained the actor flown (its header), which compare's train_seed reports.
    if (h.contains("seed") && h["seed"].is_number_integer()) s.extra["train_seed"] = h["seed"];
    s.extra["trained_episodes"] = h.value("episode", -1);
    s.extra["model_key"] = key;
    record_flown(s);
    if (o_.progress) std::cerr << set_.solver() << ": " << s.message << "\n";
    return s;
  }

  // Trains within the budget, caches a finished actor, and says what was done.
  Summary train(const env::World& w, const Budget& budget, ddpg::Trainer& trainer,
                const std::string& key) {
    const int done = trainer.run(budget, o_.out, o_.progress);
    actor_ = std::make_shared<ddpg::Mlp>(trainer.policy_actor());
    learner_ = std::make_shared<ddpg::Learner>(w.params, o_.train.learner);
    if (done >= o_.train.episodes && !o_.cache_dir.empty()) {
      std::error_code ec;
      fs::create_directories(o_.cache_dir, ec);
      trainer.save_policy_actor((fs::path(o_.cache_dir) / key).string());
    }
    Summary s;
    s.progress_label = "episode_return";
    s.status = done >= o_.train.episodes ? Status::kSolved : Status::kTimeout;
    s.iterations = done;
    s.message = std::to_string(done) + " episodes" +
                (done < o_.train.episodes ? " (stopped: " + budget.reason(done) + ")" : "") +
                ", " + std::to_string(static_cast<long>(trainer.env_steps_per_s())) + " env steps/s";
    s.wall_s = budget.elapsed_s();
    for (const auto& r : trainer.log()) s.progress.push_back({r.wall_s, r.episode, r.reward});
    s.extra = {{"episodes", done}, {"env_steps_per_s", trainer.env_steps_per_s()},
               {"model_key", key}, {"train_seed", o_.seed}};
    record_flown(s);
    if (!trainer.evals().empty()) {
      s.extra["last_eval_success_rate"] = trainer.evals().back().success_rate;
      s.extra["last_eval_mission_time_s"] = trainer.evals().back().mission_time_mean_s;
    }
    return s;
  }

  Episode episode(const env::World& w, const env::Realization&) const override {
    if (!actor_) throw std::runtime_error(set_.solver() + ": prepare() has not produced an actor");
    // The mission's own learner (a copy: its planning tables are this mission's workspace).
    struct State {
      std::shared_ptr<const ddpg::Mlp> actor;
      ddpg::MlpWorkspace ws;
      ddpg::Matrix x;
      ddpg::Learner learner;
    };
    auto st = std::make_shared<State>(State{actor_, ddpg::MlpWorkspace(*actor_, 1),
                                            ddpg::Matrix(actor_->in_dim(), 1), *learner_});
    Episode ep;
    // The actor sees the learner's state of the environment (ddpg: no planner, map or channel
    // query; ddpg+path: with the planning pieces its options name); its output is read by the
    // same action map as in training.
    ep.policy = [st](const env::Env& e) {
      st->learner.observe(e, st->x.data());
      const auto& y = ddpg::forward(*st->actor, st->ws, st->x);
      float u[3];
      ddpg::deterministic_action(*st->actor, y.data(), u);  // SAC: tanh of the means
      return st->learner.action(e, u);
    };
    return ep;
  }

 private:
  void resolve() { o_.train = resolved_train(); }
  // "" when an actor file of header h may be flown by this solver, else why not: ddpg flies
  // no actor whose observation reads a planner or the map, ddpg+path only such actors.
  std::string kind_mismatch(const nlohmann::json& h) const {
    if (kind_ == Kind::kNetwork && !planner_free(h))
      return "its observation reads a planner's output or the city map (" + planner_fields(h) +
             "), and solver ddpg decides by its network alone; fly it with solver ddpg+path";
    return "";
  }
  // The options as flown, what made the decisions, and whether the city map was read.
  void record_flown(Summary& s) const {
    s.extra["flown_options"] = set_.to_json();
    s.extra["uses_city_map"] = capabilities().uses_city_map;
    const auto& l = o_.train.learner;
    if (kind_ == Kind::kNetwork) {
      s.decided_by =
          l.state == ddpg::StateKind::kPaper
              ? "network alone (observation: the paper's state, each GT's wake and service flag, "
                "the UAV's position and the pheromone; no planner, no map query)"
              : "network alone (observation: the " + std::to_string(l.nearest) +
                    " nearest unserved GTs' vectors, own state; no planner, no map query)";
    } else {
      std::string parts;
      auto add = [&](bool on, const std::string& what) {
        if (on) parts += (parts.empty() ? "" : ", ") + what;
      };
      add(l.path, "the order of a path over the unserved GTs (nearest neighbour + 2-opt" +
                      std::string(l.path_exact > 0 ? ", Held-Karp while <= " + std::to_string(l.path_exact) + " unserved" : "") + ")");
      add(l.path_cover > 0, "the shortest spot tour while <= " + std::to_string(l.path_cover) + " unserved");
      add(l.approach, "approach points seen on the city map");
      add(l.los, "line-of-sight flags from the city map");
      s.decided_by = "network reading planner output each step: " + (parts.empty() ? "none" : parts);
    }
  }
  // The training options with every field derived from the solver's options.
  ddpg::TrainOptions resolved_train() const {
    ddpg::TrainOptions t = o_.train;
    auto& a = t.agent;
    a.variant = algorithm_;
    a.target_noise_std = static_cast<float>(target_noise_);
    a.target_noise_clip = static_cast<float>(target_clip_);
    a.hidden = {o_.hidden, o_.hidden};
    a.batch_size = batch_;
    a.gamma = static_cast<float>(gamma_);
    a.tau = static_cast<float>(tau_);
    a.replay_capacity = replay_;
    a.warmup = warmup_;
    a.final_layer_init = final_init_;
    t.learner = learner_options();
    t.general.cities = split_cities();
    return t;
  }
  ddpg::LearnerOptions learner_options() const {
    auto l = o_.train.learner;
    l.state = state_ == "nearest" ? ddpg::StateKind::kNearest : ddpg::StateKind::kPaper;
    // The paper's state has no stall feature: the profile's stall value lapses with it (an
    // explicit stall=N with state=paper is refused by LearnerOptions::is_valid).
    if (l.state == ddpg::StateKind::kPaper && !set_.was_set("stall")) l.stall = 0;
    l.action = action_ == "cartesian" ? ddpg::ActionKind::kCartesian : ddpg::ActionKind::kPolar;
    l.reward = reward_ == "time" ? ddpg::RewardKind::kTime : ddpg::RewardKind::kPaper;
    l.potential = potential_ == "tour" ? ddpg::PotentialKind::kTour : ddpg::PotentialKind::kNearest;
    return l;
  }
  // The identity of a training with these options in world w (what a file must match).
  nlohmann::json definition_identity(const env::World& w) const {
    return ddpg::Trainer(w, resolved_train(), static_cast<std::uint64_t>(o_.seed)).identity();
  }
  // True when no option that shapes a training (algorithm and definition, OptionSet::tag)
  // differs from this solver's default. Flight options (path_exact, path_cover) and the run's
  // plumbing do not count: a shipped actor is flown with any value of them.
  bool training_options_default() const {
    const Ddpg def(kind_, algorithm_);
    const auto mine = set_.to_json(), theirs = def.set_.to_json();
    for (const auto& [k, v] : mine.items()) {
      const auto kind = set_.kind(k);
      if ((kind == OptionKind::kAlgorithm || kind == OptionKind::kDefinition) && theirs.at(k) != v)
        return false;
    }
    return true;
  }
  // The first shipped actor (by name) whose file name starts with `prefix` and whose header
  // `accept` takes; unreadable files are no candidates (a file asked for by name is refused
  // loudly elsewhere). "" if none.
  template <class Accept>
  std::string first_shipped(const std::string& prefix, Accept accept) const {
    for (const auto& f : shipped_files(prefix)) {
      try {
        if (accept(load_actor_header(f))) return f;
      } catch (const std::runtime_error&) {
      }
    }
    return "";
  }
  // The actor files (*.actor) under models_dir whose names start with `prefix`, by name.
  std::vector<std::string> shipped_files(const std::string& prefix) const {
    std::error_code ec;
    std::vector<std::string> found;
    for (const auto& e : fs::directory_iterator(o_.models_dir, ec))
      if (e.path().filename().string().rfind(prefix, 0) == 0 && e.path().extension() == ".actor")
        found.push_back(e.path().string());
    std::sort(found.begin(), found.end());
    return found;
  }
  // "" when the general actor of header h may fly world p: inside its ranges, or, for an
  // actor of the planner-free kind flown by ddpg, anywhere in its class of worlds (same
  // channel, UAV, MDP and area): its observation, the nearest unserved GTs and its own state,
  // has the same size at any K and reads no map, so only the distance to the ranges is
  // stated (use_actor). Else the reason.
  std::string general_refusal(const nlohmann::json& h, const scenario::Params& p) const {
    if (kind_ == Kind::kNetwork && planner_free(h)) return ddpg::general_class_mismatch(h["general"], p);
    return ddpg::general_mismatch(h["general"], p);
  }
  // "" when a shipped general actor of header h is of this solver's kind (ddpg: planner-free;
  // ddpg+path: its observation holds the path), else which solver flies it.
  std::string shipped_kind_mismatch(const nlohmann::json& h) const {
    if (kind_ == Kind::kNetwork && !planner_free(h))
      return "a path-assisted actor (solver ddpg+path flies it)";
    if (kind_ == Kind::kPathAssisted && !h.value("path", false))
      return "a planner-free actor (solver ddpg flies it)";
    return "";
  }
  // The shipped actor of this world with this state and action definition, or "".
  std::string shipped_for_world(const std::string& world_hash, const nlohmann::json& id) const {
    return first_shipped(world_hash + "-", [&](const nlohmann::json& h) {
      return ddpg::definition_mismatch(h, id).empty();
    });
  }
  // A shipped general actor (file "general-CLASS-*.actor") of this state and action kind
  // (nearest, cartesian) and network width that may fly the scenario (general_refusal), or "". Its details
  // (kOwnFields) may differ from this solver's options: it is flown with its own
  // (use(..., true)), which also checks that they give the file's state size.
  std::string shipped_general(const scenario::Params& p, const nlohmann::json& id) const {
    return first_shipped("general-" + scenario::world_class_hash(p) + "-", [&](const nlohmann::json& h) {
      return shipped_kind_mismatch(h).empty() && h.contains("general") && general_refusal(h, p).empty() &&
             ddpg::definition_mismatch(h, with_own_fields(id, h)).empty() && same_gt_noise(h, id);
    });
  }
  // Whether the file of header h was trained under the GT noise that `id` asks for (absent =
  // none): plain ddpg never flies an actor trained on wrong GT positions unasked, and
  // gt_noise_m=X names the actor trained for them.
  static bool same_gt_noise(const nlohmann::json& h, const nlohmann::json& id) {
    return h.value("gt_noise_m", 0.0) == id.value("gt_noise_m", 0.0);
  }
  // The details of a state and action definition a general actor brings with it: what the
  // nearest-GT state lists and adds, and how the Cartesian output is turned and cut back.
  static constexpr const char* kOwnFields[] = {"nearest",  "stall",       "los",        "rotate",
                                               "path",     "path_exact",  "path_cover",
                                               "approach", "lookahead",   "stay_inside", "vertical_scale"};
  // `id` with the details (and so the state size) of the file header `h`.
  static nlohmann::json with_own_fields(nlohmann::json id, const nlohmann::json& h) {
    for (const char* k : kOwnFields) {
      if (h.contains(k))
        id[k] = h[k];
      else
        id.erase(k);
    }
    if (h.contains("state_dim")) id["state_dim"] = h["state_dim"];
    return id;
  }
  // Learner options with the details of the file header `h` (absent = the paper's value).
  // keep_flight: path_exact and path_cover stay this solver's (flight options: they change
  // the order the observation lists, not its size or meaning, and no training sets them).
  static ddpg::LearnerOptions with_own_fields(ddpg::LearnerOptions l, const nlohmann::json& h,
                                              bool keep_flight = false) {
    const int exact = l.path_exact, cover = l.path_cover;
    const auto& d = ddpg::identity_defaults();
    l.nearest = h.value("nearest", d["nearest"].get<int>());
    l.stall = h.value("stall", d["stall"].get<int>());
    l.los = h.value("los", d["los"].get<bool>());
    l.rotate = h.value("rotate", d["rotate"].get<bool>());
    l.path = h.value("path", d["path"].get<bool>());
    l.path_exact = h.value("path_exact", d["path_exact"].get<int>());
    l.path_cover = h.value("path_cover", d["path_cover"].get<int>());
    l.approach = h.value("approach", d["approach"].get<bool>());
    l.lookahead = h.value("lookahead", d["lookahead"].get<bool>());
    l.stay_inside = h.value("stay_inside", d["stay_inside"].get<bool>());
    l.vertical_scale = h.value("vertical_scale", d["vertical_scale"].get<double>());
    if (keep_flight) l.path_exact = exact, l.path_cover = cover;
    return l;
  }
  static std::string describe_ranges(const nlohmann::json& r) {
    std::string cities;
    for (const auto& c : r.value("cities", nlohmann::json::array()))
      cities += (cities.empty() ? "" : ", ") + c.value("preset", std::string("?"));
    return "trained on K in [" + std::to_string(r.value("k_min", 0)) + ", " +
           std::to_string(r.value("k_max", 0)) + "], cities " + cities +
           ", fresh GT and city seeds per episode";
  }
  std::vector<std::string> split_cities() const {
    std::vector<std::string> out;
    std::stringstream ss(cities_);
    for (std::string c; std::getline(ss, c, '+');)
      if (!c.empty()) out.push_back(c);
    return out;
  }
  // The identity header of an actor file or of a full checkpoint.
  static nlohmann::json load_actor_header(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    const std::string bytes = ss.str();
    return ddpg::parse_file_bytes(bytes, path, bytes.rfind("TDCTMCKP", 0) == 0).first;
  }
  // A short hash of what shapes a trained actor besides the world (options and seed).
  static std::string options_key(const nlohmann::json& id) {
    nlohmann::json j = id;
    j.erase("world_hash");
    const std::string t = j.dump();
    return util::hex16(util::fnv1a(t)).substr(0, 8);
  }

  Kind kind_;
  ddpg::Variant algorithm_;
  DdpgSolverOptions o_;
  long batch_ = 256, replay_ = 125000, warmup_ = 2000;
  int threads_ = 1;
  std::string profile_ = "tdctm", state_ = "nearest", action_ = "cartesian", reward_ = "paper",
              potential_ = "nearest", cities_ = "paper+urban";
  std::shared_ptr<const ddpg::Learner> learner_;
  double gamma_ = 0.99, tau_ = 0.005, final_init_ = 3e-3;
  double target_noise_ = 0.2, target_clip_ = 0.5;  // TD3's (Fujimoto et al.)
  OptionSet set_;
  std::shared_ptr<const ddpg::Mlp> actor_;
};

}  // namespace

void register_path_rule(Registry& r);

void register_solver_ddpg(Registry& r) {
  r.add("ddpg",
        "DDPG whose network alone decides from the GTs' vectors and its own state (no planner, "
        "no map); loads a shipped or cached actor, or trains one (profile=paper: the paper's "
        "Algorithm 1)",
        [] { return std::make_unique<Ddpg>(Ddpg::Kind::kNetwork); });
  r.add("td3",
        "TD3 (twin critics, target smoothing, delayed actor) with ddpg's observation, action, "
        "reward and training loop: its network alone decides (no planner, no map)",
        [] { return std::make_unique<Ddpg>(Ddpg::Kind::kNetwork, ddpg::Variant::kTd3); });
  r.add("sac",
        "SAC (squashed Gaussian actor, twin critics, automatic entropy tuning) with ddpg's "
        "observation, action, reward and training loop: its network alone decides (no planner, "
        "no map)",
        [] { return std::make_unique<Ddpg>(Ddpg::Kind::kNetwork, ddpg::Variant::kSac); });
  r.add("ddpg+path",
        "Hybrid: DDPG whose observation is a planner's path over the unserved GTs and approach "
        "points from the city map, recomputed every step (rule baseline: path-rule)",
        [] { return std::make_unique<Ddpg>(Ddpg::Kind::kPathAssisted); });
  register_path_rule(r);
}

}  // namespace tdctm::harness
