// Starting routes for the refinement's tests and benchmark (the real hover-point chooser lives
// elsewhere): one point above each GT, or greedy clusters of nearby GTs, flown in the order of
// a short open tour from the start.
#pragma once
#include <algorithm>
#include <vector>

#include "refine/refine.hpp"
#include "tdctm/plan/tour.hpp"
#include "tdctm/scenario/load.hpp"

namespace tdctm::test {

// Default scenario in los_only mode with K GTs and the given seeds.
inline scenario::Params los_scenario(int gts, std::uint64_t seed = 1) {
  auto p = scenario::load_scenario("");
  p.channel.fading = scenario::Fading::kLosOnly;
  p.gts.count = gts;
  p.gts.seed = seed;
  p.city.seed = seed;
  p.mission.seed = seed;
  return p;
}

// Orders the points by a short open tour from the start (2-opt / Or-opt).
inline void order_by_tour(refine::RefineInput& in) {
  std::vector<plan::Point3> pts;
  for (const auto& q : in.points) pts.push_back({q.x, q.y, q.z});
  const auto order =
      plan::build_tour(plan::CostMatrix::from_points({in.start.x, in.start.y, in.start.z}, pts));
  refine::RefineInput out{in.start, {}, {}};
  for (int i : order) {
    out.points.push_back(in.points[i]);
    out.gts.push_back(in.gts[i]);
  }
  in = std::move(out);
}

// One hover point at altitude z directly above each GT (always feasible: the vertical segment
// misses every building, since GTs stand outside the footprints).
inline refine::RefineInput above_each_gt(const env::World& w, Vec3 start, double z) {
  refine::RefineInput in{start, {}, {}};
  for (int k = 0; k < w.city.gt_count(); ++k) {
    in.points.push_back({w.city.gts()[k].x, w.city.gts()[k].y, z});
    in.gts.push_back({k});
  }
  order_by_tour(in);
  return in;
}

// Greedy clusters: each unassigned GT (by index) seeds a cluster and takes the unassigned GTs
// within `radius_m` of it, up to `max_size`; the point is the cluster's centroid at z, and
// members are dropped (last added first) until every one has LoS and range from it.
inline refine::RefineInput clusters(const env::World& w, Vec3 start, double z, double radius_m,
                                    int max_size, double margin_db) {
  const double r = w.los_model.los_range_m() * std::pow(10.0, -margin_db / 20.0);
  const int K = w.city.gt_count();
  std::vector<char> used(K, 0);
  refine::RefineInput in{start, {}, {}};
  for (int s = 0; s < K; ++s) {
    if (used[s]) continue;
    std::vector<int> members{s};
    for (int k = 0; k < K && static_cast<int>(members.size()) < max_size; ++k) {
      if (used[k] || k == s) continue;
      const double dx = w.city.gts()[k].x - w.city.gts()[s].x;
      const double dy = w.city.gts()[k].y - w.city.gts()[s].y;
      if (dx * dx + dy * dy <= radius_m * radius_m) members.push_back(k);
    }
    while (true) {
      Vec3 c{0, 0, z};
      for (int k : members) c.x += w.city.gts()[k].x, c.y += w.city.gts()[k].y;
      c.x /= members.size();
      c.y /= members.size();
      bool ok = true;
      for (int k : members)
        ok = ok && dist(c, w.city.gt(k)) <= r && w.city.los(w.city.gt(k), c) &&
             !w.city.inside_building(c);
      if (ok) {
        for (int k : members) used[k] = 1;
        in.points.push_back(c);
        in.gts.push_back(members);
        break;
      }
      if (members.size() == 1) {  // fall back to the point above the GT
        used[s] = 1;
        in.points.push_back({w.city.gts()[s].x, w.city.gts()[s].y, z});
        in.gts.push_back({s});
        break;
      }
      members.pop_back();
    }
  }
  order_by_tour(in);
  return in;
}

}  // namespace tdctm::test
