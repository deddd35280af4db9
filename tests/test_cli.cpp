// End-to-end tests of the tdctm binary: outputs and the refusal of bad input.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "test_util.hpp"

using tdctm::test::run_tdctm;
using tdctm::test::write_file;

TEST(Cli, VersionAndHelp) {
  auto r = run_tdctm("--version");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("tdctm 0."), std::string::npos);
  r = run_tdctm("--help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("inspect"), std::string::npos);
}

// The solvers are found from the command: compare --help lists each with one line and names
// the default list; `tdctm solvers NAME` shows that solver alone, its options grouped by kind
// where the solver tags them; an unknown name exits 2 naming the known ones.
TEST(Cli, SolversCanBeFound) {
  auto r = run_tdctm("compare --help");
  EXPECT_EQ(r.code, 0);
  for (const char* s : {"ddpg+path", "path-rule", "ompl+ipopt", "greedy", "default scan,aco"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
  r = run_tdctm("solvers ompl");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("ompl: ", 0), 0u) << r.out.substr(0, 200);
  EXPECT_EQ(r.out.find("\naco: "), std::string::npos);
  EXPECT_NE(r.out.find("OMPL plans only legs blocked by buildings"), std::string::npos);
  r = run_tdctm("solvers ddpg");
  EXPECT_EQ(r.code, 0) << r.err;
  const auto run = r.out.find("-- run:"), def = r.out.find("-- definition:"),
             algo = r.out.find("-- algorithm");
  ASSERT_NE(run, std::string::npos);
  ASSERT_NE(def, std::string::npos);
  ASSERT_NE(algo, std::string::npos);
  EXPECT_LT(run, r.out.find("  episodes = "));
  EXPECT_LT(r.out.find("  episodes = "), def);
  EXPECT_LT(def, r.out.find("  state = "));
  EXPECT_LT(r.out.find("  state = "), algo);
  EXPECT_EQ(r.out.find("path_cover"), std::string::npos);  // ddpg+path's option, not ddpg's
  r = run_tdctm("solvers nosuch");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("no solver \"nosuch\"; known: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("ddpg+path"), std::string::npos) << r.err;
}

// compare draws nothing with --no-figures; `tdctm report DIR` then draws the figures and
// the report of that folder, and refuses a folder compare did not write.
TEST(Cli, ReportDrawsAFolderAgain) {
  const auto dir = tdctm::test::temp_dir();
  auto r = run_tdctm("compare --solvers greedy --K 4 --realizations 2 --quiet --no-figures --out " + dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/report.html"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/fig_mission_time.png"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/trajectories/K_4.city.json"));
  r = run_tdctm("report " + dir);
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"report.html", "fig_mission_time.png", "fig_trajectories_2d.svg"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
  std::ifstream in(dir + "/report.html");
  std::stringstream page;
  page << in.rdbuf();
  EXPECT_NE(page.str().find("<table id='summary'>"), std::string::npos);
  EXPECT_NE(page.str().find("Trajectories, K=4"), std::string::npos);
  r = run_tdctm("report " + dir + "/nosuch");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("no summary.csv here"), std::string::npos) << r.err;
}

TEST(Cli, CityJsonShape) {
  const auto r = run_tdctm("city --json --K 7");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["scenario_hash"].get<std::string>().size(), 16u);
  EXPECT_EQ(j["area_m"], 1000.0);
  EXPECT_EQ(j["buildings"].size(), 144u);
  EXPECT_EQ(j["buildings"][0].size(), 5u);
  EXPECT_EQ(j["gts"].size(), 7u);
  EXPECT_EQ(j["params"]["gts"]["count"], 7);
}

TEST(Cli, InspectJsonShape) {
  const auto r = run_tdctm("inspect --uav 500,500,100 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["uav"][2], 100.0);
  ASSERT_EQ(j["gts"].size(), 25u);
  for (const auto& g : j["gts"]) {
    for (const char* key : {"k", "los", "distance_m", "pathloss_db", "snr_broadcast_db", "wakes"})
      EXPECT_TRUE(g.contains(key)) << key;
    EXPECT_EQ(g["wakes"].get<bool>(),
              g["los"].get<bool>() && g["snr_broadcast_db"].get<double>() >= 0.0);
  }
}

TEST(Cli, RolloutJsonShapeAndActionsRunOut) {
  const auto a = write_file("a.csv", "v,phi,theta\n20,1.5707963,0\n# a comment\n0,0,0\n\n5,1,1\n");
  const auto r = run_tdctm("rollout --actions " + a + " --json --fading los_only");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["steps"].size(), 3u);
  EXPECT_EQ(j["start"].size(), 3u);
  for (const char* key : {"n", "position", "moved", "woken", "hover_s", "duration_s", "zeta", "reward"})
    EXPECT_TRUE(j["steps"][0].contains(key)) << key;
  for (const char* key : {"success", "mission_time_s", "steps", "flight_distance_m",
                          "hover_time_s", "served", "violations"})
    EXPECT_TRUE(j["metrics"].contains(key)) << key;
  EXPECT_EQ(j["metrics"]["steps"], 3);
  // Deterministic: the same command gives the same bytes.
  EXPECT_EQ(run_tdctm("rollout --actions " + a + " --json --fading los_only").out, r.out);
}

struct CliBad {
  std::string args, toml, expect;
};

void PrintTo(const CliBad& c, std::ostream* os) { *os << '"' << c.args << '"'; }

class CliRefuses : public ::testing::TestWithParam<CliBad> {};

TEST_P(CliRefuses, WithOneMessageAndExitCode2) {
  std::string args = GetParam().args;
  if (!GetParam().toml.empty())
    args += " --scenario " + write_file("s" + std::to_string(std::hash<std::string>{}(GetParam().toml)) + ".toml", GetParam().toml);
  const auto r = run_tdctm(args);
  EXPECT_EQ(r.code, 2) << args << "\n" << r.err;
  EXPECT_NE(r.err.find(GetParam().expect), std::string::npos) << r.err;
  EXPECT_EQ(r.err.rfind("tdctm: error: ", 0), 0u) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

INSTANTIATE_TEST_SUITE_P(
    All, CliRefuses,
    ::testing::Values(
        CliBad{"city", "[city]\narea_m = -1\n", "city.area_m = -1: allowed: in (0, 100000] (m)"},
        CliBad{"city", "[city]\nbuilt_fraction = 1.5\n", "city.built_fraction = 1.5"},
        CliBad{"city", "[gts]\ncount = 0\n", "gts.count = 0"},
        CliBad{"city", "[channel]\nantennas = 0\n", "channel.antennas = 0"},
        CliBad{"city", "[uav]\nz_min_m = 125\n", "uav.z_max_m = 125"},
        CliBad{"city", "[uav]\nz_max_m = nan\n", "uav.z_max_m = nan"},
        CliBad{"city", "[uav]\nz_max_m = -inf\n", "uav.z_max_m = -inf"},
        CliBad{"city", "[mission]\nfoo = 1\n", "unknown key \"mission.foo\""},
        CliBad{"city", "[gts]\ncount = \"many\"\n", "wrong type"},
        CliBad{"city", "[gts\n", "not a valid TOML file"},
        CliBad{"city --scenario /nonexistent.toml", "", "cannot open the file"},
        CliBad{"city --K 0", "", "--K = \"0\""},
        CliBad{"city --K x", "", "--K = \"x\""},
        CliBad{"city --seed -3", "", "--seed = \"-3\""},
        CliBad{"city --preset rural", "", "preset: unknown value \"rural\""},
        CliBad{"city --fading rayleigh", "", "channel.fading = \"rayleigh\""},
        CliBad{"inspect --uav 1,2", "", "--uav = \"1,2\""},
        CliBad{"inspect --uav 1,nan,3", "", "must be a finite number"},
        CliBad{"rollout --actions /nonexistent.csv", "", "cannot open"},
        CliBad{"frobnicate", "", "frobnicate"}),
    [](const auto& info) { return std::to_string(info.index); });

TEST(Cli, MalformedActionFiles) {
  struct Case {
    std::string text, expect;
  } cases[] = {{"1,2\n", ":1: 2 values"},
               {"1,2,3\n1,x,3\n", ":2: \"x\" is not a number"},
               {"1,2,nan\n", "NaN and infinity are not allowed"},
               {"1,2,3,4\n", "4 values"}};
  int i = 0;
  for (const auto& c : cases) {
    const auto f = write_file("bad" + std::to_string(i++) + ".csv", c.text);
    const auto r = run_tdctm("rollout --actions " + f);
    EXPECT_EQ(r.code, 2) << c.text;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
  }
}

// The sanitizer preset leaves out the learning statistics by test name (they take minutes under
// ASan); a renamed test would silently fall back in and time out. Each name alternative of the
// exclusion must still name a TEST in tests/.
TEST(Cli, SanitizerPresetExcludesOnlyTestsThatExist) {
  const auto presets = nlohmann::json::parse(tdctm::test::slurp(TDCTM_SOURCE_DIR "/CMakePresets.json"));
  std::string pattern;
  for (const auto& t : presets["testPresets"])
    if (t["name"] == "asan") pattern = t["filter"]["exclude"]["name"].get<std::string>();
  ASSERT_FALSE(pattern.empty());
  std::string sources;
  for (const auto& f : std::filesystem::directory_iterator(TDCTM_SOURCE_DIR "/tests"))
    if (f.path().extension() == ".cpp") sources += tdctm::test::slurp(f.path().string());
  std::stringstream alternatives(pattern);
  int n = 0;
  for (std::string alt; std::getline(alternatives, alt, '|'); ++n)
    EXPECT_TRUE(std::regex_search(sources, std::regex("TEST\\(\\w+, \\w*" + alt + "\\w*\\)")))
        << "'" << alt << "' in CMakePresets.json (asan exclude) names no test";
  EXPECT_GE(n, 2);
}
