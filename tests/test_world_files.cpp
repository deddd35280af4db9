// The user's own world: GTs and buildings from files (scenario/world_files.hpp),
// their checks, their place in the scenario hash, the round trip through `tdctm city --json`,
// and per-GT file sizes in the hover time, the planners and the lower bound.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "tdctm/env/env.hpp"
#include "tdctm/env/world.hpp"
#include "tdctm/harness/bound.hpp"
#include "tdctm/plan/coverage.hpp"
#include "tdctm/plan/hover.hpp"
#include "tdctm/scenario/load.hpp"
#include "tdctm/scenario/world_files.hpp"
#include "test_util.hpp"

using namespace tdctm;
using scenario::ScenarioError;
using tdctm::test::run_tdctm;
using tdctm::test::write_file;

namespace {
// The message of the ScenarioError that f throws ("" if none).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

scenario::Params with_files(const std::string& toml_extra) {
  return scenario::parse_scenario(toml_extra, "s.toml");
}
}  // namespace

TEST(WorldFiles, GtCsvColumnsInAnyOrderCommentsAndOptionalSizes) {
  const auto g = scenario::parse_gts_file(
      "# my terminals\ny, x, file_size_bits\n10, 20, 1e6\n\n30.5,40,\r\n", "g.csv");
  ASSERT_EQ(g.size(), 2u);
  EXPECT_EQ(g[0].x, 20);
  EXPECT_EQ(g[0].y, 10);
  EXPECT_EQ(g[0].file_size_bits, 1e6);
  EXPECT_EQ(g[1].x, 40);
  EXPECT_EQ(g[1].y, 30.5);
  EXPECT_EQ(g[1].file_size_bits, 0);  // left out: the scenario's gts.file_size_bits
  EXPECT_EQ(g[1].where, "line 5");
}

TEST(WorldFiles, BadGtFilesAreRefusedNamingTheLine) {
  auto err = [](const std::string& text) {
    return error_of([&] { scenario::parse_gts_file(text, "g.csv"); });
  };
  EXPECT_TRUE(has(err("x,y\n1,2\n3,abc\n"), "g.csv: line 3: column y: \"abc\" is not a number"));
  EXPECT_TRUE(has(err("x,y\n1,nan\n"), "line 2: column y: \"nan\": NaN and infinity"));
  EXPECT_TRUE(has(err("x,y\n1,2,3\n"), "line 2: 3 values; the header names 2 columns"));
  EXPECT_TRUE(has(err("x,z\n1,2\n"), "unknown column \"z\""));
  EXPECT_TRUE(has(err("x\n1\n"), "the header has no column \"y\""));
  EXPECT_TRUE(has(err("1,2\n3,4\n"), "line 1: the first line must be a header naming the columns"));
  EXPECT_TRUE(has(err("x,y,x\n1,2,3\n"), "column \"x\" appears twice"));
  EXPECT_TRUE(has(err("x,y\n"), "lists no GT"));
  EXPECT_TRUE(has(err(""), "empty; the first line must name the columns"));
  EXPECT_TRUE(has(err("x,y,file_size_bits\n1,2,-5\n"), "line 2: file_size_bits = -5"));
  EXPECT_TRUE(has(err("{\"gts\": [[1, 2], [3]]}"), "gts[1]: must be an array [x, y]"));
  EXPECT_TRUE(has(err("{\"gts\": [[1, 2]], \"gt_file_size_bits\": [1, 2]}"),
                  "gt_file_size_bits: must be an array with one number per GT (1)"));
  EXPECT_TRUE(has(err("{\"gts\": "), "not valid JSON"));
  EXPECT_TRUE(has(err("{\"terminals\": []}"), "needs \"gts\""));
}

TEST(WorldFiles, BuildingCsvAndItsRefusals) {
  const auto b = scenario::parse_buildings_file("x0,y0,x1,y1,height\n0,0,10,20,30\n", "b.csv");
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b[0].x1, 10);
  EXPECT_EQ(b[0].y1, 20);
  EXPECT_EQ(b[0].h, 30);
  auto err = [](const std::string& text) {
    return error_of([&] { scenario::parse_buildings_file(text, "b.csv"); });
  };
  EXPECT_TRUE(has(err("x0,y0,x1,y1,height\n10,0,5,20,30\n"), "line 2: a building needs x0 < x1"));
  EXPECT_TRUE(has(err("x0,y0,x1,y1,height\n0,0,5,20,0\n"), "line 2: height = 0"));
  EXPECT_TRUE(has(err("x0,y0,x1,y1\n0,0,5,20\n"), "no column \"height\""));
  // No building at all is an open field.
  EXPECT_TRUE(scenario::parse_buildings_file("x0,y0,x1,y1,height\n", "b.csv").empty());
}

