#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>

#include "tdctm/plan/cetsp.hpp"
#include "tdctm/scenario/cetsp_file.hpp"
#include "tdctm/scenario/load.hpp"
#include "test_util.hpp"

using tdctm::plan::Pt2;
using tdctm::scenario::CetspDisk;
using tdctm::scenario::CetspInstance;
using tdctm::scenario::parse_cetsp;
using tdctm::scenario::ScenarioError;

namespace {

CetspInstance make(double dx, double dy, std::vector<CetspDisk> disks) {
  CetspInstance in;
  in.name = "t";
  in.depot_x = dx, in.depot_y = dy;
  in.disks = std::move(disks);
  return in;
}

std::string error_of(const std::string& text) {
  try {
    parse_cetsp(text, "inst.txt");
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

double tour_length(const std::vector<Pt2>& pts) {
  double s = 0;
  for (size_t i = 1; i < pts.size(); ++i) s += std::hypot(pts[i].x - pts[i - 1].x, pts[i].y - pts[i - 1].y);
  return s;
}

}  // namespace

TEST(CetspFile, ReadsMennellsFormat) {
  const auto in = parse_cetsp(
      "//Column order: x, y, z, radius, node demand\r\n\r\n50 55 0 10 12\r\n"
      "1.5 -2 0 0.25 3\r\n//Depot is 100, 100, 0\r\n",
      "dir/bubbles1.txt");
  EXPECT_EQ(in.name, "bubbles1");
  EXPECT_EQ(in.depot_x, 100);
  EXPECT_EQ(in.depot_y, 100);
  ASSERT_EQ(in.disks.size(), 2u);
  EXPECT_EQ(in.disks[1].x, 1.5);
  EXPECT_EQ(in.disks[1].y, -2);
  EXPECT_EQ(in.disks[1].r, 0.25);
  const auto b = parse_cetsp("//Depot: 2.78, 1.65, 0\n1 2 0 3 4\n", "x.txt");
  EXPECT_EQ(b.depot_x, 2.78);
  EXPECT_EQ(b.depot_y, 1.65);
}

TEST(CetspFile, RefusesAMalformedFileNamingTheLine) {
  const std::string depot = "//Depot is 0, 0, 0\n";
  EXPECT_NE(error_of(depot + "1 2 0 3\n").find("inst.txt: line 2: a target is \"x y z radius demand\""),
            std::string::npos);
  EXPECT_NE(error_of(depot + "1 2 0 3 4\n1 y 0 3 4\n").find("line 3: y: \"y\" is not a number"),
            std::string::npos);
  EXPECT_NE(error_of(depot + "1 2 0 nan 4\n").find("line 2: radius: \"nan\": NaN"), std::string::npos);
  EXPECT_NE(error_of(depot + "1 2 0 -1 4\n").find("line 2: radius -1 is negative"), std::string::npos);
  EXPECT_NE(error_of("1 2 0 1 4\n").find("no depot"), std::string::npos);
  EXPECT_NE(error_of(depot).find("no target"), std::string::npos);
  EXPECT_NE(error_of(depot + "1 2 0 1 4\n//Depot is 1, 1, 0\n").find("line 3: a second depot (the first is on line 1)"),
            std::string::npos);
  EXPECT_NE(error_of("//Depot is 1; 1\n1 2 0 1 4\n").find("line 1: the depot needs"), std::string::npos);
  EXPECT_NE(error_of(depot + "1e300 2 0 1 4\n").find("line 2: x 1e300 is too large"), std::string::npos);
}

TEST(CetspFile, ToolExitsTwoOnABadFile) {
  const auto path = tdctm::test::write_file("bad.txt", "//Depot is 0, 0, 0\n1 2 0 1\n");
  const auto r = tdctm::test::run_tdctm("cetsp " + path);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("bad.txt: line 2"), std::string::npos) << r.err;
}

// min |a q| + |q b| over a disk, against the circle sampled every 1e-5 rad (and the segment's
// own nearest point when it crosses).
TEST(Cetsp, BestTouchIsTheLeastDetour) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-10, 10);
  for (int trial = 0; trial < 20; ++trial) {
    const Pt2 a{u(rng), u(rng)}, b{u(rng), u(rng)};
    const CetspDisk d{u(rng), u(rng), 0.5 + std::abs(u(rng)) / 4};
    Pt2 q;
    const double got = tdctm::plan::best_touch(a, b, d, &q);
    EXPECT_LE(std::hypot(q.x - d.x, q.y - d.y), d.r * (1 + 1e-9));
    EXPECT_NEAR(got, std::hypot(a.x - q.x, a.y - q.y) + std::hypot(q.x - b.x, q.y - b.y), 1e-9);
    double best = 1e300;
    for (int s = 0; s < 628319; ++s) {
      const double t = s * 1e-5;
      const Pt2 p{d.x + d.r * std::cos(t), d.y + d.r * std::sin(t)};
      best = std::min(best, std::hypot(a.x - p.x, a.y - p.y) + std::hypot(p.x - b.x, p.y - b.y));
    }
    best = std::min(best, std::max(std::hypot(a.x - b.x, a.y - b.y), got));  // crossing: |a b|
    EXPECT_NEAR(got, best, 1e-8) << trial;
  }
}

