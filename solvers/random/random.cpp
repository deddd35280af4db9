// Random: uniformly random actions (v in [0, v_max], phi in [0, pi], theta in (0, 2 pi]). The
// floor every learned policy must clear; seeded per realization, so runs repeat exactly.
#include <memory>
#include <numbers>

#include "tdctm/harness/solver.hpp"
#include "tdctm/util/rng.hpp"

namespace tdctm::harness {

namespace {

class Random final : public Solver {
 public:
  Random() : set_("random") { set_.add("seed", &seed_, 0, std::numeric_limits<long>::max(), "seed"); }
  Capabilities capabilities() const override { return {false, true, false, false}; }
  OptionSet& options() override { return set_; }
  Summary prepare(const env::World&, const Budget&) override {
    Summary s;
    s.decided_by = "uniformly random actions";
    return s;
  }
  Episode episode(const env::World& w, const env::Realization& r) const override {
    auto rng = std::make_shared<util::Rng>(static_cast<std::uint64_t>(seed_),
                                           static_cast<std::uint64_t>(r.index));
    const double vmax = w.params.uav.max_speed_mps;
    Episode ep;
    ep.policy = [rng, vmax](const env::Env&) {
      return env::Action{rng->uniform() * vmax, rng->uniform() * std::numbers::pi,
                         rng->uniform() * 2 * std::numbers::pi};
    };
    return ep;
  }

 private:
  long seed_ = 1;
  OptionSet set_;
};

}  // namespace

void register_solver_random(Registry& r) {
  r.add("random", "Uniformly random actions (a floor for learned policies)",
        [] { return std::make_unique<Random>(); });
}

}  // namespace tdctm::harness
