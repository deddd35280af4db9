// tdctm cetsp: the planar close-enough TSP of a benchmark instance (plan/cetsp.hpp).
#include <chrono>
#include <cstdio>
#include <memory>

#include "common.hpp"
#include "tdctm/plan/cetsp.hpp"
#include "tdctm/version_info.hpp"

namespace tdctm::cli {

namespace {

struct CetspArgs {
  std::string file, time_limit = "60", seed = "1", rounds = "5000", patience = "1500";
  bool json = false, quiet = false;
};

void run_cetsp(const CetspArgs& a) {
  plan::CetspOptions o;
  o.time_limit_s = parse_real("--time-limit", a.time_limit);
  if (!(o.time_limit_s > 0))
    throw UsageError("--time-limit " + a.time_limit + ": allowed: seconds > 0");
  o.seed = static_cast<std::uint64_t>(parse_int("--seed", a.seed, 0, (1LL << 62)));
  o.rounds = static_cast<int>(parse_int("--rounds", a.rounds, 0, 100000000));
  o.patience = static_cast<int>(parse_int("--patience", a.patience, 0, 100000000));
  const auto in = scenario::load_cetsp(a.file);
  auto last = std::chrono::steady_clock::now();
  auto progress = [&](int round, double len) {
    const auto now = std::chrono::steady_clock::now();
    if (a.quiet || now - last < std::chrono::seconds(2)) return;
    last = now;
    std::fprintf(stderr, "cetsp %s: round %d, length %.4f\n", in.name.c_str(), round, len);
  };
  const auto r = plan::solve_cetsp(in, o, progress);
  // The tool's own check: every disk within 1e-6 (relative) of the tour it prints.
  if (!(r.worst_miss <= 1e-6))
    throw std::logic_error("cetsp: the tour misses a disk by " + std::to_string(r.worst_miss) +
                           " of its radius");
  if (a.json) {
    nlohmann::json pts = nlohmann::json::array();
    for (const auto& p : r.points) pts.push_back({p.x, p.y});
    print_json({{"instance", in.name},
                {"targets", in.disks.size()},
                {"length", r.length},
                {"points", pts},
                {"visits", r.visits},
                {"seconds", r.seconds},
                {"rounds", r.rounds},
                {"improving_rounds", r.improving_rounds},
                {"timed_out", r.timed_out},
                {"worst_miss", r.worst_miss},
                {"seed", o.seed},
                {"commit", TDCTM_COMMIT}});
    return;
  }
  std::printf("instance %s  targets %zu  length %.6f  visits %zu  seconds %.2f  rounds %d%s\n",
              in.name.c_str(), in.disks.size(), r.length, r.visits.size(), r.seconds, r.rounds,
              r.timed_out ? " (time limit)" : "");
  for (const auto& p : r.points) std::printf("%.9g %.9g\n", p.x, p.y);
}

}  // namespace

void register_cetsp(CLI::App& app) {
  auto a = std::make_shared<CetspArgs>();
  auto* sub = app.add_subcommand(
      "cetsp", "Solve a planar close-enough TSP instance (Mennell's format): the tour's length, "
               "then the depot, one point per visit, the depot");
  sub->add_option("FILE", a->file, "Instance file")->required();
  sub->add_flag("--json", a->json,
                "JSON output: {\"length\", \"points\" (depot first and last), \"seconds\", ...}");
  sub->add_option("--time-limit", a->time_limit, "Seconds of search at most (default 60)");
  sub->add_option("--seed", a->seed, "Seed of the search's kicks (default 1)");
  sub->add_option("--rounds", a->rounds, "Iterated local search rounds at most (default 5000)");
  sub->add_option("--patience", a->patience,
                  "Stop after this many rounds without improvement (default 1500; 0 = never)");
  sub->add_flag("--quiet", a->quiet, "No progress lines on stderr");
  sub->callback([a] { run_cetsp(*a); });
}

}  // namespace tdctm::cli
