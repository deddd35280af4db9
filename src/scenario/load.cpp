#include <algorithm>
#include "tdctm/scenario/load.hpp"
#include "tdctm/scenario/world_files.hpp"

#include <cerrno>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <toml.hpp>

namespace tdctm::scenario {

namespace {

enum class Kind { kReal, kInt, kSeed, kLayout, kFading, kFile, kBeliefMap };

// One settable parameter: its dotted key and where it lives in Params.
struct Field {
  const char* key;
  Kind kind;
  std::function<void*(Params&)> ref;
};

template <class T>
std::function<void*(Params&)> at(T Params::*sec, auto member) {
  return [sec, member](Params& p) -> void* { return &((p.*sec).*member); };
}

const std::vector<Field>& fields() {
  static const std::vector<Field> f = {
      {"city.area_m", Kind::kReal, at(&Params::city, &CityParams::area_m)},
      {"city.built_fraction", Kind::kReal, at(&Params::city, &CityParams::built_fraction)},
      {"city.buildings_per_km2", Kind::kReal, at(&Params::city, &CityParams::buildings_per_km2)},
      {"city.height_scale_m", Kind::kReal, at(&Params::city, &CityParams::height_scale_m)},
      {"city.height_min_m", Kind::kReal, at(&Params::city, &CityParams::height_min_m)},
      {"city.height_max_m", Kind::kReal, at(&Params::city, &CityParams::height_max_m)},
      {"city.layout", Kind::kLayout, at(&Params::city, &CityParams::layout)},
      {"city.seed", Kind::kSeed, at(&Params::city, &CityParams::seed)},
      {"city.file", Kind::kFile, at(&Params::city, &CityParams::file)},
      {"gts.count", Kind::kInt, at(&Params::gts, &GtParams::count)},
      {"gts.file_size_bits", Kind::kReal, at(&Params::gts, &GtParams::file_size_bits)},
      {"gts.seed", Kind::kSeed, at(&Params::gts, &GtParams::seed)},
      {"gts.file", Kind::kFile, at(&Params::gts, &GtParams::file)},
      {"channel.carrier_hz", Kind::kReal, at(&Params::channel, &ChannelParams::carrier_hz)},
      {"channel.eta_los_db", Kind::kReal, at(&Params::channel, &ChannelParams::eta_los_db)},
      {"channel.eta_nlos_db", Kind::kReal, at(&Params::channel, &ChannelParams::eta_nlos_db)},
      {"channel.rician_factor_db", Kind::kReal,
       at(&Params::channel, &ChannelParams::rician_factor_db)},
      {"channel.antennas", Kind::kInt, at(&Params::channel, &ChannelParams::antennas)},
      {"channel.tx_power_dbm", Kind::kReal, at(&Params::channel, &ChannelParams::tx_power_dbm)},
      {"channel.noise_dbm", Kind::kReal, at(&Params::channel, &ChannelParams::noise_dbm)},
      {"channel.snr_threshold_db", Kind::kReal,
       at(&Params::channel, &ChannelParams::snr_threshold_db)},
      {"channel.bandwidth_hz", Kind::kReal, at(&Params::channel, &ChannelParams::bandwidth_hz)},
      {"channel.fading", Kind::kFading, at(&Params::channel, &ChannelParams::fading)},
      {"uav.max_speed_mps", Kind::kReal, at(&Params::uav, &UavParams::max_speed_mps)},
      {"uav.flight_time_s", Kind::kReal, at(&Params::uav, &UavParams::flight_time_s)},
      {"uav.z_min_m", Kind::kReal, at(&Params::uav, &UavParams::z_min_m)},
      {"uav.z_max_m", Kind::kReal, at(&Params::uav, &UavParams::z_max_m)},
      {"mission.max_steps", Kind::kInt, at(&Params::mission, &MissionParams::max_steps)},
      {"mission.kappa_cov", Kind::kReal, at(&Params::mission, &MissionParams::kappa_cov)},
      {"mission.kappa_dis", Kind::kReal, at(&Params::mission, &MissionParams::kappa_dis)},
      {"mission.boundary_penalty", Kind::kReal,
       at(&Params::mission, &MissionParams::boundary_penalty)},
      {"mission.realizations", Kind::kInt, at(&Params::mission, &MissionParams::realizations)},
      {"mission.seed", Kind::kSeed, at(&Params::mission, &MissionParams::seed)},
      {"energy.blade_power_w", Kind::kReal, at(&Params::energy, &EnergyParams::blade_power_w)},
      {"energy.induced_power_w", Kind::kReal, at(&Params::energy, &EnergyParams::induced_power_w)},
      {"energy.tip_speed_mps", Kind::kReal, at(&Params::energy, &EnergyParams::tip_speed_mps)},
      {"energy.induced_velocity_mps", Kind::kReal,
       at(&Params::energy, &EnergyParams::induced_velocity_mps)},
      {"energy.fuselage_drag_ratio", Kind::kReal,
       at(&Params::energy, &EnergyParams::fuselage_drag_ratio)},
      {"energy.air_density", Kind::kReal, at(&Params::energy, &EnergyParams::air_density)},
      {"energy.rotor_solidity", Kind::kReal, at(&Params::energy, &EnergyParams::rotor_solidity)},
      {"energy.rotor_area_m2", Kind::kReal, at(&Params::energy, &EnergyParams::rotor_area_m2)},
      {"energy.weight_n", Kind::kReal, at(&Params::energy, &EnergyParams::weight_n)},
      {"belief.map", Kind::kBeliefMap, at(&Params::belief, &BeliefParams::map)},
      {"belief.drop", Kind::kReal, at(&Params::belief, &BeliefParams::drop)},
      {"belief.add", Kind::kReal, at(&Params::belief, &BeliefParams::add)},
      {"belief.height_sigma", Kind::kReal, at(&Params::belief, &BeliefParams::height_sigma)},
      {"belief.shift_sigma_m", Kind::kReal, at(&Params::belief, &BeliefParams::shift_sigma_m)},
      {"belief.gt_sigma_m", Kind::kReal, at(&Params::belief, &BeliefParams::gt_sigma_m)},
      {"belief.seed", Kind::kSeed, at(&Params::belief, &BeliefParams::seed)},
  };
  return f;
}

const Field* find_field(const std::string& key) {
  for (const auto& f : fields())
    if (key == f.key) return &f;
  return nullptr;
}

// The shortest text that reads back as v ("0.1", not 0.10000000000000001).
std::string fmt(double v) {
  std::string out;
  for (int precision : {15, 16, 17}) {
    std::ostringstream os;
    os.precision(precision);
    os << v;
    out = os.str();
    if (std::strtod(out.c_str(), nullptr) == v) break;
  }
  return out;
}

[[noreturn]] void fail(const std::string& key, const std::string& value, const std::string& what) {
  throw ScenarioError(key + " = " + value + ": " + what);
}

// Stores a value into a field, checking its type; range checks are validate()'s.
void assign_real(const Field& f, Params& p, double v, const std::string& shown) {
  if (!std::isfinite(v)) fail(f.key, shown, "must be a finite number");
  *static_cast<double*>(f.ref(p)) = v;
}

void assign_int(const Field& f, Params& p, long long v, const std::string& shown) {
  if (f.kind == Kind::kSeed) {
    if (v < 0) fail(f.key, shown, "a seed must be an integer >= 0");
    *static_cast<std::uint64_t*>(f.ref(p)) = static_cast<std::uint64_t>(v);
    return;
  }
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
    fail(f.key, shown, "out of the range of a 32-bit integer");
  *static_cast<int*>(f.ref(p)) = static_cast<int>(v);
}

void assign_text(const Field& f, Params& p, const std::string& v) {
  if (f.kind == Kind::kFile) {
    if (v.empty()) fail(f.key, "\"\"", "must name a file");
    *static_cast<std::string*>(f.ref(p)) = v;  // read by the caller (parse_scenario, set_by_name)
    return;
  }
  if (f.kind == Kind::kLayout) {
    if (v == "grid")
      *static_cast<Layout*>(f.ref(p)) = Layout::kGrid;
    else if (v == "clusters")
      *static_cast<Layout*>(f.ref(p)) = Layout::kClusters;
    else
      fail(f.key, "\"" + v + "\"", "allowed: \"grid\", \"clusters\"");
    return;
  }
  if (f.kind == Kind::kBeliefMap) {
    if (v == "truth")
      *static_cast<BeliefMap*>(f.ref(p)) = BeliefMap::kTruth;
    else if (v == "perturbed")
      *static_cast<BeliefMap*>(f.ref(p)) = BeliefMap::kPerturbed;
    else if (v == "none")
      *static_cast<BeliefMap*>(f.ref(p)) = BeliefMap::kNone;
    else
      fail(f.key, "\"" + v + "\"", "allowed: \"truth\", \"perturbed\", \"none\"");
    return;
  }
  if (v == "rician")
    *static_cast<Fading*>(f.ref(p)) = Fading::kRician;
  else if (v == "los_only")
    *static_cast<Fading*>(f.ref(p)) = Fading::kLosOnly;
  else
    fail(f.key, "\"" + v + "\"", "allowed: \"rician\", \"los_only\"");
}

const char* kind_name(Kind k) {
  switch (k) {
    case Kind::kReal: return "a number";
    case Kind::kInt: return "an integer";
    case Kind::kSeed: return "an integer >= 0";
    case Kind::kFile: return "a string (a file name)";
    default: return "a string";
  }
}

void assign_toml(const Field& f, Params& p, const toml::value& v) {
  const std::string shown = toml::format(v);
  switch (f.kind) {
    case Kind::kReal:
      if (v.is_floating()) return assign_real(f, p, v.as_floating(), shown);
      if (v.is_integer()) return assign_real(f, p, static_cast<double>(v.as_integer()), shown);
      break;
    case Kind::kInt:
    case Kind::kSeed:
      if (v.is_integer()) return assign_int(f, p, v.as_integer(), shown);
      break;
    default:
      if (v.is_string()) return assign_text(f, p, v.as_string().str);
      break;
  }
  fail(f.key, shown, std::string("wrong type; must be ") + kind_name(f.kind));
}

void check_range(const std::string& key, double v, double lo, double hi, bool lo_open,
                 bool hi_open, const std::string& allowed) {
  const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  if (!ok) fail(key, fmt(v), "allowed: " + allowed);
}

constexpr double kInf = std::numeric_limits<double>::infinity();

// The user's GTs and buildings against the rest of the scenario: inside the area, the GT count
// theirs, footprints not overlapping (touching is allowed). A GT inside a building is the
// city's check (the buildings may be generated).
void validate_given(const Params& p) {
  const double d = p.city.area_m;
  const auto& g = p.gts.given;
  if (!g.empty()) {
    if (p.gts.count != static_cast<int>(g.size()))
      fail("gts.count", std::to_string(p.gts.count),
           "the GTs come from gts.file \"" + p.gts.file + "\", which lists " +
               std::to_string(g.size()) + "; with a GT file, leave gts.count (and --K) out");
    for (const auto& x : g)
      if (!(x.x >= 0 && x.x <= d && x.y >= 0 && x.y <= d))
        throw ScenarioError("gts.file = \"" + p.gts.file + "\": " + x.where + ": GT at (" +
                            fmt(x.x) + ", " + fmt(x.y) + ") is outside the area [0, " + fmt(d) +
                            "] x [0, " + fmt(d) + "] (city.area_m)");
  }
  const auto& b = p.city.buildings;
  if (b.empty()) return;
  const std::string src = "city.file = \"" + p.city.file + "\": ";
  for (const auto& x : b)
    if (!(x.x0 >= 0 && x.y0 >= 0 && x.x1 <= d && x.y1 <= d))
      throw ScenarioError(src + x.where + ": building [" + fmt(x.x0) + ", " + fmt(x.x1) + "] x [" +
                          fmt(x.y0) + ", " + fmt(x.y1) + "] reaches outside the area [0, " +
                          fmt(d) + "]^2 (city.area_m)");
  // Overlapping footprints (interiors meet): a sweep over x0.
  std::vector<int> idx(b.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<int>(i);
  std::sort(idx.begin(), idx.end(), [&](int i, int j) { return b[i].x0 < b[j].x0; });
  for (size_t a = 0; a < idx.size(); ++a)
    for (size_t c = a + 1; c < idx.size() && b[idx[c]].x0 < b[idx[a]].x1; ++c) {
      const auto &u = b[idx[a]], &v = b[idx[c]];
      if (v.y0 < u.y1 && u.y0 < v.y1) {
        const auto& first = idx[a] < idx[c] ? u : v;
        const auto& second = idx[a] < idx[c] ? v : u;
        throw ScenarioError(src + second.where + ": its footprint overlaps that of " +
                            first.where + "; footprints may touch but not overlap");
      }
    }
}

}  // namespace

void validate(const Params& p) {
  const auto& c = p.city;
  auto pos = [](const char* k, double v) { check_range(k, v, 0, kInf, true, true, "> 0"); };
  check_range("city.area_m", c.area_m, 0, 1e5, true, false, "in (0, 100000] (m)");
  check_range("city.built_fraction", c.built_fraction, 0, 1, true, true, "in (0, 1)");
  pos("city.buildings_per_km2", c.buildings_per_km2);
  pos("city.height_scale_m", c.height_scale_m);
  check_range("city.height_min_m", c.height_min_m, 0, kInf, false, true, ">= 0");
  check_range("city.height_max_m", c.height_max_m, c.height_min_m, kInf, false, true,
              ">= city.height_min_m (" + fmt(c.height_min_m) + ")");
  const int n = buildings_per_side(c);
  if (n > 1000)
    fail("city.buildings_per_km2", fmt(c.buildings_per_km2),
         "gives " + std::to_string(n) + " buildings per side; at most 1000 allowed");
  if (c.layout == Layout::kClusters) {
    const int m = std::max(1, static_cast<int>(std::lround(n / 3.0)));
    const double cluster = (c.area_m - 2 * cluster_road_width_m(c)) / 3.0;
    const double side = std::sqrt(c.built_fraction * c.area_m * c.area_m / (9.0 * m * m));
    if (side >= cluster / m)
      fail("city.built_fraction", fmt(c.built_fraction),
           "too large for layout \"clusters\": buildings of side " + fmt(side) +
               " m do not fit a cluster pitch of " + fmt(cluster / m) + " m");
  }
  if (p.gts.count < 1 || p.gts.count > 10000)
    fail("gts.count", std::to_string(p.gts.count), "allowed: 1 to 10000");
  pos("gts.file_size_bits", p.gts.file_size_bits);
  validate_given(p);

  const auto& ch = p.channel;
  pos("channel.carrier_hz", ch.carrier_hz);
  check_range("channel.eta_los_db", ch.eta_los_db, 0, kInf, false, true, ">= 0");
  check_range("channel.eta_nlos_db", ch.eta_nlos_db, 0, kInf, false, true, ">= 0");
  check_range("channel.rician_factor_db", ch.rician_factor_db, -100, 100, false, false,
              "in [-100, 100]");
  if (ch.antennas < 1 || ch.antennas > 256)
    fail("channel.antennas", std::to_string(ch.antennas), "allowed: 1 to 256");
  check_range("channel.tx_power_dbm", ch.tx_power_dbm, -100, 100, false, false, "in [-100, 100]");
  check_range("channel.noise_dbm", ch.noise_dbm, -250, 100, false, false, "in [-250, 100]");
  check_range("channel.snr_threshold_db", ch.snr_threshold_db, -100, 100, false, false,
              "in [-100, 100]");
  pos("channel.bandwidth_hz", ch.bandwidth_hz);

  const auto& u = p.uav;
  check_range("uav.max_speed_mps", u.max_speed_mps, 0, kInf, true, true, "> 0");
  pos("uav.flight_time_s", u.flight_time_s);
  check_range("uav.z_min_m", u.z_min_m, 0, kInf, true, true,
              "> 0 (the ground terminals stand at z = 0)");
  check_range("uav.z_max_m", u.z_max_m, u.z_min_m, kInf, true, true,
              "> uav.z_min_m (" + fmt(u.z_min_m) + ")");

  const auto& m = p.mission;
  if (m.max_steps < 1 || m.max_steps > 1000000)
    fail("mission.max_steps", std::to_string(m.max_steps), "allowed: 1 to 1000000");
  pos("mission.kappa_cov", m.kappa_cov);
  check_range("mission.kappa_dis", m.kappa_dis, 0, kInf, false, true, ">= 0");
  check_range("mission.boundary_penalty", m.boundary_penalty, 0, kInf, false, true, ">= 0");
  if (m.realizations < 1 || m.realizations > 1000000)
    fail("mission.realizations", std::to_string(m.realizations), "allowed: 1 to 1000000");

  const auto& e = p.energy;
  check_range("energy.blade_power_w", e.blade_power_w, 0, kInf, false, true, ">= 0");
  check_range("energy.induced_power_w", e.induced_power_w, 0, kInf, false, true, ">= 0");
  pos("energy.tip_speed_mps", e.tip_speed_mps);
  pos("energy.induced_velocity_mps", e.induced_velocity_mps);
  check_range("energy.fuselage_drag_ratio", e.fuselage_drag_ratio, 0, kInf, false, true, ">= 0");
  check_range("energy.air_density", e.air_density, 0, kInf, false, true, ">= 0");
  check_range("energy.rotor_solidity", e.rotor_solidity, 0, kInf, false, true, ">= 0");
  check_range("energy.rotor_area_m2", e.rotor_area_m2, 0, kInf, false, true, ">= 0");
  check_range("energy.weight_n", e.weight_n, 0, kInf, false, true, ">= 0");

  // The belief (docs/model.md section 10).
  const auto& b = p.belief;
  check_range("belief.drop", b.drop, 0, 1, false, false, "in [0, 1] (a share of the true buildings)");
  check_range("belief.add", b.add, 0, 10, false, false, "in [0, 10] (phantom buildings per true one)");
  check_range("belief.height_sigma", b.height_sigma, 0, 5, false, false,
              "in [0, 5] (sigma of the log of a height factor)");
  check_range("belief.shift_sigma_m", b.shift_sigma_m, 0, c.area_m, false, false,
              "in [0, city.area_m] (m)");
  check_range("belief.gt_sigma_m", b.gt_sigma_m, 0, c.area_m, false, false, "in [0, city.area_m] (m)");
  if (b.map == BeliefMap::kNone)
    for (const auto& [k, v] : {std::pair<const char*, double>{"belief.drop", b.drop},
                               {"belief.add", b.add},
                               {"belief.height_sigma", b.height_sigma},
                               {"belief.shift_sigma_m", b.shift_sigma_m}})
      if (v > 0)
        fail(k, fmt(v), "perturbs a map, and belief.map = \"none\" gives the solvers none "
                        "(use belief.map = \"perturbed\")");
}

void set_by_name(Params& p, const std::string& key, const std::string& value) {
  if (key == "preset") return apply_preset(p, value);
  const Field* f = find_field(key);
  if (!f) {
    std::string allowed = "preset";
    for (const auto& x : fields()) (allowed += ", ") += x.key;
    throw ScenarioError("unknown parameter \"" + key + "\"; known: " + allowed);
  }
  if (f->kind == Kind::kFile) {
    if (key == "gts.file") return load_gts_file(p, value, "");
    return load_city_file(p, value, "");
  }
  if (f->kind == Kind::kLayout || f->kind == Kind::kFading || f->kind == Kind::kBeliefMap)
    return assign_text(*f, p, value);
  errno = 0;
  char* end = nullptr;
  if (f->kind == Kind::kReal) {
    const double v = std::strtod(value.c_str(), &end);
    if (value.empty() || *end != '\0' || errno == ERANGE)
      fail(key, "\"" + value + "\"", "must be a number");
    return assign_real(*f, p, v, value);
  }
  const long long v = std::strtoll(value.c_str(), &end, 10);
  if (value.empty() || *end != '\0' || errno == ERANGE)
    fail(key, "\"" + value + "\"", std::string("must be ") + kind_name(f->kind));
  assign_int(*f, p, v, value);
}

// Where text first breaks UTF-8 (as byte offset), or npos. TOML files are UTF-8, and toml11
// 3.7 reads past its buffer on some invalid sequences inside literal strings (found by
// scripts/fuzz), so the bytes are checked before the parser sees them.
static size_t first_invalid_utf8(const std::string& text) {
  const auto* s = reinterpret_cast<const unsigned char*>(text.data());
  const size_t n = text.size();
  for (size_t i = 0; i < n;) {
    const unsigned c = s[i];
    size_t len;
    unsigned lo = 0x80, hi = 0xbf;  // allowed range of the second byte
    if (c < 0x80) len = 1;
    else if (c >= 0xc2 && c <= 0xdf) len = 2;
    else if (c >= 0xe0 && c <= 0xef) {
      len = 3;
      if (c == 0xe0) lo = 0xa0;       // no overlong forms
      else if (c == 0xed) hi = 0x9f;  // no surrogates
    } else if (c >= 0xf0 && c <= 0xf4) {
      len = 4;
      if (c == 0xf0) lo = 0x90;
      else if (c == 0xf4) hi = 0x8f;  // nothing above U+10FFFF
    } else {
      return i;
    }
    if (i + len > n) return i;
    for (size_t k = 1; k < len; ++k) {
      const unsigned b = s[i + k];
      if (b < (k == 1 ? lo : 0x80) || b > (k == 1 ? hi : 0xbf)) return i;
    }
    i += len;
  }
  return std::string::npos;
}

namespace {
Params parse_in(const std::string& text, const std::string& source, const std::string& base_dir,
                const Overrides& o) {
  if (const size_t bad = first_invalid_utf8(text); bad != std::string::npos) {
    const auto line = 1 + std::count(text.begin(), text.begin() + bad, '\n');
    throw ScenarioError(source + ": line " + std::to_string(line) + ", byte " +
                        std::to_string(bad + 1) +
                        ": not valid UTF-8 (a TOML file must be UTF-8 text)");
  }
  toml::value root;
  try {
    std::istringstream is(text);
    root = toml::parse(is, source);
  } catch (const std::exception& e) {
    throw ScenarioError(source + ": not a valid TOML file:\n" + e.what());
  }
  Params p;
  if (!root.is_table()) throw ScenarioError(source + ": top level must be a table");
  const auto& top = root.as_table();

  // The preset comes first, so that file keys override its values.
  std::string preset = "paper";
  if (auto it = top.find("preset"); it != top.end()) {
    if (!it->second.is_string())
      fail("preset", toml::format(it->second), "wrong type; must be a string");
    preset = it->second.as_string().str;
  }
  if (o.preset) {
    apply_preset(p, *o.preset);
  } else {
    try {
      apply_preset(p, preset);
    } catch (const ScenarioError& e) {
      throw ScenarioError(source + ": " + e.what());
    }
  }

  for (const auto& [section, sv] : top) {
    if (section == "preset") continue;
    if (section == "solvers") continue;  // solver options: read by the harness
    const bool known = section == "city" || section == "gts" || section == "channel" ||
                       section == "uav" || section == "mission" || section == "energy" ||
                       section == "belief";
    if (!known)
      throw ScenarioError(source + ": unknown key \"" + section +
                          "\"; allowed: preset, [city], [gts], [channel], [uav], [mission], "
                          "[energy], [belief], [solvers.NAME]");
    if (!sv.is_table())
      throw ScenarioError(source + ": " + section + " = " + toml::format(sv) +
                          ": must be a table ([" + section + "])");
    for (const auto& [k, v] : sv.as_table()) {
      const std::string key = section + "." + k;
      const Field* f = find_field(key);
      if (!f) {
        std::string allowed;
        for (const auto& x : fields())
          if (std::string(x.key).rfind(section + ".", 0) == 0)
            allowed += std::string(allowed.empty() ? "" : ", ") + (x.key + section.size() + 1);
        throw ScenarioError(source + ": unknown key \"" + key + "\"; allowed in [" + section +
                            "]: " + allowed);
      }
      try {
        assign_toml(*f, p, v);
      } catch (const ScenarioError& e) {
        throw ScenarioError(source + ": " + e.what());
      }
    }
  }
  // A count asked for (the file's gts.count, or --K), checked against a GT file's below.
  std::optional<int> count_asked;
  if (auto g = top.find("gts"); g != top.end() && g->second.as_table().count("count"))
    count_asked = p.gts.count;
  if (o.K) p.gts.count = *o.K, count_asked = *o.K;
  if (o.seed) p.mission.seed = *o.seed;
  if (o.city_seed) p.city.seed = *o.city_seed;
  if (o.gt_seed) p.gts.seed = *o.gt_seed;
  if (o.realizations) p.mission.realizations = *o.realizations;
  if (o.fading) set_by_name(p, "channel.fading", *o.fading);
  try {
    // The user's world files, relative to the scenario file's folder.
    if (!p.city.file.empty()) load_city_file(p, p.city.file, base_dir);
    if (!p.gts.file.empty()) {
      load_gts_file(p, p.gts.file, base_dir);
      if (count_asked && *count_asked != p.gts.count)
        fail(o.K ? "--K" : "gts.count", std::to_string(*count_asked),
             "the GTs come from gts.file \"" + p.gts.file + "\", which lists " +
                 std::to_string(p.gts.count) + "; with a GT file, leave gts.count and --K out");
    }
    validate(p);
  } catch (const ScenarioError& e) {
    throw ScenarioError(source + ": " + e.what());
  }
  return p;
}
}  // namespace

Params parse_scenario(const std::string& text, const std::string& source, const Overrides& o) {
  return parse_in(text, source, "", o);
}

Params load_scenario(const std::string& path, const Overrides& o) {
  if (path.empty()) return parse_scenario("", "defaults", o);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError("--scenario " + path + ": cannot open the file for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ScenarioError("--scenario " + path + ": cannot read the file");
  return parse_in(ss.str(), path, std::filesystem::path(path).parent_path().string(), o);
}

}  // namespace tdctm::scenario