TEST(WorldFiles, GeoJsonRectanglesOnly) {
  auto feature = [](const std::string& ring, const std::string& props = "{\"height\": 12}",
                    const std::string& type = "Polygon") {
    return "{\"type\": \"Feature\", \"geometry\": {\"type\": \"" + type +
           "\", \"coordinates\": [" + ring + "]}, \"properties\": " + props + "}";
  };
  auto fc = [](const std::string& f) { return "{\"type\": \"FeatureCollection\", \"features\": [" + f + "]}"; };
  const std::string rect = "[[10, 20], [30, 20], [30, 50], [10, 50], [10, 20]]";
  const auto b = scenario::parse_buildings_file(fc(feature(rect)), "c.geojson");
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b[0].x0, 10);
  EXPECT_EQ(b[0].x1, 30);
  EXPECT_EQ(b[0].y0, 20);
  EXPECT_EQ(b[0].y1, 50);
  EXPECT_EQ(b[0].h, 12);
  auto err = [&](const std::string& f) {
    return error_of([&] { scenario::parse_buildings_file(fc(f), "c.geojson"); });
  };
  // A rotated square, a triangle, a pentagon, an unclosed ring, a hole, a folded ring.
  EXPECT_TRUE(has(err(feature("[[10, 0], [20, 10], [10, 20], [0, 10], [10, 0]]")),
                  "features[0]: not an axis-aligned rectangle"));
  EXPECT_TRUE(has(err(feature("[[0, 0], [10, 0], [0, 10], [0, 0]]")), "the ring has 4 positions"));
  EXPECT_TRUE(has(err(feature("[[0, 0], [10, 0], [10, 10], [5, 15], [0, 10], [0, 0]]")),
                  "the ring has 6 positions"));
  EXPECT_TRUE(has(err(feature("[[0, 0], [10, 0], [10, 10], [0, 10], [0, 1]]")), "not closed"));
  EXPECT_TRUE(has(err(feature(rect + ", " + rect)), "a polygon with holes (2 rings)"));
  EXPECT_TRUE(has(err(feature("[[0, 0], [10, 0], [10, 10], [10, 0], [0, 0]]")),
                  "not an axis-aligned rectangle"));
  EXPECT_TRUE(has(err(feature(rect, "{}")), "no \"height\" property"));
  EXPECT_TRUE(has(err(feature(rect, "{\"height\": \"tall\"}")), "height: \"tall\" is not a number"));
  EXPECT_TRUE(has(err(feature(rect, "{\"height\": 10}", "MultiPolygon")),
                  "geometry type \"MultiPolygon\"; allowed: \"Polygon\""));
  EXPECT_TRUE(has(err("[1, 2]"), "features[0]: not a GeoJSON Feature object"));
}

