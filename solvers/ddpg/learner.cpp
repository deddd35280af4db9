#include "ddpg/learner.hpp"

#include "tdctm/plan/follower.hpp"
#include "tdctm/plan/gt_order.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <utility>
#include <vector>

namespace tdctm::ddpg {

const char* to_string(StateKind s) {
  return s == StateKind::kPaper ? "paper" : "nearest";
}
const char* to_string(ActionKind a) { return a == ActionKind::kPolar ? "polar" : "cartesian"; }
const char* to_string(RewardKind r) { return r == RewardKind::kPaper ? "paper" : "time"; }
const char* to_string(PotentialKind p) { return p == PotentialKind::kNearest ? "nearest" : "tour"; }

bool LearnerOptions::is_valid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (nearest < 1 || nearest > kMaxNearest)
    return fail("nearest = " + std::to_string(nearest) + ", allowed: [1, " +
                std::to_string(kMaxNearest) + "]");
  if (!(vertical_scale > 0 && vertical_scale <= 1))
    return fail("vertical_scale = " + std::to_string(vertical_scale) + ", allowed: (0, 1]");
  if (stall < 0 || stall > 100000)
    return fail("stall = " + std::to_string(stall) + ", allowed: [0, 100000] (0 = off)");
  if (stall > 0 && state == StateKind::kPaper)
    return fail("stall = " + std::to_string(stall) + " needs state=nearest (the paper's state "
                "has no such feature)");
  if (stay_inside && action != ActionKind::kCartesian)
    return fail("stay_inside = true needs action=cartesian");
  if (rotate && (state != StateKind::kNearest || action != ActionKind::kCartesian))
    return fail("rotate = true needs state=nearest and action=cartesian");
  if (path && state != StateKind::kNearest)
    return fail(std::string("path = true needs state=nearest (state is ") + to_string(state) + ")");
  if (path_exact < 0 || path_exact > kMaxPathExact)
    return fail("path_exact = " + std::to_string(path_exact) + ", allowed: [0, " +
                std::to_string(kMaxPathExact) + "] (0 = off)");
  if (path_exact > 0 && !path) return fail("path_exact > 0 needs path = true");
  if (path_cover < 0 || path_cover > kMaxPathCover)
    return fail("path_cover = " + std::to_string(path_cover) + ", allowed: [0, " +
                std::to_string(kMaxPathCover) + "] (0 = off)");
  if (path_cover > 0 && !path) return fail("path_cover > 0 needs path = true");
  if (lookahead && !(approach && path))
    return fail("lookahead = true needs approach = true and path = true");
  if (approach && state != StateKind::kNearest)
    return fail(std::string("approach = true needs state=nearest (state is ") + to_string(state) +
                ")");
  if (los && state != StateKind::kNearest)
    return fail(std::string("los = true needs state=nearest (state is ") + to_string(state) + ")");
  if (!(std::isfinite(shaping) && shaping >= 0))
    return fail("shaping = " + std::to_string(shaping) + ", allowed: >= 0");
  return true;
}

using plan::cover_approach;
using plan::in_approach_range;

Learner::Learner(const scenario::Params& p, const LearnerOptions& o) : p_(&p), o_(o) {
  mst_d_.reserve(static_cast<size_t>(p.gts.count));
  mst_i_.reserve(static_cast<size_t>(p.gts.count));
  std::string err;
  if (!o_.is_valid(&err)) throw std::invalid_argument("ddpg: " + err);
}

int Learner::state_dim(int k) const {
  switch (o_.state) {
    case StateKind::kPaper: return 2 * k + 4;
    case StateKind::kNearest:
      return nearest_features() * o_.nearest + 5 + (o_.stall > 0) + (o_.rotate ? 2 : 0);
  }
  return 0;
}

