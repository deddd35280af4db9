#include <gtest/gtest.h>

#include <vector>
#include "tdctm/scenario/load.hpp"
#include "tdctm/scenario/params.hpp"

using namespace tdctm::scenario;

TEST(Scenario, DefaultsAreThePapers) {
  const Params p = load_scenario("");
  EXPECT_EQ(p.preset, "paper");
  EXPECT_EQ(p.city.area_m, 1000.0);
  EXPECT_EQ(p.city.built_fraction, 0.3);
  EXPECT_EQ(p.city.buildings_per_km2, 144.0);
  EXPECT_EQ(p.gts.count, 25);
  EXPECT_EQ(p.channel.antennas, 12);
  EXPECT_EQ(p.channel.carrier_hz, 2e9);
  EXPECT_EQ(p.uav.z_min_m, 75.0);
  EXPECT_EQ(p.uav.z_max_m, 125.0);
  EXPECT_EQ(p.mission.max_steps, 200);
  EXPECT_EQ(p.mission.boundary_penalty, 10.0);
  EXPECT_EQ(buildings_per_side(p.city), 12);
}

TEST(Scenario, FileOverridesPresetAndFlagsOverrideFile) {
  const std::string text =
      "preset = \"urban\"\n[city]\nheight_max_m = 120\nseed = 7\n[gts]\ncount = 9\n";
  Params p = parse_scenario(text, "t.toml");
  EXPECT_EQ(p.preset, "urban");
  EXPECT_EQ(p.city.buildings_per_km2, 500.0);  // from the preset
  EXPECT_EQ(p.city.height_max_m, 120.0);       // the file wins over the preset
  EXPECT_EQ(p.city.seed, 7u);
  EXPECT_EQ(p.gts.count, 9);
  Overrides o;
  o.K = 4;
  o.city_seed = 11;
  o.preset = "suburban";
  p = parse_scenario(text, "t.toml", o);
  EXPECT_EQ(p.gts.count, 4);
  EXPECT_EQ(p.city.seed, 11u);
  EXPECT_EQ(p.city.buildings_per_km2, 750.0);
  EXPECT_EQ(p.city.height_max_m, 120.0);
}

TEST(Scenario, PresetsSetTheFiveCityValues) {
  Params p;
  apply_preset(p, "high-rise");
  EXPECT_EQ(p.city.built_fraction, 0.5);
  EXPECT_EQ(p.city.buildings_per_km2, 300.0);
  EXPECT_EQ(p.city.height_scale_m, 50.0);
  EXPECT_EQ(p.city.height_min_m, 0.0);
  EXPECT_EQ(p.city.height_max_m, 500.0);
  EXPECT_THROW(apply_preset(p, "rural"), ScenarioError);
  EXPECT_EQ(preset_names().front(), "paper");
  EXPECT_EQ(preset_names().size(), 5u);
}

TEST(Scenario, HashIsStableAndSensitive) {
  const Params a = load_scenario("");
  Params b = a;
  EXPECT_EQ(scenario_hash(a), scenario_hash(b));
  EXPECT_EQ(scenario_hash(a).size(), 16u);
  b.gts.seed = 2;
  EXPECT_NE(scenario_hash(a), scenario_hash(b));
  b = a;
  b.channel.tx_power_dbm = std::nextafter(10.0, 11.0);
  EXPECT_NE(scenario_hash(a), scenario_hash(b));
  // The world hash ignores the evaluation settings only.
  b = a;
  b.mission.realizations = 3;
  b.mission.seed = 99;
  EXPECT_NE(scenario_hash(a), scenario_hash(b));
  EXPECT_EQ(world_hash(a), world_hash(b));
}

TEST(Scenario, SetByName) {
  Params p;
  set_by_name(p, "channel.antennas", "8");
  set_by_name(p, "channel.fading", "los_only");
  set_by_name(p, "city.layout", "clusters");
  set_by_name(p, "uav.z_max_m", "150.5");
  EXPECT_EQ(p.channel.antennas, 8);
  EXPECT_EQ(p.channel.fading, Fading::kLosOnly);
  EXPECT_EQ(p.city.layout, Layout::kClusters);
  EXPECT_EQ(p.uav.z_max_m, 150.5);
  EXPECT_THROW(set_by_name(p, "channel.antenas", "8"), ScenarioError);
  EXPECT_THROW(set_by_name(p, "channel.antennas", "8.5"), ScenarioError);
  EXPECT_THROW(set_by_name(p, "uav.z_max_m", "nan"), ScenarioError);
}

struct BadCase {
  const char* toml;
  const char* expect;  // a piece of the message
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << '"' << c.expect << '"'; }

class ScenarioBad : public ::testing::TestWithParam<BadCase> {};