TEST(WorldFiles, ScenarioReadsTheFilesRelativeToItsFolderAndChecksThem) {
  const auto gts = write_file("wf_gts.csv", "x,y\n5,5\n995,500\n500,995\n");
  const auto city = write_file("wf_city.csv", "x0,y0,x1,y1,height\n100,100,200,200,40\n200,100,300,150,60\n");
  const auto toml = write_file("wf_s.toml", "[gts]\nfile = \"wf_gts.csv\"\n[city]\nfile = \"wf_city.csv\"\n");
  const auto p = scenario::load_scenario(toml);
  EXPECT_EQ(p.gts.count, 3);
  ASSERT_EQ(p.city.buildings.size(), 2u);
  const env::World w(p);
  EXPECT_EQ(w.city.gt_count(), 3);
  EXPECT_EQ(w.city.gts()[1].x, 995);
  ASSERT_EQ(w.city.buildings().size(), 2u);
  EXPECT_EQ(w.city.buildings()[1].h, 60);
  EXPECT_FALSE(w.city.los({150, 0, 20}, {150, 300, 20}));  // through the first building
  EXPECT_EQ(w.file_bits, std::vector<double>(3, 20e6));

  // --K (or gts.count) against the file's count; the same count is accepted.
  scenario::Overrides k;
  k.K = 4;
  EXPECT_TRUE(has(error_of([&] { scenario::load_scenario(toml, k); }), "--K = 4: the GTs come from gts.file"));
  k.K = 3;
  EXPECT_EQ(scenario::load_scenario(toml, k).gts.count, 3);
  const auto toml2 = write_file("wf_s2.toml", "[gts]\ncount = 9\nfile = \"wf_gts.csv\"\n");
  EXPECT_TRUE(has(error_of([&] { scenario::load_scenario(toml2); }), "gts.count = 9"));
  // A sweep value of gts.count is refused by validate.
  auto q = p;
  scenario::set_by_name(q, "gts.count", "5");
  EXPECT_TRUE(has(error_of([&] { scenario::validate(q); }), "with a GT file, leave gts.count"));

  // A missing file, a GT outside the area, a GT on a footprint, overlapping or outside buildings.
  EXPECT_TRUE(has(error_of([] { with_files("[gts]\nfile = \"/nonexistent/g.csv\"\n"); }),
                  "gts.file = \"/nonexistent/g.csv\": cannot open the file"));
  const auto out = write_file("wf_out.csv", "x,y\n5,5\n1005,5\n");
  EXPECT_TRUE(has(error_of([&] { with_files("[gts]\nfile = \"" + out + "\"\n"); }),
                  "line 3: GT at (1005, 5) is outside the area"));
  const auto on = write_file("wf_on.csv", "x,y\n150,150\n");
  EXPECT_TRUE(has(error_of([&] {
                    const env::World bad(with_files("[gts]\nfile = \"" + on + "\"\n[city]\nfile = \"" + city + "\"\n"));
                  }),
                  "line 2: GT at (150, 150) stands on the footprint of building 0 ([100, 200] x "
                  "[100, 200], in city.file = \""));
  // From the command line the message also names the scenario file both files came from.
  const auto on_toml = write_file("wf_on.toml", "[gts]\nfile = \"" + on + "\"\n[city]\nfile = \"" + city + "\"\n");
  const auto cli = run_tdctm("city --scenario " + on_toml);
  EXPECT_EQ(cli.code, 2) << cli.err;
  EXPECT_TRUE(has(cli.err, "tdctm: error: " + on_toml + ": gts.file = \"" + on + "\": line 2: GT at (150, 150) "
                           "stands on the footprint of building 0"))
      << cli.err;
  const auto over = write_file("wf_over.csv", "x0,y0,x1,y1,height\n0,0,10,10,5\n20,0,30,10,5\n5,5,25,8,5\n");
  EXPECT_TRUE(has(error_of([&] { with_files("[city]\nfile = \"" + over + "\"\n"); }),
                  "line 4: its footprint overlaps that of line 2"));
  const auto far = write_file("wf_far.csv", "x0,y0,x1,y1,height\n990,0,1010,10,5\n");
  EXPECT_TRUE(has(error_of([&] { with_files("[city]\nfile = \"" + far + "\"\n"); }),
                  "line 2: building [990, 1010] x [0, 10] reaches outside the area"));
  // Buildings that touch are allowed (the second file's buildings share an edge).
  EXPECT_NO_THROW(with_files("[city]\nfile = \"" + city + "\"\n"));
  EXPECT_TRUE(has(error_of([] { with_files("[gts]\nfile = 3\n"); }), "wrong type; must be a string"));
}

TEST(WorldFiles, ContentsEnterTheHashNotTheFileName) {
  const auto a = write_file("wf_h1.csv", "x,y\n5,5\n50,60\n");
  const auto b = write_file("wf_h2.csv", "x,y\n5,5\n50,60\n");
  const auto c = write_file("wf_h3.csv", "x,y\n5,5\n50,61\n");
  const auto d = write_file("wf_h4.csv", "x,y,file_size_bits\n5,5,\n50,60,1e6\n");
  auto hash = [](const std::string& f) {
    const auto p = with_files("[gts]\nfile = \"" + f + "\"\n");
    return std::make_pair(scenario::scenario_hash(p), scenario::world_hash(p));
  };
  EXPECT_EQ(hash(a), hash(b));
  EXPECT_NE(hash(a).first, hash(c).first);
  EXPECT_NE(hash(a).second, hash(c).second);
  EXPECT_NE(hash(a).second, hash(d).second);
  // And a generated world keeps the hash its shipped actors are keyed by (results/models/).
  scenario::Overrides k40;
  k40.K = 40;
  EXPECT_EQ(scenario::world_hash(scenario::load_scenario("", k40)), "20b73bc1bb7b8b4b");
}

