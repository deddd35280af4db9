// ACO: the paper's baseline. An ant colony (Ant Colony System, Dorigo & Gambardella 1997;
// MAX-MIN Ant System as an option) finds the shortest open route from the start through
// every GT's position at one altitude; the shared follower flies it, skipping a GT's
// waypoint once that GT is served. The authors' own code used 5 ants, 50 iterations and the
// heuristic effectively off: aco:ants=5:iterations=50:beta=0.
#include <chrono>

#include "colony.hpp"
#include "tdctm/harness/solver.hpp"
#include "tdctm/plan/follower.hpp"
#include "tdctm/util/rng.hpp"

namespace tdctm::harness {

namespace {

class Aco final : public Solver {
 public:
  Aco() : set_("aco") {
    auto& c = o_;
    // Well-tuned defaults: ACS with 2-opt on each iteration's best ant (as Dorigo and
    // Gambardella ran it). The paper's authors: ants=5, iterations=50, beta=0,
    // local_search=false.
    c.local_search = true;
    set_.add("variant", &c.variant, {"acs", "mmas"}, "Ant Colony System or MAX-MIN Ant System");
    set_.add("ants", &c.ants, 1, 100000, "tours built per iteration");
    set_.add("iterations", &c.iterations, 0, 100000000, "colony iterations");
    set_.add("alpha", &c.alpha, 0, 100, "pheromone exponent");
    set_.add("beta", &c.beta, 0, 100, "heuristic (1/distance) exponent; 0 = off");
    set_.add("rho", &c.rho, 1e-9, 1, "global evaporation");
    set_.add("xi", &c.xi, 0, 1, "local evaporation (ACS)");
    set_.add("q0", &c.q0, 0, 1, "probability of the greedy choice (ACS)");
    set_.add("candidates", &c.candidates, 1, 100000, "nearest-neighbour candidate list size");
    set_.add("local_search", &c.local_search, "2-opt on each iteration's best ant");
    set_.add("seed", &seed_, 0, std::numeric_limits<long>::max(), "colony seed");
    set_.add("altitude", &altitude_, 0, 1e5, "flight altitude in m; 0 = the start's altitude");
  }
  Capabilities capabilities() const override { return {false, true, false, false}; }
  OptionSet& options() override { return set_; }
  std::string validate_options() const override { return o_.validate(); }

  Summary prepare(const env::World& w, const Budget&) override {
    Summary s;
    s.decided_by = "ant colony tour over the GT positions, flown point to point";
    const auto& u = w.params.uav;
    if (altitude_ > 0 && (altitude_ < u.z_min_m || altitude_ > u.z_max_m)) {
      s.status = Status::kInfeasible;
      s.message = "altitude " + std::to_string(altitude_) + " m is outside the flight band";
    } else {
      s.message = "routes are planned per realization (the start fixes the route)";
    }
    return s;
  }

  Episode episode(const env::World& w, const env::Realization& r) const override {
    const auto t0 = std::chrono::steady_clock::now();
    const double z = altitude_ > 0 ? altitude_ : r.start.z;
    std::vector<plan::Point3> pts;
    for (const auto& g : w.city.gts()) pts.push_back({g.x, g.y, z});
    const auto cost = plan::CostMatrix::from_points({r.start.x, r.start.y, r.start.z}, pts);
    aco::ColonyOptions o = o_;
    o.seed = util::hash_draw(static_cast<std::uint64_t>(seed_), static_cast<std::uint64_t>(r.index));
    const auto res = aco::solve_colony(cost, o, [] { return interrupted(); });
    plan::Route route;
    for (int k : res.order) route.push_back({{pts[k].x, pts[k].y, z}, {k}});
    Episode ep;
    ep.plan_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ep.info = {{"route_length_m", res.cost}, {"iterations", res.iterations}};
    ep.policy = plan::follow_route(std::move(route));
    return ep;
  }

 private:
  aco::ColonyOptions o_;
  long seed_ = 1;
  double altitude_ = 0;
  OptionSet set_;
};

}  // namespace

void register_solver_aco(Registry& r) {
  r.add("aco", "The paper's ACO baseline: an ant colony routes the UAV over every GT",
        [] { return std::make_unique<Aco>(); });
}

}  // namespace tdctm::harness
