#include "common.hpp"

#include <algorithm>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <sstream>

#include "tdctm/city/city.hpp"

namespace tdctm::cli {

void add_scenario_options(CLI::App* app, ScenarioArgs& a, bool k_list) {
  app->add_option("--scenario", a.file, "Scenario file (TOML, docs/model.md section 9)");
  a.o_preset = app->add_option("--preset", a.preset,
                               "City preset: paper, suburban, urban, dense-urban, high-rise");
  a.o_K = app->add_option("--K", a.K,
                          k_list ? "Number of GTs; a comma list sweeps it (10,20,30)"
                                 : "Number of GTs");
  a.o_seed = app->add_option("--seed", a.seed, "Seed of the realizations (mission.seed)");
  a.o_city = app->add_option("--city-seed", a.city_seed, "Seed of the city (city.seed)");
  a.o_gt = app->add_option("--gt-seed", a.gt_seed, "Seed of the GT positions (gts.seed)");
  a.o_fading = app->add_option("--fading", a.fading, "Fading mode: rician or los_only");
  a.o_real = app->add_option("--realizations", a.realizations,
                             "Number of realizations (mission.realizations)");
}

long long parse_int(const std::string& flag, const std::string& v, long long lo, long long hi) {
  errno = 0;
  char* end = nullptr;
  const long long x = std::strtoll(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || errno == ERANGE || x < lo || x > hi)
    throw UsageError(flag + " = \"" + v + "\": must be an integer in [" + std::to_string(lo) +
                     ", " + std::to_string(hi) + "]");
  return x;
}

double parse_real(const std::string& flag, const std::string& v) {
  errno = 0;
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(x))
    throw UsageError(flag + " = \"" + v + "\": must be a finite number");
  return x;
}

std::vector<long> seed_list(const std::string& text) {
  std::vector<long> out;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');) {
    const long seed = static_cast<long>(parse_int("--seeds", item, 0, 1LL << 62));
    if (std::find(out.begin(), out.end(), seed) != out.end())
      throw UsageError("--seeds = \"" + text + "\": seed " + item + " is listed twice");
    out.push_back(seed);
  }
  if (out.empty()) throw UsageError("--seeds = \"" + text + "\": give one or more seeds, e.g. 1,2,3");
  return out;
}

std::vector<int> k_values(const ScenarioArgs& a) {
  std::vector<int> out;
  if (!a.o_K || a.o_K->count() == 0) return out;
  std::stringstream ss(a.K);
  std::string item;
  while (std::getline(ss, item, ','))
    out.push_back(static_cast<int>(parse_int("--K", item, 1, 10000)));
  if (out.empty()) throw UsageError("--K = \"" + a.K + "\": give at least one integer >= 1");
  return out;
}

scenario::Overrides overrides_of(const ScenarioArgs& a) {
  scenario::Overrides o;
  if (a.o_preset && a.o_preset->count()) o.preset = a.preset;
  if (a.o_fading && a.o_fading->count()) o.fading = a.fading;
  const auto ks = k_values(a);
  if (!ks.empty()) o.K = ks.front();
  const long long kMax = (1LL << 62);
  if (a.o_seed && a.o_seed->count()) o.seed = parse_int("--seed", a.seed, 0, kMax);
  if (a.o_city && a.o_city->count()) o.city_seed = parse_int("--city-seed", a.city_seed, 0, kMax);
  if (a.o_gt && a.o_gt->count()) o.gt_seed = parse_int("--gt-seed", a.gt_seed, 0, kMax);
  if (a.o_real && a.o_real->count())
    o.realizations = static_cast<int>(parse_int("--realizations", a.realizations, 1, 1000000));
  return o;
}

scenario::Params load(const ScenarioArgs& a) {
  auto p = scenario::load_scenario(a.file, overrides_of(a));
  // The user's GTs against the map (a check the city makes when it is built): here, so that
  // the message names the scenario file the two files came from.
  if (!p.gts.file.empty()) {
    try {
      const city::City c(p);
    } catch (const scenario::ScenarioError& e) {
      throw scenario::ScenarioError((a.file.empty() ? std::string() : a.file + ": ") + e.what());
    }
  }
  return p;
}

void print_json(const nlohmann::json& j) { std::cout << j.dump(2) << '\n'; }

}  // namespace tdctm::cli
