// The refinement driver: checks, grouping, the backend solves, line-of-sight repair and the
// guard that keeps the result no worse than the input.
#include "refine/refine.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "refine/problem.hpp"

namespace tdctm::refine {

namespace {

// A GT counts as in range up to (1 + kRangeSlack) R: the solvers meet the normalised range
// constraint to about 1e-9, and 1e-6 R (0.2 mm at R = 190 m) costs 1e-5 dB of the margin.
constexpr double kRangeSlack = 1e-6;
// Points may leave the flight box by this much (m): Ipopt relaxes bounds by 1e-8 relative.
constexpr double kBoxSlack = 1e-6;

template <class T>
std::string out_of_range(const char* name, const T& value, const char* range) {
  std::ostringstream os;
  os << name << " = " << value << " is out of range: must be " << range;
  return os.str();
}

bool finite(const Vec3& q) {
  return std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z);
}

double range_m(const env::World& w, double margin_db) {
  return w.los_model.los_range_m() * std::pow(10.0, -margin_db / 20.0);
}

Vec3 clamp_to_box(const env::World& w, Vec3 q) {
  const auto& p = w.params;
  q.x = std::clamp(q.x, 0.0, p.city.area_m);
  q.y = std::clamp(q.y, 0.0, p.city.area_m);
  q.z = std::clamp(q.z, p.uav.z_min_m, p.uav.z_max_m);
  return q;
}

// Broken constraints of one point: outside the box or inside a building (1), plus each GT
// without LoS or beyond the range.
int point_violations(const env::World& w, const Vec3& q, const std::vector<int>& gts, double r) {
  const auto& p = w.params;
  const double D = p.city.area_m;
  int bad = 0;
  if (!finite(q) || q.x < -kBoxSlack || q.x > D + kBoxSlack || q.y < -kBoxSlack ||
      q.y > D + kBoxSlack || q.z < p.uav.z_min_m - kBoxSlack || q.z > p.uav.z_max_m + kBoxSlack ||
      w.city.inside_building(q))
    ++bad;
  const double r2 = r * r * (1 + kRangeSlack) * (1 + kRangeSlack);
  for (int k : gts) {
    const Vec3 g = w.city.gt(k);
    if (!(dist2(q, g) <= r2) || !w.city.sees(k, q)) ++bad;
  }
  return bad;
}

// The docs/model.md section 5.3 greedy groups of each point's GTs at the given points, with LoS gains (the
// surrogate's channel: every GT in range has LoS).
std::vector<detail::Group> group_at(const env::World& w, const std::vector<Vec3>& points,
                                    const std::vector<std::vector<int>>& gts) {
  const auto& m = w.los_model;
  size_t kmax = 1;
  for (const auto& g : gts) kmax = std::max(kmax, g.size());
  channel::ServiceWorkspace ws(static_cast<int>(kmax), m.antennas());
  std::vector<double> rho1(kmax);
  std::vector<detail::Group> groups;
  for (size_t k = 0; k < points.size(); ++k) {
    const int count = static_cast<int>(gts[k].size());
    if (count == 0) continue;
    for (int i = 0; i < count; ++i) rho1[i] = m.rho1_los_only(points[k], gts[k][i], true);
    const auto sr =
        channel::serve(m, ws, points[k], gts[k].data(), rho1.data(), rho1.data(), count, 0, 0,
                       w.file_bits.data(), w.params.channel.bandwidth_hz);
    const size_t first = groups.size();
    for (int g = 0; g < sr.groups; ++g) groups.push_back({static_cast<int>(k), {}});
    // Members in the order of the point's list (group_of is indexed by that position).
    for (int i = 0; i < count; ++i) groups[first + ws.group_of[i]].gts.push_back(gts[k][i]);
  }
  return groups;
}

bool same_groups(const std::vector<detail::Group>& a, const std::vector<detail::Group>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].point != b[i].point || a[i].gts != b[i].gts) return false;
  return true;
}