void Learner::observe(const env::Env& e, float* out) const {
  if (o_.state == StateKind::kPaper) {
    const auto obs = e.observation();
    std::copy(obs.begin(), obs.end(), out);
    return;
  }
  const double D = p_->city.area_m;
  const Vec3 q = e.position();
  float* o = out;
  const int m = o_.nearest;
  // With path, the first M GTs of path_order; else the M nearest unserved GTs by squared
  // horizontal distance, kept sorted by insertion (M is small: O(K M) with no allocation; ties
  // keep the lower index first).
  std::array<std::pair<double, int>, LearnerOptions::kMaxNearest> best;
  int found = 0;
  // path_cover: the spot that serves each listed GT (when `covered`).
  std::array<Vec3, LearnerOptions::kMaxNearest> cover_at;
  bool covered = false;
  if (o_.path) {
    std::array<int, LearnerOptions::kMaxNearest> order;
    found = path_order(e, order.data(), m, cover_at.data(), &covered);
    for (int i = 0; i < found; ++i) {
      const Vec3 g = e.city().gt(order[i]);
      best[i] = {(g.x - q.x) * (g.x - q.x) + (g.y - q.y) * (g.y - q.y), order[i]};
    }
  } else {
    for (int k = 0; k < e.gt_count(); ++k) {
      if (e.served(k)) continue;
      const Vec3 g = e.city().gt(k);
      const double d2 = (g.x - q.x) * (g.x - q.x) + (g.y - q.y) * (g.y - q.y);
      if (found == m && d2 >= best[m - 1].first) continue;
      int i = found < m ? found++ : m - 1;
      while (i > 0 && best[i - 1].first > d2) {
        best[i] = best[i - 1];
        --i;
      }
      best[i] = {d2, k};
    }
  }
  // rotate: the frame of the first listed (the nearest, or the path's first); the same choice
  // as frame_angle().
  // lookahead: each listed GT's approach point on the way to the next listed (path order).
  std::array<Vec3, LearnerOptions::kMaxNearest> listed;
  for (int i = 0; i < found; ++i) listed[i] = e.city().gt(best[i].second);
  auto next_of = [&](int i) -> const Vec3* {
    return o_.lookahead && i + 1 < found ? &listed[i + 1] : nullptr;
  };
  // With approach, each listed GT's approach point, computed once (the frame uses the first).
  std::array<Vec3, LearnerOptions::kMaxNearest> ap;
  if (o_.approach)
    for (int i = 0; i < found; ++i)
      ap[i] = covered ? cover_approach(e, listed[i], q, cover_at[i])
                      : approach_point(e, best[i].second, next_of(i));
  double alpha = 0, ca = 1, sa = 0;
  if (o_.rotate && found > 0) {
    alpha = heading_to(q, listed[0], o_.approach ? &ap[0] : nullptr);
    ca = std::cos(alpha), sa = std::sin(alpha);
  }
  const int nf = nearest_features();
  for (int i = 0; i < m; ++i, o += nf) {
    if (i >= found) {
      std::fill(o, o + nf, 0.0f);
      continue;
    }
    const Vec3 g = e.city().gt(best[i].second);
    const double dx = (g.x - q.x) / D, dy = (g.y - q.y) / D;
    // Turned by -alpha (identity without rotate).
    o[0] = static_cast<float>(ca * dx + sa * dy);
    o[1] = static_cast<float>(-sa * dx + ca * dy);
    o[2] = static_cast<float>(std::sqrt(best[i].first) / D);
    o[3] = 1.0f;
    int f = kNearestFeatures;
    if (o_.los) o[f++] = e.city().los(q, g) ? 1.0f : 0.0f;
    if (o_.approach) {
      const Vec3& a = ap[i];
      const double ax = (a.x - q.x) / D, ay = (a.y - q.y) / D;
      o[f++] = static_cast<float>(ca * ax + sa * ay);
      o[f++] = static_cast<float>(-sa * ax + ca * ay);
      o[f++] = static_cast<float>((a.z - q.z) / (p_->uav.z_max_m - p_->uav.z_min_m));
    }
  }
  write_own(e, o, alpha);
}

double Learner::heading_to(const Vec3& q, const Vec3& g, const Vec3* approach) {
  // Toward the approach point while it is a metre or more away horizontally; at it (or
  // straight below or above it), toward the GT.
  const Vec3 t = approach && std::hypot(approach->x - q.x, approach->y - q.y) >= 1.0 ? *approach : g;
  return std::atan2(t.y - q.y, t.x - q.x);
}