TEST_P(ScenarioBad, IsRefusedWithAMessageNamingKeyAndValue) {
  try {
    parse_scenario(GetParam().toml, "bad.toml");
    FAIL() << "accepted: " << GetParam().toml;
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find(GetParam().expect), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("bad.toml"), std::string::npos) << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(
    All, ScenarioBad,
    ::testing::Values(
        BadCase{"[city]\narea_m = -5\n", "city.area_m = -5: allowed: in (0, 100000] (m)"},
        BadCase{"[city]\narea_m = 0\n", "city.area_m = 0"},
        BadCase{"[city]\nbuilt_fraction = 1.0\n", "city.built_fraction = 1: allowed: in (0, 1)"},
        BadCase{"[city]\nbuilt_fraction = 0\n", "city.built_fraction = 0"},
        BadCase{"[gts]\ncount = 0\n", "gts.count = 0"},
        BadCase{"[channel]\nantennas = 0\n", "channel.antennas = 0"},
        BadCase{"[uav]\nz_min_m = 130\n", "uav.z_max_m = 125: allowed: > uav.z_min_m (130)"},
        BadCase{"[uav]\nz_min_m = 0\n", "uav.z_min_m = 0"},
        BadCase{"[uav]\nz_max_m = nan\n", "uav.z_max_m = nan: must be a finite number"},
        BadCase{"[uav]\nmax_speed_mps = inf\n", "uav.max_speed_mps = inf"},
        BadCase{"[city]\nheight_min_m = 60\nheight_max_m = 50\n", "city.height_max_m = 50"},
        BadCase{"[city]\nfoo = 1\n", "unknown key \"city.foo\""},
        BadCase{"[planet]\nx = 1\n", "unknown key \"planet\""},
        BadCase{"[gts]\ncount = \"ten\"\n", "gts.count = \"ten\": wrong type"},
        BadCase{"[gts]\ncount = 2.5\n", "gts.count = 2.5: wrong type"},
        BadCase{"[city]\nseed = -1\n", "city.seed = -1"},
        BadCase{"[city]\nlayout = \"ring\"\n", "city.layout = \"ring\""},
        BadCase{"[channel]\nfading = \"rayleigh\"\n", "channel.fading = \"rayleigh\""},
        BadCase{"preset = \"rural\"\n", "preset: unknown value \"rural\""},
        BadCase{"[city]\narea_m = 1\narea_m = 2\n", "not a valid TOML file"},
        BadCase{"[city\narea_m = 1\n", "not a valid TOML file"},
        BadCase{"city = 3\n", "must be a table"},
        BadCase{"[city]\nlayout = \"clusters\"\nbuilt_fraction = 0.95\n", "too large"}),
    [](const auto& info) { return std::to_string(info.index); });

TEST(Scenario, UnreadableFile) {
  EXPECT_THROW(load_scenario("/nonexistent/x.toml"), ScenarioError);
}

// scripts/fuzz found that toml11 reads past its buffer on invalid UTF-8 inside a literal string;
// such files are refused before parsing (tests/fuzz/corpus_scenario/crash-* replays the input).
TEST(Scenario, InvalidUtf8IsRefusedNamingTheLineAndByte) {
  for (const std::string bad : std::vector<std::string>{"k = '\xff'\n", "[city]\nseed = 1\n'a\xc3'\n", "x = \"\xed\xa0\x80\"",
                                std::string("a = 1\n\xf4\x90\x80\x80")}) {
    try {
      parse_scenario(bad, "bad.toml");
      FAIL() << bad;
    } catch (const ScenarioError& e) {
      EXPECT_NE(std::string(e.what()).find("not valid UTF-8"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("line "), std::string::npos) << e.what();
    }
  }
  // Valid multi-byte text (a comment with an accent, a CJK character, an emoji) still parses.
  EXPECT_EQ(parse_scenario("# caf\xc3\xa9 \xe5\x9f\x8e \xf0\x9f\x9a\x81\n[gts]\ncount = 7\n", "ok.toml").gts.count, 7);
}

// scripts/fuzz found that a huge area overflowed the buildings-per-side count (double to int,
// undefined behaviour); the area now has an upper bound and the count is clamped first.
TEST(Scenario, HugeAreaIsRefusedNotOverflowed) {
  for (const char* text : {"[city]\narea_m = 77777777777777\n", "[city]\narea_m = 1e300\n"}) {
    try {
      parse_scenario(text, "huge.toml");
      FAIL() << text;
    } catch (const ScenarioError& e) {
      EXPECT_NE(std::string(e.what()).find("city.area_m"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("100000"), std::string::npos) << e.what();
    }
  }
  CityParams c;
  c.area_m = 1e12;
  EXPECT_EQ(buildings_per_side(c), 1000000000);
}