// Moves cand back toward orig (which must satisfy every constraint of the point) by bisection
// on the segment, to the feasible end of the last bracket (within 1e-6 m).
Vec3 repair_point(const env::World& w, const Vec3& orig, const Vec3& cand,
                  const std::vector<int>& gts, double r) {
  double lo = 0, hi = 1;
  const double len = dist(orig, cand);
  for (int it = 0; it < 60 && (hi - lo) * len > 1e-6; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (point_violations(w, orig + mid * (cand - orig), gts, r) == 0)
      lo = mid;
    else
      hi = mid;
  }
  return orig + lo * (cand - orig);
}

// Repairs every point of cand that breaks a constraint its input point meets; returns how many.
int repair(const env::World& w, const std::vector<Vec3>& orig, std::vector<Vec3>& cand,
           const std::vector<std::vector<int>>& gts, double r) {
  int repaired = 0;
  for (size_t k = 0; k < cand.size(); ++k) {
    if (point_violations(w, cand[k], gts[k], r) == 0) continue;
    if (point_violations(w, orig[k], gts[k], r) != 0) continue;  // nothing feasible to go back to
    cand[k] = repair_point(w, orig[k], cand[k], gts[k], r);
    ++repaired;
  }
  return repaired;
}

void check_input(const env::World& w, const RefineInput& in) {
  if (in.points.size() != in.gts.size()) {
    throw std::invalid_argument("RefineInput: " + std::to_string(in.points.size()) +
                                " points but " + std::to_string(in.gts.size()) +
                                " GT lists; need one list per point");
  }
  if (!finite(in.start)) throw std::invalid_argument("RefineInput.start is not finite");
  const int K = w.city.gt_count();
  std::vector<char> seen(K, 0);
  for (size_t k = 0; k < in.points.size(); ++k) {
    if (!finite(in.points[k]))
      throw std::invalid_argument("RefineInput.points[" + std::to_string(k) + "] is not finite");
    for (int j : in.gts[k]) {
      if (j < 0 || j >= K) {
        throw std::invalid_argument("RefineInput.gts[" + std::to_string(k) + "] holds GT " +
                                    std::to_string(j) + ", outside [0, " + std::to_string(K) + ")");
      }
      if (seen[j]++) {
        throw std::invalid_argument("RefineInput.gts: GT " + std::to_string(j) +
                                    " is assigned to more than one point (a GT is served once)");
      }
    }
  }
}

std::vector<double> flatten(const std::vector<Vec3>& pts) {
  std::vector<double> x;
  x.reserve(3 * pts.size());
  for (const auto& q : pts) x.insert(x.end(), {q.x, q.y, q.z});
  return x;
}

std::vector<Vec3> unflatten(const std::vector<double>& x) {
  std::vector<Vec3> pts(x.size() / 3);
  for (size_t k = 0; k < pts.size(); ++k) pts[k] = {x[3 * k], x[3 * k + 1], x[3 * k + 2]};
  return pts;
}

// Not worse than the input: fewer broken constraints, or as many and neither exact cost higher.
bool no_worse(const RouteCost& c, const RouteCost& before) {
  if (c.violations != before.violations) return c.violations < before.violations;
  return c.total_s() <= before.total_s() && c.stepped_total_s() <= before.stepped_total_s();
}

}  // namespace

