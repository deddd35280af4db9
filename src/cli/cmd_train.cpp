// tdctm train: train a learning solver (ddpg, td3, sac) with a progress bar, logs and checkpoints.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include "common.hpp"
#include "tdctm/harness/compare.hpp"
#include "tdctm/harness/solver.hpp"
#include "tdctm/util/atomic_file.hpp"

namespace tdctm::cli {

namespace {

struct TrainArgs {
  ScenarioArgs s;
  std::string solver = "ddpg";
  std::string episodes;
  std::string out = "out/train";
  bool resume = false;
  double budget_s = 0;
  std::vector<std::string> set;
  std::string seeds;  // one training per seed, into OUT/seed-N
};

void train_one(const TrainArgs& a, const std::string& command_line);

void run_train(const TrainArgs& a, const std::string& command_line) {
  if (a.seeds.empty()) return train_one(a, command_line);
  const auto seeds = seed_list(a.seeds);
  for (size_t i = 0; i < seeds.size(); ++i) {
    TrainArgs one = a;
    one.seeds.clear();
    one.out = a.out + "/seed-" + std::to_string(seeds[i]);
    one.set.push_back("seed=" + std::to_string(seeds[i]));
    std::cout << "training seed " << seeds[i] << " (" << i + 1 << " of " << seeds.size()
              << ") into " << one.out << "\n" << std::flush;
    train_one(one, command_line);
  }
}

void train_one(const TrainArgs& a, const std::string& command_line) {
  const auto p = load(a.s);
  harness::SolverSpec spec;
  try {
    auto specs = harness::parse_solver_list(a.solver);
    if (specs.size() != 1) throw UsageError("--solver: give one solver");
    spec = specs[0];
  } catch (const harness::OptionError& e) {
    throw UsageError(e.what());
  }
  for (const auto& kv : a.set) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0)
      throw UsageError("--set \"" + kv + "\": write KEY=VALUE");
    spec.options.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
  }
  if (!a.episodes.empty())
    spec.options.emplace_back("episodes",
                              std::to_string(parse_int("--episodes", a.episodes, 0, 100000000)));
  spec.options.emplace_back("out", a.out);
  if (a.resume) spec.options.emplace_back("resume", "true");
  spec.options.emplace_back("cache_dir", "");  // train for real, never reuse a cached actor
  spec.options.emplace_back("models_dir", "/nonexistent");
  std::unique_ptr<harness::Solver> solver;
  try {
    solver = harness::registry().create(spec);
  } catch (const harness::OptionError& e) {
    throw UsageError(e.what());
  }
  if (!solver->capabilities().needs_training)
    throw UsageError("--solver " + spec.name + ": this solver does not train");
  if (a.resume && !std::filesystem::exists(a.out + "/checkpoint.bin"))
    throw UsageError("--resume: no checkpoint at " + a.out + "/checkpoint.bin");
  std::error_code ec;
  std::filesystem::create_directories(a.out, ec);
  if (ec) throw UsageError("--out " + a.out + ": cannot create this folder");
  const env::World world(p);
  harness::install_interrupt_handler();
  harness::Budget budget(a.budget_s > 0 ? a.budget_s : harness::Budget::kNoTimeLimit);
  harness::Summary s;
  try {
    s = solver->prepare(world, budget);
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
  nlohmann::json meta = harness::provenance();
  meta["command"] = command_line;
  meta["scenario_hash"] = world.hash;
  meta["world_hash"] = world.world_hash;
  meta["params"] = scenario::to_json(p);
  meta["solver"] = spec.label();
  meta["options"] = solver->options().to_json();
  meta["status"] = harness::to_string(s.status);
  meta["message"] = s.message;
  meta["summary"] = s.extra;
  util::write_file_atomic(a.out + "/meta.json", meta.dump(2) + "\n");
  std::cout << spec.name << ": " << s.brief() << "\nwrote " << a.out
            << "/{train.csv,eval.csv,checkpoint.bin,actor.bin,meta.json}\n";
  if (harness::interrupted() && s.status != harness::Status::kSolved)
    throw Interrupted("stopped after episode " + std::to_string(s.iterations) +
                          "; last checkpoint " + a.out + "/checkpoint.bin written; --resume "
                          "continues",
                      harness::interrupt_exit_code());
}

}  // namespace

void register_train(CLI::App& app, const std::string& command_line) {
  auto a = std::make_shared<TrainArgs>();
  auto* sub = app.add_subcommand("train", "Train a learning solver (ddpg, td3, sac) with checkpoints");
  sub->add_option("--solver", a->solver, "Solver to train, with options (default ddpg)");
  add_scenario_options(sub, a->s);
  sub->add_option("--episodes", a->episodes, "Training episodes (paper: 8000)");
  sub->add_option("--out", a->out, "Folder for train.csv, eval.csv, checkpoints (default out/train)");
  sub->add_flag("--resume", a->resume, "Continue from OUT/checkpoint.bin");
  sub->add_option("--budget", a->budget_s, "Wall-clock limit in seconds (0 = none)");
  sub->add_option("--set", a->set, "Solver option KEY=VALUE (repeatable)");
  sub->add_option("--seeds", a->seeds,
                  "Train one actor per training seed, each into OUT/seed-N (e.g. 1,2,3; "
                  "--resume continues each)");
  sub->callback([a, command_line] { run_train(*a, command_line); });
}

}  // namespace tdctm::cli
