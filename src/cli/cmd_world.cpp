// tdctm city, tdctm inspect, tdctm rollout: the simulator seen from the command line.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "common.hpp"
#include "tdctm/scenario/world_files.hpp"
#include "tdctm/channel/channel.hpp"
#include "tdctm/city/city.hpp"
#include "tdctm/env/actions.hpp"

namespace tdctm::cli {

namespace {

nlohmann::json vec(const Vec3& v) { return nlohmann::json::array({v.x, v.y, v.z}); }

struct CityArgs {
  ScenarioArgs s;
  bool json = false;
};

void run_city(const CityArgs& a) {
  const auto p = load(a.s);
  const city::City c(p);
  const auto hash = scenario::scenario_hash(p);
  if (a.json) {
    nlohmann::json j = c.to_json();
    j["scenario_hash"] = hash;
    // Each GT's D_k (its own from gts.file, else gts.file_size_bits): with "buildings" and
    // "gts" this output reads back as city.file and gts.file.
    j["gt_file_size_bits"] = scenario::gt_file_bits(p, c.gt_count());
    j["params"] = scenario::to_json(p);
    print_json(j);
    return;
  }
  double hmin = 1e300, hmax = 0, hsum = 0;
  for (const auto& x : c.buildings()) {
    hmin = std::min(hmin, x.h);
    hmax = std::max(hmax, x.h);
    hsum += x.h;
  }
  std::printf("scenario %s  preset %s  layout %s\n", hash.c_str(), p.preset.c_str(),
              scenario::to_string(p.city.layout));
  std::printf("area %.1f m x %.1f m, %zu buildings, heights %.1f / %.1f / %.1f m (min/mean/max)\n",
              c.area_m(), c.area_m(), c.buildings().size(), hmin,
              hsum / std::max<size_t>(1, c.buildings().size()), hmax);
  std::printf("%d ground terminals:\n", c.gt_count());
  for (int k = 0; k < c.gt_count(); ++k)
    std::printf("  GT %3d  x %8.2f  y %8.2f\n", k, c.gts()[k].x, c.gts()[k].y);
}

struct InspectArgs {
  ScenarioArgs s;
  std::string uav;
  bool json = false;
};

Vec3 parse_point(const std::string& flag, const std::string& text) {
  std::stringstream ss(text);
  std::string item;
  std::vector<double> v;
  while (std::getline(ss, item, ',')) v.push_back(parse_real(flag, item));
  if (v.size() != 3) throw UsageError(flag + " = \"" + text + "\": give x,y,z in metres");
  return {v[0], v[1], v[2]};
}

void run_inspect(const InspectArgs& a) {
  auto p = load(a.s);
  const Vec3 q = parse_point("--uav", a.uav);
  p.channel.fading = scenario::Fading::kLosOnly;
  const city::City c(p);
  const channel::ChannelModel m(p, c);
  nlohmann::json j;
  j["scenario_hash"] = scenario::scenario_hash(p);
  j["uav"] = vec(q);
  auto& gts = j["gts"] = nlohmann::json::array();
  for (int k = 0; k < c.gt_count(); ++k) {
    const Vec3 w = c.gt(k);
    const bool los = c.los(w, q);
    const double d = dist(q, w);
    const double pl = channel::pathloss_db(d, p.channel.carrier_hz,
                                           los ? p.channel.eta_los_db : p.channel.eta_nlos_db);
    const double rho1 = m.rho1_los_only(q, k, los);
    gts.push_back({{"k", k}, {"los", los}, {"distance_m", d}, {"pathloss_db", pl},
                   {"snr_broadcast_db", 10 * std::log10(rho1)}, {"wakes", rho1 >= m.threshold()}});
  }
  if (a.json) return print_json(j);
  std::printf("scenario %s  UAV at (%.2f, %.2f, %.2f)  fading los_only\n",
              j["scenario_hash"].get<std::string>().c_str(), q.x, q.y, q.z);
  std::printf("%4s %4s %12s %12s %12s %6s\n", "k", "los", "distance_m", "pathloss_db",
              "snr_db", "wakes");
  for (const auto& g : gts)
    std::printf("%4d %4s %12.3f %12.3f %12.3f %6s\n", g["k"].get<int>(),
                g["los"].get<bool>() ? "yes" : "no", g["distance_m"].get<double>(),
                g["pathloss_db"].get<double>(), g["snr_broadcast_db"].get<double>(),
                g["wakes"].get<bool>() ? "yes" : "no");
}

struct RolloutArgs {
  ScenarioArgs s;
  std::string actions;
  int realization = 0;
  bool json = false;
};

void run_rollout(const RolloutArgs& a) {
  const auto p = load(a.s);
  if (a.realization < 0) throw UsageError("--realization must be >= 0");
  std::vector<env::Action> actions;
  try {
    actions = env::read_actions(a.actions);
  } catch (const env::ActionsError& e) {
    throw UsageError(e.what());
  }
  const city::City c(p);
  const channel::ChannelModel m(p, c);
  env::Env e(p, c, m);
  const auto r = env::make_realization(p, c, a.realization);
  e.reset(r);
  nlohmann::json j;
  j["scenario_hash"] = scenario::scenario_hash(p);
  j["realization"] = a.realization;
  j["fading"] = scenario::to_string(p.channel.fading);
  j["start"] = vec(r.start);
  auto& steps = j["steps"] = nlohmann::json::array();
  for (const auto& act : actions) {
    if (e.done()) break;
    const auto& s = e.step(act);
    steps.push_back({{"n", s.n}, {"position", vec(s.position)}, {"moved", s.moved},
                     {"woken", std::vector<int>(s.woken.begin(), s.woken.end())},
                     {"groups", s.groups}, {"hover_s", s.hover_s}, {"duration_s", s.duration_s},
                     {"zeta", s.zeta}, {"reward", s.reward}, {"done", s.done},
                     {"energy_j", s.energy_j}});
  }
  const auto& mt = e.metrics();
  j["metrics"] = {{"success", mt.success}, {"mission_time_s", mt.mission_time_s},
                  {"steps", mt.steps}, {"flight_distance_m", mt.flight_distance_m},
                  {"hover_time_s", mt.hover_time_s}, {"served", mt.served},
                  {"violations", mt.violations}, {"energy_j", mt.energy_j}};
  if (a.json) return print_json(j);
  std::printf("scenario %s  realization %d  fading %s  start (%.2f, %.2f, %.2f)\n",
              j["scenario_hash"].get<std::string>().c_str(), a.realization,
              scenario::to_string(p.channel.fading), r.start.x, r.start.y, r.start.z);
  std::printf("%5s %9s %9s %9s %6s %10s %10s %10s %10s  woken\n", "n", "x", "y", "z", "moved",
              "hover_s", "duration_s", "zeta", "reward");
  for (const auto& s : steps) {
    std::string w;
    for (int k : s["woken"]) w += (w.empty() ? "" : ",") + std::to_string(k);
    std::printf("%5d %9.2f %9.2f %9.2f %6s %10.4f %10.4f %10.3f %10.5f  %s\n", s["n"].get<int>(),
                s["position"][0].get<double>(), s["position"][1].get<double>(),
                s["position"][2].get<double>(), s["moved"].get<bool>() ? "yes" : "no",
                s["hover_s"].get<double>(), s["duration_s"].get<double>(),
                s["zeta"].get<double>(), s["reward"].get<double>(), w.c_str());
  }
  std::printf("success %s  mission_time_s %.3f  steps %d  flight_distance_m %.2f  hover_time_s %.3f"
              "  served %d/%d  violations %d\n",
              mt.success ? "yes" : "no", mt.mission_time_s, mt.steps, mt.flight_distance_m,
              mt.hover_time_s, mt.served, c.gt_count(), mt.violations);
}

}  // namespace

void register_city(CLI::App& app) {
  auto a = std::make_shared<CityArgs>();
  auto* sub = app.add_subcommand("city", "Print the buildings and ground terminals");
  add_scenario_options(sub, a->s);
  sub->add_flag("--json", a->json, "JSON output");
  sub->callback([a] { run_city(*a); });
}

void register_inspect(CLI::App& app) {
  auto a = std::make_shared<InspectArgs>();
  auto* sub = app.add_subcommand("inspect", "Line of sight, path loss and wake-up of every GT "
                                            "from one UAV position (los_only mode)");
  add_scenario_options(sub, a->s);
  sub->add_option("--uav", a->uav, "UAV position x,y,z in metres")->required();
  sub->add_flag("--json", a->json, "JSON output");
  sub->callback([a] { run_inspect(*a); });
}

void register_rollout(CLI::App& app) {
  auto a = std::make_shared<RolloutArgs>();
  auto* sub = app.add_subcommand("rollout", "Play actions (CSV lines v,phi,theta) from a "
                                            "realization's start");
  add_scenario_options(sub, a->s);
  sub->add_option("--actions", a->actions, "CSV file: one v,phi,theta line per step")->required();
  sub->add_option("--realization", a->realization, "Realization index (default 0)");
  sub->add_flag("--json", a->json, "JSON output");
  sub->callback([a] { run_rollout(*a); });
}

}  // namespace tdctm::cli