std::string RefineOptions::validate() const {
  if (backend != "ipopt" && backend != "nlopt" && backend != "nlopt_cobyla" && backend != "ceres")
    return "RefineOptions.backend = \"" + backend +
           "\" is not a backend: must be one of ipopt, nlopt, nlopt_cobyla, ceres";
  if (!(margin_db >= 0 && margin_db <= 30))
    return out_of_range("RefineOptions.margin_db", margin_db, "in [0, 30] dB");
  if (max_iterations < 1)
    return out_of_range("RefineOptions.max_iterations", max_iterations, ">= 1");
  if (max_evaluations < 1)
    return out_of_range("RefineOptions.max_evaluations", max_evaluations, ">= 1");
  if (!(tolerance > 0 && tolerance < 1))
    return out_of_range("RefineOptions.tolerance", tolerance, "in (0, 1)");
  if (!(smoothing_m > 0 && smoothing_m <= 100))
    return out_of_range("RefineOptions.smoothing_m", smoothing_m, "in (0, 100] m");
  if (hover != "zf" && hover != "none")
    return "RefineOptions.hover = \"" + hover + "\" is not a hover model: must be zf or none";
  if (rounds < 1 || rounds > 100)
    return out_of_range("RefineOptions.rounds", rounds, "in [1, 100]");
  if (ipopt_hessian != "exact" && ipopt_hessian != "limited-memory")
    return "RefineOptions.ipopt_hessian = \"" + ipopt_hessian +
           "\" is not a Hessian mode: must be exact or limited-memory";
  if (!(time_limit_s >= 0 && std::isfinite(time_limit_s)))
    return out_of_range("RefineOptions.time_limit_s", time_limit_s, "finite and >= 0 (0 = none)");
  return {};
}

RouteCost evaluate(const env::World& w, const Vec3& start, const std::vector<Vec3>& points,
                   const std::vector<std::vector<int>>& gts, double margin_db) {
  const auto& p = w.params;
  const auto& m = w.los_model;
  const double step_m = p.uav.max_speed_mps * p.uav.flight_time_s;
  const double r = range_m(w, margin_db);
  RouteCost c;
  size_t kmax = 1;
  for (const auto& g : gts) kmax = std::max(kmax, g.size());
  channel::ServiceWorkspace ws(static_cast<int>(kmax), m.antennas());
  std::vector<double> gain(kmax);
  Vec3 prev = start;
  for (size_t k = 0; k < points.size(); ++k) {
    const double len = dist(prev, points[k]);
    c.length_m += len;
    // A leg of exactly n steps in exact arithmetic may come out a hair above n in floating
    // point; the follower lands on a waypoint closer than one step, so it takes n steps.
    c.flight_stepped_s += std::ceil(len / step_m - 1e-9) * p.uav.flight_time_s;
    prev = points[k];
    const int count = static_cast<int>(gts[k].size());
    for (int i = 0; i < count; ++i) {
      const int j = gts[k][i];
      gain[i] = m.rho1_los_only(points[k], j, w.city.sees(j, points[k]));
    }
    if (count > 0) {
      c.hover_s += channel::serve(m, ws, points[k], gts[k].data(), gain.data(), gain.data(), count,
                                  0, 0, w.file_bits.data(), p.channel.bandwidth_hz)
                       .hover_s;
    }
    c.violations += point_violations(w, points[k], gts[k], r);
  }
  c.flight_s = c.length_m / p.uav.max_speed_mps;
  return c;
}

