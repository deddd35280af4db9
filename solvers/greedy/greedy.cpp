// Greedy: fly straight to the point above the nearest unserved GT at z_max, through the shared
// follower (so it goes around a building in its way like every planner), until every GT is
// served. No map, no plan, no training: the yardstick a learned policy must beat
// and the simplest "reasonable" trajectory in every table. Distances are 3D, from the UAV to
// the point at z_max above each GT; the GT is usually served well before the UAV is overhead,
// since a GT wakes within its coverage radius (about 150 m at z_max in the paper's city).
#include "tdctm/harness/solver.hpp"
#include "tdctm/plan/follower.hpp"

namespace tdctm::harness {

namespace {

class Greedy final : public Solver {
 public:
  Greedy() : set_("greedy") {
    set_.add("altitude", &altitude_, 0, 1e5, "flight altitude in m; 0 = z_max");
  }
  Capabilities capabilities() const override { return {false, false, false, false}; }
  OptionSet& options() override { return set_; }
  Summary prepare(const env::World& w, const Budget&) override {
    const auto& u = w.params.uav;
    alt_ = altitude_ > 0 ? altitude_ : u.z_max_m;
    Summary s;
    s.decided_by = "rule: nearest unserved GT first, straight at a fixed altitude";
    if (alt_ < u.z_min_m || alt_ > u.z_max_m) {
      s.status = Status::kInfeasible;
      s.message = "altitude " + std::to_string(alt_) + " m is outside the flight band [" +
                  std::to_string(u.z_min_m) + ", " + std::to_string(u.z_max_m) + "]";
    }
    return s;
  }
  Episode episode(const env::World&, const env::Realization&) const override {
    Episode ep;
    ep.policy = plan::follow_route({}, alt_);
    return ep;
  }

 private:
  double altitude_ = 0, alt_ = 0;
  OptionSet set_;
};

}  // namespace

void register_solver_greedy(Registry& r) {
  r.add("greedy", "Nearest unserved GT first, straight at z_max (the yardstick)",
        [] { return std::make_unique<Greedy>(); });
}

}  // namespace tdctm::harness
