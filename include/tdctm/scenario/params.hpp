// Every parameter of the model (docs/model.md), with its default. The simulator's single source of truth.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace tdctm::scenario {

enum class Layout { kGrid, kClusters };
enum class Fading { kRician, kLosOnly };

// A building read from a user's map (city.file): the closed box [x0, x1] x [y0, y1] x [0, h].
// `where` says where it stood in the file ("line 7", "features[3]"), for messages; it is not
// part of the scenario's identity.
struct BuildingSpec {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0, h = 0;
  std::string where;
};

// A GT read from a user's file (gts.file); file_size_bits 0 = the scenario's gts.file_size_bits.
struct GtSpec {
  double x = 0, y = 0, file_size_bits = 0;
  std::string where;
};

struct CityParams {
  double area_m = 1000.0;            // D
  double built_fraction = 0.3;       // alpha, in (0, 1)
  double buildings_per_km2 = 144.0;  // beta
  double height_scale_m = 50.0;      // lambda: Rayleigh scale
  double height_min_m = 10.0;
  double height_max_m = 50.0;
  Layout layout = Layout::kGrid;
  std::uint64_t seed = 1;
  // city.file: the user's buildings, replacing the generator (the values above other than
  // area_m then have no effect). `file` names it for messages; the contents are the identity.
  std::string file;
  std::vector<BuildingSpec> buildings;
};

struct GtParams {
  int count = 25;                 // K
  double file_size_bits = 20e6;   // D_k (of every GT without its own size)
  std::uint64_t seed = 1;
  // gts.file: the user's GTs, replacing the random draw (count is then their number).
  std::string file;
  std::vector<GtSpec> given;
};

struct ChannelParams {
  double carrier_hz = 2e9;
  double eta_los_db = 0.1;
  double eta_nlos_db = 21.0;
  double rician_factor_db = 15.0;  // G
  int antennas = 12;               // N_t
  double tx_power_dbm = 10.0;      // P, per stream
  double noise_dbm = -75.0;        // sigma^2
  double snr_threshold_db = 0.0;   // rho_th
  double bandwidth_hz = 5e6;       // W
  Fading fading = Fading::kRician;
};

struct UavParams {
  double max_speed_mps = 20.0;  // v_max
  double flight_time_s = 2.5;   // delta_ft
  double z_min_m = 75.0;
  double z_max_m = 125.0;
};

struct MissionParams {
  int max_steps = 200;            // N_max
  double kappa_cov = 10.0;
  double kappa_dis = 2.0;         // pheromone lost per step without service
  double boundary_penalty = 10.0; // P_ob
  int realizations = 25;
  std::uint64_t seed = 1;         // seeds of the realizations (start positions, fading)
};

// Rotary-wing propulsion power (Zeng, Xu & Zhang, "Energy minimization for wireless
// communication with rotary-wing UAV", IEEE TWC 2019, eq. (12)), defaults from its Table I:
//   P(V) = P0 (1 + 3 V^2 / U_tip^2) + Pi (sqrt(1 + V^4 / (4 v0^4)) - V^2 / (2 v0^2))^(1/2)
//          + d0 rho s A V^3 / 2.
// Zeng's model is level flight; climbing adds the potential energy W dz (descending recovers
// nothing), W the weight. Energy is accounting only: it changes no step, reward or state.
struct EnergyParams {
  double blade_power_w = 79.86;        // P0, blade profile power in hover
  double induced_power_w = 88.63;      // Pi, induced power in hover
  double tip_speed_mps = 120.0;        // U_tip
  double induced_velocity_mps = 4.03;  // v0, mean rotor induced velocity in hover
  double fuselage_drag_ratio = 0.6;    // d0
  double air_density = 1.225;          // rho, kg/m^3
  double rotor_solidity = 0.05;        // s
  double rotor_area_m2 = 0.503;        // A
  double weight_n = 20.0;              // W, for the climb term
};

// What the solvers are told (docs/model.md section 10): a belief about the city and the GT
// positions, from which every solver plans, trains and reads its map; every run is flown and
// scored in the truth. The default is the truth.
enum class BeliefMap {
  kTruth,      // the true buildings
  kPerturbed,  // the true city with errors drawn from `seed` (drop, add, height, shift)
  kNone,       // no building map: the city generator's parameters only
};
struct BeliefParams {
  BeliefMap map = BeliefMap::kTruth;
  double drop = 0;           // perturbed: share of the true buildings missing, [0, 1]
  double add = 0;            // perturbed: phantom buildings, as a share of the true count
  double height_sigma = 0;   // perturbed: sigma of the log of each height's factor
  double shift_sigma_m = 0;  // perturbed: sigma of each footprint's shift per axis
  double gt_sigma_m = 0;     // any map: sigma of each believed GT position's error per axis
  std::uint64_t seed = 1;    // the draws of the errors
  // The map the solvers get: kPerturbed also when map = truth and a perturbation is given
  // (belief.drop = 0.1 alone perturbs the true map).
  BeliefMap effective_map() const {
    if (map == BeliefMap::kTruth && (drop > 0 || add > 0 || height_sigma > 0 || shift_sigma_m > 0))
      return BeliefMap::kPerturbed;
    return map;
  }
  // Whether the solvers are told the truth (no map error, no GT error).
  bool is_truth() const { return effective_map() == BeliefMap::kTruth && gt_sigma_m == 0; }
};

struct Params {
  std::string preset = "paper";
  CityParams city;
  GtParams gts;
  ChannelParams channel;
  UavParams uav;
  MissionParams mission;
  EnergyParams energy;
  BeliefParams belief;
};

// Road width between the 3 x 3 clusters of layout "clusters": 5 % of D (50 m for D = 1 km),
// about a four-lane street with sidewalks; no road along the outer edge.
double cluster_road_width_m(const CityParams& c);

// Building count per side for the grid layout: round(sqrt(beta D^2 / 1e6)), at least 1.
int buildings_per_side(const CityParams& c);

const char* to_string(Layout l);
const char* to_string(Fading f);
const char* to_string(BeliefMap m);

// The names of the presets, the paper's first.
std::vector<std::string> preset_names();
// Sets the five city values of a preset; throws ScenarioError for an unknown name.
void apply_preset(Params& p, const std::string& name);

// Canonical, ordered JSON of every parameter (the scenario's identity).
nlohmann::json to_json(const Params& p);
// A stable 64-bit hash (FNV-1a) over the canonical text of every parameter and seed,
// printed as 16 hex digits.
std::string scenario_hash(const Params& p);
// The same without the evaluation settings (mission.realizations, mission.seed): the identity
// of the world a policy is trained in (city, GTs, channel, UAV, MDP). Checkpoints carry it.
std::string world_hash(const Params& p);
// The class of worlds a general policy belongs to: world_hash without the city's generator
// values and seed (and its file), the GT count, seed and positions; the channel, UAV, MDP, area
// and file size stay. Worlds of one class differ only in what a general actor's ranges name.
std::string world_class_hash(const Params& p);
// The belief's identity: "truth", or 16 hex digits over its kind, parameters and seed (with
// the scenario's world hash: the same errors on another world are another belief).
std::string belief_hash(const Params& p);
// The belief in a few words: "truth", "perturbed (drop 0.1, seed 1)", "none, GTs +-10 m".
std::string belief_label(const BeliefParams& b);

}  // namespace tdctm::scenario