double Learner::frame_toward(const env::Env& e, int k, const Vec3* next) const {
  const Vec3 q = e.position(), g = e.city().gt(k);
  if (!o_.approach) return heading_to(q, g, nullptr);
  const Vec3 a = approach_point(e, k, next);
  return heading_to(q, g, &a);
}

double Learner::frame_angle(const env::Env& e) const {
  if (!o_.rotate) return 0.0;
  const Vec3 q = e.position();
  if (o_.path) {
    int two[2] = {-1, -1};
    Vec3 at[2];
    bool covered = false;
    // As observe(): the next listed GT exists only when the state lists two or more.
    const int n = path_order(e, two, o_.lookahead ? std::min(2, o_.nearest) : 1, at, &covered);
    if (n == 0) return 0.0;
    if (covered) {
      const Vec3 g = e.city().gt(two[0]);
      if (!o_.approach) return heading_to(q, g, nullptr);
      const Vec3 a = cover_approach(e, g, q, at[0]);
      return heading_to(q, g, &a);
    }
    const Vec3 next = n > 1 ? e.city().gt(two[1]) : Vec3{};
    return frame_toward(e, two[0], n > 1 ? &next : nullptr);
  }
  const int nearest = nearest_unserved(e);
  return nearest < 0 ? 0.0 : frame_toward(e, nearest);
}

int Learner::nearest_unserved(const env::Env& e) const {
  const Vec3 q = e.position();
  double best = std::numeric_limits<double>::infinity();
  int nearest = -1;
  for (int k = 0; k < e.gt_count(); ++k) {
    if (e.served(k)) continue;
    const Vec3 g = e.city().gt(k);
    const double d2 = (g.x - q.x) * (g.x - q.x) + (g.y - q.y) * (g.y - q.y);
    if (d2 < best) best = d2, nearest = k;
  }
  return nearest;
}

Vec3 Learner::rule_target(const env::Env& e) const {
  const Vec3 q = e.position();
  int two[2] = {-1, -1};
  Vec3 at[2];
  bool covered = false;
  int n = 0;
  if (o_.path) {
    // As observe(): the next listed GT exists only when the state lists two or more.
    n = path_order(e, two, o_.lookahead ? std::min(2, o_.nearest) : 1, at, &covered);
  } else {
    two[0] = nearest_unserved(e);
    n = two[0] >= 0 ? 1 : 0;
  }
  if (n == 0) return q;
  const Vec3 g = e.city().gt(two[0]);
  const Vec3 above{g.x, g.y, q.z};
  Vec3 a = above;
  if (covered) {
    a = o_.approach ? cover_approach(e, g, q, at[0]) : at[0];
  } else if (o_.approach) {
    const Vec3 next = n > 1 ? e.city().gt(two[1]) : Vec3{};
    a = approach_point(e, two[0], n > 1 ? &next : nullptr);
  }
  return norm(a - q) >= 1.0 ? a : above;
}

Vec3 Learner::approach_point(const env::Env& e, int k, const Vec3* next) const {
  return plan::approach_point(e, k, next);
}

std::vector<Vec3> Learner::spots(const env::Env& e, int k) const { return orders_.spots(e, k); }

int Learner::path_order(const env::Env& e, int* out, int m, Vec3* spot_of, bool* covered) const {
  plan::GtOrderOptions o;
  o.exact = o_.path_exact;
  o.cover = o_.path_cover;
  return orders_.order(e, o, out, m, spot_of, covered);
}