RefineResult refine(const env::World& w, const RefineInput& in, const RefineOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  if (const std::string err = o.validate(); !err.empty()) throw std::invalid_argument(err);
  check_input(w, in);

  RefineResult res;
  res.backend = o.backend;
  const RouteCost before = evaluate(w, in.start, in.points, in.gts, o.margin_db);
  res.cost_before_s = before.total_s();
  res.stepped_cost_before_s = before.stepped_total_s();
  res.hover_before_s = before.hover_s;
  res.violations_before = before.violations;
  const double r = range_m(w, o.margin_db);

  std::vector<Vec3> start_pts(in.points.size());
  for (size_t k = 0; k < in.points.size(); ++k) start_pts[k] = clamp_to_box(w, in.points[k]);
  std::vector<std::string> messages;
  res.status = "converged";
  res.points = in.points;
  res.kept_fraction = in.points.empty() ? 1 : 0;  // nothing to move: trivially all of it
  RouteCost after = before;
  // A candidate replaces the best so far if it is no worse than the input and cheaper.
  auto consider = [&](std::vector<Vec3>& cand, double fraction) {
    const RouteCost c = evaluate(w, in.start, cand, in.gts, o.margin_db);
    if (!no_worse(c, before)) return false;
    if (res.kept_fraction > 0 &&
        !(c.violations < after.violations ||
          (c.violations == after.violations && c.total_s() < after.total_s())))
      return false;
    res.points = cand;
    res.kept_fraction = fraction;
    after = c;
    return true;
  };

  std::vector<Vec3> first_refined;
  if (!in.points.empty()) {
    auto groups = group_at(w, start_pts, in.gts);
    std::vector<double> r2;
    for (const auto& g : in.gts) r2.insert(r2.end(), g.size(), r * r);
    std::vector<Vec3> pts = start_pts;  // where each round starts: feasible where the input is
    std::vector<double> x = flatten(pts);
    for (int round = 0; round < o.rounds; ++round) {
      const detail::Problem prob(w, in, o, groups, r2);
      if (!std::isfinite(prob.objective(x.data(), nullptr))) {
        res.status = "failed";
        messages.push_back("singular zero-forcing group at the starting point");
        break;
      }
      prob.evaluations = 0;
      detail::BackendReport rep;
      const auto ts = std::chrono::steady_clock::now();
      if (o.backend == "ipopt")
        rep = detail::solve_ipopt(prob, x, o);
      else if (o.backend == "nlopt")
        rep = detail::solve_nlopt(prob, x, o, false);
      else if (o.backend == "nlopt_cobyla")
        rep = detail::solve_nlopt(prob, x, o, true);
      else
        rep = detail::solve_ceres(prob, x, o);
      res.solve_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
      res.iterations += rep.iterations;
      res.evaluations += static_cast<int>(prob.evaluations);
      ++res.solves;
      res.status = rep.status;
      messages.push_back(rep.message);
      std::vector<Vec3> refined = unflatten(x);
      for (auto& q : refined) q = clamp_to_box(w, q);
      if (round == 0) {
        first_refined = refined;
        const auto xr = flatten(refined);
        res.objective_s = prob.objective(xr.data(), nullptr);
      }
      if (rep.status == "failed") break;
      // Repair toward this round's start (feasible wherever the input point is).
      std::vector<Vec3> cand = refined;
      const int repaired = repair(w, pts, cand, in.gts, r);
      res.repaired += repaired;
      consider(cand, 1.0);
      // Solve again if a repair shrank a disc or the grouping changed at the repaired points.
      bool again = false;
      size_t j = 0;
      for (size_t k = 0; k < cand.size(); ++k)
        for (int g : in.gts[k]) {
          const Vec3 wg = w.city.gt(g);
          if (!(cand[k] == refined[k]) && !w.city.sees(g, refined[k])) {
            const double d2 = dist2(cand[k], wg);
            if (d2 < r2[j] * (1 - 1e-6)) r2[j] = d2, again = true;
          }
          ++j;
        }
      auto next = group_at(w, cand, in.gts);
      if (!same_groups(next, groups)) again = true;
      if (!again) break;
      if (round + 1 < o.rounds)
        messages.push_back(repaired > 0 ? "discs shrunk where LoS was lost" : "regrouped");
      groups = std::move(next);
      pts = std::move(cand);
      x = flatten(pts);
    }
  }

  // The guard: when no round gave a route no worse than the input, try fractions of the first
  // round's move (repaired toward the input), then keep the input.
  if (res.kept_fraction == 0 && !first_refined.empty()) {
    for (double t : {0.5, 0.25, 0.125}) {
      std::vector<Vec3> cand(first_refined.size());
      for (size_t k = 0; k < cand.size(); ++k)
        cand[k] = start_pts[k] + t * (first_refined[k] - start_pts[k]);
      repair(w, start_pts, cand, in.gts, r);
      if (consider(cand, t)) break;
    }
  }
  if (res.kept_fraction < 1) {
    std::ostringstream os;
    os << "guard: the refined route was worse than the input; kept " << res.kept_fraction
       << " of the first move";
    messages.push_back(os.str());
  }
  res.cost_after_s = after.total_s();
  res.stepped_cost_after_s = after.stepped_total_s();
  res.hover_after_s = after.hover_s;
  res.violations_after = after.violations;
  for (size_t i = 0; i < messages.size(); ++i) res.message += (i ? "; " : "") + messages[i];
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace tdctm::refine
