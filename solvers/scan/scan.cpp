// Scan: the paper's strip track. Parallel lanes across the whole area at one altitude, flown
// as a boustrophedon from the corner nearest the start, so every point of the area passes
// within the coverage radius of a lane. Map-agnostic, like the paper's.
//
// Lane spacing (auto): twice the los_only coverage radius at the altitude,
//   r(z) = sqrt(d_los^2 - z^2),  d_los = the LoS distance at which rho1 = rho_th,
// times `coverage` (default 0.7). With coverage 1 only GTs with line of sight at the lane's
// full radius are covered; in the paper's city roofs (up to 50 m) hide GTs seen at shallow
// angles: measured over 10 seeds x 40 GTs, coverage 1 leaves 43 of 400 GTs out of reach of
// every lane point, 0.8 leaves 14, and 0.3 to 0.7 leave 2 to 5 (GTs in street canyons,
// visible only from a narrow cone). 0.7 is the widest spacing at that floor; the shared
// follower reaches the rest after the sweep.
#include <cmath>

#include "tdctm/harness/solver.hpp"
#include "tdctm/plan/follower.hpp"

namespace tdctm::harness {

namespace {

struct ScanOptions {
  // Flight altitude (m); 0 = the top of the flight band (z_max), where line of sight is most
  // likely. Lower altitudes widen the radius but see GTs at shallower angles.
  double altitude = 0;
  // Lane spacing (m); 0 = derived from the coverage radius (see above).
  double spacing = 0;
  // Fraction of the coverage radius used for the auto spacing: 1 = geometric coverage only.
  double coverage = 0.7;
  // Lanes along x ("x") or along y ("y").
  std::string orientation = "x";
};

class Scan final : public Solver {
 public:
  Scan() : set_("scan") {
    set_.add("altitude", &o_.altitude, 0, 1e5, "flight altitude in m; 0 = z_max");
    set_.add("spacing", &o_.spacing, 0, 1e6, "lane spacing in m; 0 = auto from the channel");
    set_.add("coverage", &o_.coverage, 0.01, 1, "fraction of the coverage radius (auto spacing)");
    set_.add("orientation", &o_.orientation, {"x", "y"}, "lanes along x or along y");
  }
  Capabilities capabilities() const override { return {false, false, false, false}; }
  OptionSet& options() override { return set_; }

  Summary prepare(const env::World& w, const Budget&) override {
    const auto& u = w.params.uav;
    alt_ = o_.altitude > 0 ? o_.altitude : u.z_max_m;
    Summary s;
    s.decided_by = "fixed lanes over the whole area (no GT position used)";
    if (alt_ < u.z_min_m || alt_ > u.z_max_m) {
      s.status = Status::kInfeasible;
      s.message = "altitude " + std::to_string(alt_) + " m is outside the flight band [" +
                  std::to_string(u.z_min_m) + ", " + std::to_string(u.z_max_m) + "]";
      return s;
    }
    const double d = w.los_model.los_range_m();
    radius_ = d > alt_ ? std::sqrt(d * d - alt_ * alt_) : 0.0;
    spacing_ = o_.spacing > 0 ? o_.spacing : 2 * radius_ * o_.coverage;
    if (!(spacing_ > 0)) {
      s.status = Status::kInfeasible;
      s.message = "no coverage at altitude " + std::to_string(alt_) + " m (LoS range " +
                  std::to_string(d) + " m); set spacing";
      return s;
    }
    const double D = w.params.city.area_m;
    lanes_ = std::max(1, static_cast<int>(std::ceil(D / spacing_ - 1e-9)));
    s.message = std::to_string(lanes_) + " lanes, " + std::to_string(D / lanes_) +
                " m apart at " + std::to_string(alt_) + " m (coverage radius " +
                std::to_string(radius_) + " m)";
    s.extra = {{"altitude_m", alt_}, {"coverage_radius_m", radius_}, {"lanes", lanes_},
               {"lane_pitch_m", D / lanes_}};
    return s;
  }

  Episode episode(const env::World& w, const env::Realization& r) const override {
    const double D = w.params.city.area_m;
    const double pitch = D / lanes_;
    const bool along_x = o_.orientation == "x";
    // In lane coordinates (a along the lane, b across): lanes at b = (i + 0.5) pitch, from
    // a = 0 to a = D. The corner nearest the start picks where the sweep begins.
    const double sa = along_x ? r.start.x : r.start.y, sb = along_x ? r.start.y : r.start.x;
    const bool from_low_a = sa <= D / 2, from_low_b = sb <= D / 2;
    plan::Route route;
    for (int i = 0; i < lanes_; ++i) {
      const int lane = from_low_b ? i : lanes_ - 1 - i;
      const double b = (lane + 0.5) * pitch;
      const bool forward = (i % 2 == 0) == from_low_a;
      for (double a : {forward ? 0.0 : D, forward ? D : 0.0})
        route.push_back({along_x ? Vec3{a, b, alt_} : Vec3{b, a, alt_}, {}});
    }
    Episode ep;
    ep.info = {{"route_length_m", plan::route_length(r.start, route)}, {"waypoints", route.size()}};
    ep.policy = plan::follow_route(std::move(route));
    return ep;
  }

 private:
  ScanOptions o_;
  OptionSet set_;
  double alt_ = 0, radius_ = 0, spacing_ = 0;
  int lanes_ = 1;
};

}  // namespace

void register_solver_scan(Registry& r) {
  r.add("scan", "The paper's strip track: parallel lanes over the whole area",
        [] { return std::make_unique<Scan>(); });
}

}  // namespace tdctm::harness