void Learner::write_own(const env::Env& e, float* o, double alpha) const {
  const double D = p_->city.area_m;
  const Vec3 q = e.position();
  const auto& u = p_->uav;
  o[0] = static_cast<float>(q.x / D);
  o[1] = static_cast<float>(q.y / D);
  o[2] = static_cast<float>((q.z - u.z_min_m) / (u.z_max_m - u.z_min_m));
  o[3] = static_cast<float>(static_cast<double>(e.step_index()) / p_->mission.max_steps);
  o[4] = static_cast<float>(static_cast<double>(e.gt_count() - e.served_count()) /
                            std::max(1, e.gt_count()));
  int n = 5;
  if (o_.stall > 0)
    o[n++] = static_cast<float>(
        std::min(1.0, static_cast<double>(e.step_index() - e.last_service_step()) / o_.stall));
  if (o_.rotate) {
    o[n++] = static_cast<float>(std::cos(alpha));
    o[n++] = static_cast<float>(std::sin(alpha));
  }
}

env::Action Learner::action(const float* u) const {
  const double vmax = p_->uav.max_speed_mps;
  if (o_.action == ActionKind::kPolar)
    return {(u[0] + 1.0) / 2.0 * vmax, (u[1] + 1.0) / 2.0 * std::numbers::pi,
            (u[2] + 1.0) * std::numbers::pi};
  const double dx = u[0], dy = u[1], dz = o_.vertical_scale * u[2];
  const double len = std::sqrt(dx * dx + dy * dy + dz * dz);
  if (!(len > 1e-9)) return {0.0, 0.0, 0.0};
  const double f = std::min(1.0, len);  // share of a full step (v_max delta_ft)
  double theta = std::atan2(dy, dx);
  if (theta <= 0) theta += 2 * std::numbers::pi;
  return {f * vmax, std::acos(std::clamp(dz / len, -1.0, 1.0)), theta};
}

env::Action Learner::action(const env::Env& e, const float* u) const {
  env::Action a = action(u);
  if (o_.rotate && a.v != 0) {
    // The heading turned by +alpha, into the world's frame (theta kept in (0, 2 pi]).
    a.theta += frame_angle(e);
    a.theta -= 2 * std::numbers::pi * std::ceil(a.theta / (2 * std::numbers::pi) - 1);
  }
  if (!o_.stay_inside || a.v == 0) return a;
  const Vec3 q = e.position();
  return plan::step_toward(e, q, plan::landing(e, q, a));
}

double Learner::potential(const env::Env& e) const {
  const int left = e.gt_count() - e.served_count();
  if (left == 0) return 0.0;
  const Vec3 q = e.position();
  if (o_.potential == PotentialKind::kTour) {
    // Prim's algorithm from the UAV over the unserved GTs (horizontal distances).
    mst_d_.resize(e.gt_count());
    mst_i_.clear();
    for (int k = 0; k < e.gt_count(); ++k)
      if (!e.served(k)) mst_i_.push_back(k);
    const int n = static_cast<int>(mst_i_.size());
    auto d = [&](double ax, double ay, int k) {
      const Vec3 g = e.city().gt(k);
      return std::hypot(g.x - ax, g.y - ay);
    };
    for (int j = 0; j < n; ++j) mst_d_[j] = d(q.x, q.y, mst_i_[j]);
    double total = 0;
    for (int left_n = n; left_n > 0; --left_n) {
      int best = 0;
      for (int j = 1; j < left_n; ++j)
        if (mst_d_[j] < mst_d_[best]) best = j;
      total += mst_d_[best];
      const Vec3 g = e.city().gt(mst_i_[best]);
      std::swap(mst_i_[best], mst_i_[left_n - 1]);
      std::swap(mst_d_[best], mst_d_[left_n - 1]);
      for (int j = 0; j < left_n - 1; ++j) mst_d_[j] = std::min(mst_d_[j], d(g.x, g.y, mst_i_[j]));
    }
    return -total / (p_->uav.max_speed_mps * p_->uav.flight_time_s);
  }
  double d2 = std::numeric_limits<double>::infinity();
  for (int k = 0; k < e.gt_count(); ++k) {
    if (e.served(k)) continue;
    const Vec3 g = e.city().gt(k);
    d2 = std::min(d2, (g.x - q.x) * (g.x - q.x) + (g.y - q.y) * (g.y - q.y));
  }
  return -(left + std::sqrt(d2) / (std::sqrt(2.0) * p_->city.area_m));
}

}  // namespace tdctm::ddpg
