// The buildings a planner must fly around: every building box that reaches the flight band,
// inflated by a clearance margin, with exact point and segment tests. Immutable; shared by all
// threads. In the paper's city (roofs at most 50 m, z_min = 75 m) the set is empty.
#pragma once
#include <vector>

#include "tdctm/city/city.hpp"
#include "tdctm/util/geometry.hpp"

namespace tdctm::plan {

class Obstacles {
 public:
  // Boxes [x0 - m, x1 + m] x [y0 - m, y1 + m] x [0, h + m] of the buildings whose inflated top
  // reaches z_min (the others lie wholly below the flight band). margin_m >= 0.
  Obstacles(const city::City& city, double z_min_m, double margin_m);

  double margin_m() const { return margin_m_; }
  bool empty() const { return boxes_.empty(); }
  const std::vector<city::Building>& boxes() const { return boxes_; }

  // Outside every inflated box (closed boxes: touching one is not free).
  bool point_free(const Vec3& q) const;
  // The closed segment [a, b] meets no inflated box. Exact (slab test), no sampling.
  bool segment_free(const Vec3& a, const Vec3& b) const;
  // The fraction t in [0, 1] at which [a, b] first touches an inflated box; 1 when free.
  double first_contact(const Vec3& a, const Vec3& b) const;
  // Every segment from a point of [a, b] to c is free, tested at points of [a, b] at most
  // step_m apart (and at b). The follower may turn toward c from any step end on [a, b] once
  // the GTs it flies for are served; between two tested points the swept segments lie within
  // step_m of tested ones, so step_m below the margin keeps them clear of the real building.
  bool fan_free(const Vec3& a, const Vec3& b, const Vec3& c, double step_m) const;

 private:
  double margin_m_;
  std::vector<city::Building> boxes_;
};

}  // namespace tdctm::plan
