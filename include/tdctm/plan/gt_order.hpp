// What a path-assisted observation (solvers ddpg+path and path-rule) reads from the known
// world at each decision, as planning on the city map and the GT positions (no fading, no
// realization):
//   - approach points: where near a GT, in its line-of-sight wake range, the map gives sight
//     of it;
//   - spots: fixed points per world from which each GT can be served;
//   - orders of the unserved GTs: a short open path from the UAV over the GTs (horizontal
//     legs; nearest neighbour and 2-opt, or the shortest by SubsetPaths while few are left),
//     or the least tour over spots that together serve them all (dynamic programming over
//     the GTs served and the last spot).
// GtOrders keeps the tables these build between calls (a spot table per world, path and tour
// tables per set of unserved GTs), keyed by the world's data and the set, so that an answer
// never depends on what was asked before. It is a workspace: one per mission (or training
// environment) and thread, never shared between threads; a copy starts empty.
#pragma once
#include <memory>
#include <vector>

#include "tdctm/env/env.hpp"

namespace tdctm::plan {

// Margin over rho_th (dB) of the approach points and spots: the planners' default
// (plan::CoverageOptions::margin_db), where a GT wakes under Rician fading about 4 times in 5.
inline constexpr double kApproachMarginDb = 1.0;

// The horizontal radius at altitude z of GT g's line-of-sight wake range with
// kApproachMarginDb to spare, x 0.95; -1 where z is out of that range.
double approach_radius(const env::Env& e, const Vec3& g, double z);
// Whether q is within approach_radius(q.z) (plus slack metres) of GT g horizontally and sees
// it on the city map.
bool in_approach_range(const env::Env& e, const Vec3& g, const Vec3& q, double slack = 0);
// The approach point of GT k from the UAV's position q in e: q itself when it is in GT k's
// approach range; else, of the candidates at z = q.z and at z = z_max (the point above the GT,
// 16 points at r / 2 and 32 at r around it, and the point at r toward q) inside the area, the
// nearest to q (3D distance; ties: the order listed) that sees the GT on the city map;
// (x_k, y_k, z_max) when none does. With next, the candidate that sees the GT with the least
// |q c| + horizontal |c next| instead of the nearest (q itself still when it qualifies).
Vec3 approach_point(const env::Env& e, int k, const Vec3* next = nullptr);
// The approach point of GT g served from `spot` on a spot tour: q itself once it is in g's
// approach range, else the spot.
Vec3 cover_approach(const env::Env& e, const Vec3& g, const Vec3& q, const Vec3& spot);

struct GtOrderOptions {
  // The shortest open path (exact) while at most this many GTs are unserved (and two or
  // more), else nearest neighbour + 2-opt. 0 = never exact; at most kMaxExact.
  int exact = 0;
  // The spot tour while at most this many GTs are unserved (and one or more); 0 = never. At
  // most kMaxCover.
  int cover = 0;
  static constexpr int kMaxExact = 14;
  static constexpr int kMaxCover = 12;
};

class GtOrders {
 public:
  GtOrders();
  ~GtOrders();
  GtOrders(const GtOrders&);  // an empty workspace (the tables are caches)
  GtOrders& operator=(const GtOrders&);
  GtOrders(GtOrders&&) noexcept;
  GtOrders& operator=(GtOrders&&) noexcept;

  // The fixed spots of GT k in e's world: at z_max and mid-altitude, the point above the GT,
  // 8 points at r / 2 and 16 at r around it (r = approach_radius), inside the area, that see
  // the GT on the city map; the point above it at z_max when none does.
  const std::vector<Vec3>& spots(const env::Env& e, int k);
  // The unserved GTs of e in order, the first min(m, unserved) written to out; returns their
  // count. With o.cover >= the unserved count: the spot tour's order (GTs one spot serves
  // together consecutively, lower index first), spot_of[i] (when given) the spot that serves
  // out[i], and *covered = true; when some unserved GT has no spot that serves it, the path
  // below instead. Else the open path from the UAV: exact while o.exact >= the unserved count
  // > 1 (ties: the lower GT index first at each place), else nearest neighbour (ties: lower
  // index) and 2-opt (the first improving reversal, scanning segments in order, gains of
  // 1e-9 or more, at most 100 sweeps). Deterministic.
  int order(const env::Env& e, const GtOrderOptions& o, int* out, int m, Vec3* spot_of = nullptr,
            bool* covered = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tdctm::plan