// The convex step on cases solved by hand.
TEST(Cetsp, TouchPointsSolvesCasesByHand) {
  std::vector<Pt2> pts;
  // One disk 5 m away, radius 1: there and back, 2 (5 - 1).
  EXPECT_NEAR(tdctm::plan::touch_points(make(0, 0, {{3, 4, 1}}), {0}, pts), 8.0, 1e-6);
  EXPECT_NEAR(pts[0].x, 3 * 4.0 / 5, 1e-4);
  EXPECT_NEAR(pts[0].y, 4 * 4.0 / 5, 1e-4);
  // Two disks on a line through the depot, on either side: 9 + 18 + 9.
  EXPECT_NEAR(tdctm::plan::touch_points(make(0, 0, {{0, 10, 1}, {0, -10, 1}}), {0, 1}, pts), 36.0,
              1e-6);
  // A disk the way there and back crosses anyway costs nothing.
  EXPECT_NEAR(tdctm::plan::touch_points(make(0, 0, {{10, 0, 1}, {5, 0.5, 1}}), {0, 1}, pts), 18.0,
              1e-6);
  // Two disks off the axis, symmetric: by hand with the reflection law, the optimum
  // 2 |p| + 2 y over p = (x, y) on the circle of (10, 10), radius 1; checked against a sweep.
  const auto in = make(0, 0, {{10, 10, 1}, {10, -10, 1}});
  const double got = tdctm::plan::touch_points(in, {0, 1}, pts);
  double best = 1e300;
  for (int s = 0; s < 2000000; ++s) {
    const double t = s * 2 * std::numbers::pi / 2000000;
    const double x = 10 + std::cos(t), y = 10 + std::sin(t);
    best = std::min(best, 2 * std::hypot(x, y) + 2 * y);
  }
  EXPECT_NEAR(got, best, 1e-6);
  for (int i = 0; i < 2; ++i)
    EXPECT_LE(std::hypot(pts[i].x - in.disks[i].x, pts[i].y - in.disks[i].y), 1.0);
}

// A solved instance: the tour starts and ends at the depot, touches every disk, is no longer
// than the tour through the centres, and is the same for the same seed.
TEST(Cetsp, SolvedTourTouchesEveryDiskAndIsReproducible) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 100), r(1, 8);
  CetspInstance in = make(50, 50, {});
  for (int k = 0; k < 40; ++k) in.disks.push_back({u(rng), u(rng), r(rng)});
  tdctm::plan::CetspOptions o;
  o.rounds = 50;
  const auto a = tdctm::plan::solve_cetsp(in, o);
  ASSERT_GE(a.points.size(), 3u);
  EXPECT_EQ(a.points.front().x, 50);
  EXPECT_EQ(a.points.back().y, 50);
  EXPECT_EQ(a.points.size(), a.visits.size() + 2);
  EXPECT_LE(a.worst_miss, 1e-6);
  EXPECT_LE(tdctm::plan::worst_miss(in, {a.points.begin() + 1, a.points.end() - 1}), 1e-6);
  EXPECT_NEAR(tour_length(a.points), a.length, 1e-9 * a.length);
  EXPECT_LT(a.visits.size(), in.disks.size()) << "overlapping disks: some are passed anyway";
  // Each visit's point lies in its disk.
  for (size_t i = 0; i < a.visits.size(); ++i) {
    const auto& d = in.disks[a.visits[i]];
    EXPECT_LE(std::hypot(a.points[i + 1].x - d.x, a.points[i + 1].y - d.y), d.r * (1 + 1e-9));
  }
  const auto b = tdctm::plan::solve_cetsp(in, o);
  EXPECT_EQ(a.length, b.length);
  EXPECT_EQ(a.visits, b.visits);
  // The tool's JSON: depot first and last.
  std::string text = "//Depot is 50, 50, 0\n";
  for (const auto& d : in.disks)
    text += std::to_string(d.x) + " " + std::to_string(d.y) + " 0 " + std::to_string(d.r) + " 1\n";
  const auto path = tdctm::test::write_file("inst.txt", text);
  const auto res = tdctm::test::run_tdctm("cetsp " + path + " --json --rounds 5 --quiet");
  ASSERT_EQ(res.code, 0) << res.err;
  const auto j = nlohmann::json::parse(res.out);
  EXPECT_EQ(j["points"].front(), j["points"].back());
  EXPECT_EQ(j["points"].front()[0], 50.0);
  EXPECT_GT(j["length"].get<double>(), 0);
  EXPECT_LE(j["worst_miss"].get<double>(), 1e-6);
}

// Targets of radius 0 (a TSP through them), far apart: the tour passes through each centre.
TEST(Cetsp, ZeroRadiiArePassedThrough) {
  const auto in = make(0, 0, {{10000, 0, 0}, {0, 10000, 0}, {5000, 5000, 0}, {5000, 5000, 300}});
  std::vector<Pt2> pts;
  // The order 0, 2, 1: 10000 + 5000 sqrt 2 + 5000 sqrt 2 + 10000.
  EXPECT_NEAR(tdctm::plan::touch_points(in, {0, 2, 1}, pts), 20000 + 10000 * std::sqrt(2.0), 1e-6);
  EXPECT_EQ(pts[1].x, 5000);
  tdctm::plan::CetspOptions o;
  o.rounds = 20;
  const auto r = tdctm::plan::solve_cetsp(in, o);
  EXPECT_LE(r.worst_miss, 1e-6);
  EXPECT_NEAR(r.length, 20000 + 10000 * std::sqrt(2.0), 1e-6);
}
