#include "tdctm/scenario/params.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "tdctm/scenario/load.hpp"
#include "tdctm/util/hash.hpp"

namespace tdctm::scenario {

namespace {
struct Preset {
  const char* name;
  double alpha, beta, lambda, h_min, h_max;
};
// docs/model.md section 2: the paper's setting and the ITU-R P.1410 environments.
constexpr Preset kPresets[] = {
    {"paper", 0.3, 144.0, 50.0, 10.0, 50.0},     {"suburban", 0.1, 750.0, 8.0, 0.0, 80.0},
    {"urban", 0.3, 500.0, 15.0, 0.0, 150.0},     {"dense-urban", 0.5, 300.0, 20.0, 0.0, 200.0},
    {"high-rise", 0.5, 300.0, 50.0, 0.0, 500.0},
};

// Doubles as C99 hex floats: exact, locale-free, stable across platforms.
std::string exact(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%a", v);
  return buf;
}
}  // namespace

double cluster_road_width_m(const CityParams& c) { return 0.05 * c.area_m; }

int buildings_per_side(const CityParams& c) {
  const double n = std::round(std::sqrt(c.buildings_per_km2 * c.area_m * c.area_m / 1e6));
  // Clamped before the conversion (a double beyond int's range is undefined behaviour; found
  // by scripts/fuzz): validation refuses anything above 1000 per side anyway.
  if (!(n < 1e9)) return 1000000000;
  return n < 1.0 ? 1 : static_cast<int>(n);
}

const char* to_string(Layout l) { return l == Layout::kGrid ? "grid" : "clusters"; }
const char* to_string(Fading f) { return f == Fading::kRician ? "rician" : "los_only"; }

const char* to_string(BeliefMap m) {
  return m == BeliefMap::kTruth ? "truth" : m == BeliefMap::kPerturbed ? "perturbed" : "none";
}

std::vector<std::string> preset_names() {
  std::vector<std::string> out;
  for (const auto& p : kPresets) out.emplace_back(p.name);
  return out;
}

void apply_preset(Params& p, const std::string& name) {
  for (const auto& pr : kPresets) {
    if (name == pr.name) {
      p.preset = name;
      p.city.built_fraction = pr.alpha;
      p.city.buildings_per_km2 = pr.beta;
      p.city.height_scale_m = pr.lambda;
      p.city.height_min_m = pr.h_min;
      p.city.height_max_m = pr.h_max;
      return;
    }
  }
  std::string allowed;
  for (const auto& pr : kPresets) allowed += std::string(allowed.empty() ? "" : ", ") + pr.name;
  throw ScenarioError("preset: unknown value \"" + name + "\"; allowed: " + allowed);
}

nlohmann::json to_json(const Params& p) {
  nlohmann::ordered_json j;  // ordered: the canonical order of docs/model.md section 9
  j["preset"] = p.preset;
  auto& c = j["city"];
  c["area_m"] = p.city.area_m;
  c["built_fraction"] = p.city.built_fraction;
  c["buildings_per_km2"] = p.city.buildings_per_km2;
  c["height_scale_m"] = p.city.height_scale_m;
  c["height_min_m"] = p.city.height_min_m;
  c["height_max_m"] = p.city.height_max_m;
  c["layout"] = to_string(p.city.layout);
  c["seed"] = p.city.seed;
  if (!p.city.file.empty()) {  // the user's map: named here, its contents in the hash
    c["file"] = p.city.file;
    c["file_buildings"] = p.city.buildings.size();
  }
  auto& g = j["gts"];
  g["count"] = p.gts.count;
  g["file_size_bits"] = p.gts.file_size_bits;
  g["seed"] = p.gts.seed;
  if (!p.gts.file.empty()) g["file"] = p.gts.file;
  auto& ch = j["channel"];
  ch["carrier_hz"] = p.channel.carrier_hz;
  ch["eta_los_db"] = p.channel.eta_los_db;
  ch["eta_nlos_db"] = p.channel.eta_nlos_db;
  ch["rician_factor_db"] = p.channel.rician_factor_db;
  ch["antennas"] = p.channel.antennas;
  ch["tx_power_dbm"] = p.channel.tx_power_dbm;
  ch["noise_dbm"] = p.channel.noise_dbm;
  ch["snr_threshold_db"] = p.channel.snr_threshold_db;
  ch["bandwidth_hz"] = p.channel.bandwidth_hz;
  ch["fading"] = to_string(p.channel.fading);
  auto& u = j["uav"];
  u["max_speed_mps"] = p.uav.max_speed_mps;
  u["flight_time_s"] = p.uav.flight_time_s;
  u["z_min_m"] = p.uav.z_min_m;
  u["z_max_m"] = p.uav.z_max_m;
  auto& m = j["mission"];
  m["max_steps"] = p.mission.max_steps;
  m["kappa_cov"] = p.mission.kappa_cov;
  m["kappa_dis"] = p.mission.kappa_dis;
  m["boundary_penalty"] = p.mission.boundary_penalty;
  m["realizations"] = p.mission.realizations;
  m["seed"] = p.mission.seed;
  auto& e = j["energy"];
  e["blade_power_w"] = p.energy.blade_power_w;
  e["induced_power_w"] = p.energy.induced_power_w;
  e["tip_speed_mps"] = p.energy.tip_speed_mps;
  e["induced_velocity_mps"] = p.energy.induced_velocity_mps;
  e["fuselage_drag_ratio"] = p.energy.fuselage_drag_ratio;
  e["air_density"] = p.energy.air_density;
  e["rotor_solidity"] = p.energy.rotor_solidity;
  e["rotor_area_m2"] = p.energy.rotor_area_m2;
  e["weight_n"] = p.energy.weight_n;
  auto& b = j["belief"];
  b["map"] = to_string(p.belief.map);
  b["drop"] = p.belief.drop;
  b["add"] = p.belief.add;
  b["height_sigma"] = p.belief.height_sigma;
  b["shift_sigma_m"] = p.belief.shift_sigma_m;
  b["gt_sigma_m"] = p.belief.gt_sigma_m;
  b["seed"] = p.belief.seed;
  return nlohmann::json::parse(j.dump());
}

namespace {
enum class HashOf { kScenario, kWorld, kClass };

std::string belief_text(const BeliefParams& b) {
  return std::string(to_string(b.effective_map())) + "," + exact(b.drop) + "," + exact(b.add) +
         "," + exact(b.height_sigma) + "," + exact(b.shift_sigma_m) + "," + exact(b.gt_sigma_m) +
         "," + std::to_string(b.seed);
}

std::string hash_text(const Params& p, HashOf what) {
  const bool with_evaluation = what == HashOf::kScenario;
  // The canonical text lists every value in a fixed order, doubles as exact hex floats.
  const auto& c = p.city;
  const auto& ch = p.channel;
  std::string t = what == HashOf::kClass ? "tdctm-world-class-v1" : "tdctm-scenario-v1";
  auto add = [&](const char* k, const std::string& v) { (((t += ';') += k) += '=') += v; };
  // The preset's name is a label for values listed below; it is not hashed itself.
  add("city.area_m", exact(c.area_m));
  if (what == HashOf::kClass) {
    // A class of worlds: everything but the city's generator and seed, the GT count, seed and
    // positions (what a general policy's ranges name instead).
    add("gts.file_size_bits", exact(p.gts.file_size_bits));
  } else {
    add("city.built_fraction", exact(c.built_fraction));
    add("city.buildings_per_km2", exact(c.buildings_per_km2));
    add("city.height_scale_m", exact(c.height_scale_m));
    add("city.height_min_m", exact(c.height_min_m));
    add("city.height_max_m", exact(c.height_max_m));
    add("city.layout", to_string(c.layout));
    add("city.seed", std::to_string(c.seed));
    add("gts.count", std::to_string(p.gts.count));
    add("gts.file_size_bits", exact(p.gts.file_size_bits));
    add("gts.seed", std::to_string(p.gts.seed));
    // The user's world files by content (not by name: a moved file is the same world); absent
    // from the text without them, so that every generated world keeps its hash.
    if (!c.file.empty()) {
      std::string v = std::to_string(c.buildings.size());
      for (const auto& b : c.buildings)
        for (double x : {b.x0, b.y0, b.x1, b.y1, b.h}) (v += ',') += exact(x);
      add("city.buildings", v);
    }
    if (!p.gts.file.empty()) {
      std::string v = std::to_string(p.gts.given.size());
      for (const auto& g : p.gts.given)
        for (double x : {g.x, g.y, g.file_size_bits}) (v += ',') += exact(x);
      add("gts.given", v);
    }
  }
  add("channel.carrier_hz", exact(ch.carrier_hz));
  add("channel.eta_los_db", exact(ch.eta_los_db));
  add("channel.eta_nlos_db", exact(ch.eta_nlos_db));
  add("channel.rician_factor_db", exact(ch.rician_factor_db));
  add("channel.antennas", std::to_string(ch.antennas));
  add("channel.tx_power_dbm", exact(ch.tx_power_dbm));
  add("channel.noise_dbm", exact(ch.noise_dbm));
  add("channel.snr_threshold_db", exact(ch.snr_threshold_db));
  add("channel.bandwidth_hz", exact(ch.bandwidth_hz));
  add("channel.fading", to_string(ch.fading));
  add("uav.max_speed_mps", exact(p.uav.max_speed_mps));
  add("uav.flight_time_s", exact(p.uav.flight_time_s));
  add("uav.z_min_m", exact(p.uav.z_min_m));
  add("uav.z_max_m", exact(p.uav.z_max_m));
  add("mission.max_steps", std::to_string(p.mission.max_steps));
  add("mission.kappa_cov", exact(p.mission.kappa_cov));
  add("mission.kappa_dis", exact(p.mission.kappa_dis));
  add("mission.boundary_penalty", exact(p.mission.boundary_penalty));
  if (with_evaluation) {
    add("mission.realizations", std::to_string(p.mission.realizations));
    add("mission.seed", std::to_string(p.mission.seed));
    // Energy is accounting of the runs, not part of the MDP: in the scenario's hash, not in the
    // world's (a policy trained before the energy model still belongs to its world).
    const auto& e = p.energy;
    add("energy.blade_power_w", exact(e.blade_power_w));
    add("energy.induced_power_w", exact(e.induced_power_w));
    add("energy.tip_speed_mps", exact(e.tip_speed_mps));
    add("energy.induced_velocity_mps", exact(e.induced_velocity_mps));
    add("energy.fuselage_drag_ratio", exact(e.fuselage_drag_ratio));
    add("energy.air_density", exact(e.air_density));
    add("energy.rotor_solidity", exact(e.rotor_solidity));
    add("energy.rotor_area_m2", exact(e.rotor_area_m2));
    add("energy.weight_n", exact(e.weight_n));
    // What the solvers are told: part of the scenario (its runs differ), not of the world (the
    // truth they are flown in). Absent from the text for the truth, so that every scenario of
    // the truth keeps its hash.
    if (!p.belief.is_truth()) add("belief", belief_text(p.belief));
  }
  return util::hex16(util::fnv1a(t));
}
}  // namespace

std::string scenario_hash(const Params& p) { return hash_text(p, HashOf::kScenario); }
std::string world_hash(const Params& p) { return hash_text(p, HashOf::kWorld); }

std::string belief_hash(const Params& p) {
  if (p.belief.is_truth()) return "truth";
  return util::hex16(util::fnv1a("tdctm-belief-v1;" + world_hash(p) + ";" + belief_text(p.belief)));
}

std::string belief_label(const BeliefParams& b) {
  if (b.is_truth()) return "truth";
  auto num = [](double v) {
    std::ostringstream o;
    o << v;
    return o.str();
  };
  std::string out = to_string(b.effective_map());
  std::string errs;
  auto part = [&](const char* k, double v) {
    if (v > 0) errs += (errs.empty() ? "" : ", ") + std::string(k) + " " + num(v);
  };
  if (b.effective_map() == BeliefMap::kPerturbed) {
    part("drop", b.drop);
    part("add", b.add);
    part("height_sigma", b.height_sigma);
    part("shift_sigma_m", b.shift_sigma_m);
  }
  part("gt_sigma_m", b.gt_sigma_m);
  if (b.effective_map() != BeliefMap::kNone || b.gt_sigma_m > 0) errs += ", seed " + std::to_string(b.seed);
  return errs.empty() ? out : out + " (" + errs + ")";
}
std::string world_class_hash(const Params& p) { return hash_text(p, HashOf::kClass); }

}  // namespace tdctm::scenario
