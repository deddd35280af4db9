// The planar close-enough TSP: a closed tour from a depot that passes within its radius of
// every target disk, of least length. The core of the UAV's problem (visit a region around
// each GT, then return) on a public benchmark, solved with the planning pieces ompl's hover
// search uses: the tour local search (plan/tour.hpp) over the visiting order, and for a fixed
// order the touching points by a convex program (touch_points below). Around them: dropping
// the visits the tour makes anyway, re-inserting each disk where it costs least, and iterated
// local search from double-bridge kicks.
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "tdctm/scenario/cetsp_file.hpp"

namespace tdctm::plan {

struct Pt2 {
  double x = 0, y = 0;
};

// The least length of the closed tour depot -> pts[0] -> ... -> pts[m-1] -> depot with pts[i]
// in disk seq[i] (the second-order cone program of a fixed visiting order), written into pts
// (whose values on entry are ignored); returns the length. A dedicated interior-point method:
// the edges' lengths smoothed by 1e-6 of the instance's extent, a log barrier for the disks,
// Newton steps solved as a block-tridiagonal system in O(m) (the chain of points couples
// neighbours only, which a general sparse NLP solver would not exploit), until the duality gap
// is below rel_gap of the length. The points lie inside their disks.
double touch_points(const scenario::CetspInstance& in, const std::vector<int>& seq,
                    std::vector<Pt2>& pts, double rel_gap = 1e-9);

// The least |a q| + |q b| over q in disk d, and that q.
double best_touch(const Pt2& a, const Pt2& b, const scenario::CetspDisk& d, Pt2* q = nullptr);

// The largest shortfall of the closed tour depot -> pts... -> depot from any disk: max over
// disks of (distance from its centre to the tour - r) / max(r, 1) (<= 0: every disk touched).
double worst_miss(const scenario::CetspInstance& in, const std::vector<Pt2>& pts);

struct CetspOptions {
  double time_limit_s = 60;  // wall clock, checked between rounds
  std::uint64_t seed = 1;
  // Iterated local search rounds after the first descent (each a kick and a descent); the
  // result depends on the seed and the rounds only, unless the time limit stops it first.
  int rounds = 5000;
  // Rounds without an improvement after which the search stops (0 = never).
  int patience = 1500;
};

struct CetspResult {
  double length = 0;
  std::vector<Pt2> points;   // depot, one point per visit, depot
  std::vector<int> visits;   // the disk of each visit (points[i + 1] touches disk visits[i])
  double worst_miss = 0;     // of the returned tour (see worst_miss)
  double seconds = 0;
  int rounds = 0;            // rounds run
  int improving_rounds = 0;
  bool timed_out = false;
};

// Solves the instance. progress (may be empty) is called after each improving round with the
// round and the best length. Deterministic for given options unless the time limit stops it.
CetspResult solve_cetsp(const scenario::CetspInstance& in, const CetspOptions& options = {},
                        const std::function<void(int, double)>& progress = {});

}  // namespace tdctm::plan