TEST(WorldFiles, CityJsonReadsBackAsTheSameWorld) {
  const auto r = run_tdctm("city --json --K 12 --preset urban");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["gt_file_size_bits"].size(), 12u);
  const auto f = write_file("wf_city.json", r.out);
  // The same file as both: its "buildings" for the city, its "gts" for the GTs.
  const auto toml = write_file("wf_rt.toml", "preset = \"urban\"\n[city]\nfile = \"wf_city.json\"\n"
                                              "[gts]\nfile = \"wf_city.json\"\n");
  scenario::Overrides o;
  o.K = 12;
  const env::World gen(scenario::load_scenario("", [] { scenario::Overrides x; x.K = 12; x.preset = "urban"; return x; }()));
  const env::World back(scenario::load_scenario(toml, o));
  ASSERT_EQ(back.city.buildings().size(), gen.city.buildings().size());
  for (size_t i = 0; i < gen.city.buildings().size(); ++i) {
    const auto &a = gen.city.buildings()[i], &b = back.city.buildings()[i];
    EXPECT_TRUE(a.x0 == b.x0 && a.y0 == b.y0 && a.x1 == b.x1 && a.y1 == b.y1 && a.h == b.h) << i;
  }
  ASSERT_EQ(back.city.gt_count(), 12);
  for (int k = 0; k < 12; ++k) EXPECT_EQ(back.city.gt(k), gen.city.gt(k)) << k;
  // The same world: the same rollout, step for step (rician fading, realization 3).
  env::Env e1(gen.params, gen.city, gen.model), e2(back.params, back.city, back.model);
  const auto r1 = env::make_realization(gen.params, gen.city, 3);
  const auto r2 = env::make_realization(back.params, back.city, 3);
  EXPECT_EQ(r1.start, r2.start);
  e1.reset(r1);
  e2.reset(r2);
  for (int n = 0; n < 60 && !e1.done(); ++n) {
    const env::Action a{20.0, 1.5707963, 0.1 * n};
    const auto s1 = e1.step(a);
    const auto s2 = e2.step(a);
    EXPECT_EQ(s1.hover_s, s2.hover_s) << n;
    EXPECT_EQ(e1.position(), e2.position()) << n;
  }
  EXPECT_EQ(e1.served_count(), e2.served_count());
  // And `tdctm city --json` of the file-based scenario prints the same buildings and GTs.
  const auto r3 = run_tdctm("city --json --scenario " + toml);
  ASSERT_EQ(r3.code, 0) << r3.err;
  const auto j3 = nlohmann::json::parse(r3.out);
  EXPECT_EQ(j3["buildings"], j["buildings"]);
  EXPECT_EQ(j3["gts"], j["gts"]);
  EXPECT_EQ(j3["params"]["gts"]["file"], "wf_city.json");
}

TEST(WorldFiles, PerGtFileSizesSetTheHoverTimeThePlanAndTheBound) {
  // Two GTs far apart in an open field; GT 1 has a file four times the default.
  const auto city = write_file("wf_open.csv", "x0,y0,x1,y1,height\n");
  const auto gts = write_file("wf_sizes.csv", "x,y,file_size_bits\n200,500,\n800,500,8e7\n");
  const auto p = with_files("[city]\nfile = \"" + city + "\"\n[gts]\nfile = \"" + gts +
                            "\"\n[channel]\nfading = \"los_only\"\nantennas = 1\n");
  const env::World w(p);
  EXPECT_EQ(w.file_bits, (std::vector<double>{20e6, 8e7}));
  // Hover straight above each GT: a lone GT's time is D_k / (W log2(1 + rho2)).
  env::Env e(w.params, w.city, w.model);
  auto hover_above = [&](int k) {
    env::Realization r = env::make_realization(w.params, w.city, 0);
    r.start = {w.city.gt(k).x, w.city.gt(k).y, 100};
    e.reset(r);
    return e.step({0, 0, 0}).hover_s;
  };
  const double h0 = hover_above(0), h1 = hover_above(1);
  EXPECT_GT(h0, 0);
  EXPECT_NEAR(h1 / h0, 4.0, 1e-9);  // same geometry, four times the bits
  // The hover planner prices GT 1's hover at its own size, and its plan still serves both.
  const plan::Coverage cov(w, {});
  const plan::HoverPlanner hp(w, cov, {});
  const Vec3 above1{800, 500, 100};
  EXPECT_NEAR(hp.hover_time_s(above1, {1}) / hp.hover_time_s({200, 500, 100}, {0}), 4.0, 1e-9);
  // The bound counts the larger file (one antenna: each GT is a group of its own, so the
  // bound's hover is the sum of both GTs' least hover times).
  env::Realization r = env::make_realization(w.params, w.city, 0);
  const auto b = harness::mission_lower_bound(w, r);
  auto q = p;
  q.gts.given[1].file_size_bits = 0;  // back to 20 Mbit
  const env::World w2(q);
  EXPECT_GT(b.hover_s, harness::mission_lower_bound(w2, r).hover_s);
}
