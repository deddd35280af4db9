// path-rule: the network-free rule beside the hybrid ddpg+path. It builds the very observation
// ddpg+path's network reads (the same Learner, the same path order, approach points and spot
// tour) and, instead of asking a network, flies straight at the target that observation names:
// the first listed GT's approach point, then the GT (Learner::rule_target), with the shared
// step of the waypoint follower (plan::step_toward). Whatever ddpg+path gains over this row is
// what its network adds. It lives beside the learner because it reads the learner's
// observation code.
#include "ddpg/learner.hpp"
#include "tdctm/harness/solver.hpp"
#include "tdctm/plan/follower.hpp"

namespace tdctm::harness {

namespace {

class PathRule final : public Solver {
 public:
  PathRule() : set_("path-rule") {
    auto& l = o_;
    l.state = ddpg::StateKind::kNearest;
    l.path = true;
    l.approach = true;
    l.lookahead = true;
    l.path_exact = 14;
    l.path_cover = 10;
    set_.add("path_exact", &l.path_exact, 0, ddpg::LearnerOptions::kMaxPathExact,
             "the shortest open path (Held-Karp) while at most this many GTs are unserved, else "
             "nearest neighbour + 2-opt (0 = never); as ddpg+path");
    set_.add("path_cover", &l.path_cover, 0, ddpg::LearnerOptions::kMaxPathCover,
             "while at most this many GTs are unserved, the order and the spots of the shortest "
             "tour over spots that serve them (0 = off); as ddpg+path");
    set_.add("approach", &l.approach,
             "fly to the first listed GT's approach point (a spot in its wake range that sees it "
             "on the city map) before the GT itself; false = straight at the GT");
    set_.add("lookahead", &l.lookahead,
             "approach points on the way to the next listed GT (least way through them)");
  }
  Capabilities capabilities() const override {
    return {false, false, o_.reads_city_map(), false};
  }
  OptionSet& options() override { return set_; }
  std::string validate_options() const override {
    std::string err;
    return o_.is_valid(&err) ? "" : err;
  }
  Summary prepare(const env::World& w, const Budget& budget) override {
    learner_ = std::make_shared<ddpg::Learner>(w.params, o_);
    Summary s;
    s.message = "no network: flies toward the first target of ddpg+path's observation";
    s.wall_s = budget.elapsed_s();
    s.decided_by = std::string("rule, no network: straight toward ") +
                   (o_.approach ? "the approach point of the path's first GT, then the GT"
                                : "the path's first GT") +
                   " (the observation of ddpg+path with these options)";
    s.extra["uses_city_map"] = capabilities().uses_city_map;
    return s;
  }
  Episode episode(const env::World&, const env::Realization&) const override {
    if (!learner_) throw std::runtime_error("path-rule: prepare() has not run");
    Episode ep;
    // The mission's own learner (a copy: its planning tables are this mission's workspace).
    ep.policy = [l = std::make_shared<ddpg::Learner>(*learner_)](const env::Env& e) {
      return plan::step_toward(e, e.position(), l->rule_target(e));
    };
    return ep;
  }

 private:
  ddpg::LearnerOptions o_;
  OptionSet set_;
  std::shared_ptr<const ddpg::Learner> learner_;
};

}  // namespace

void register_path_rule(Registry& r) {
  r.add("path-rule",
        "No network: flies toward the first approach point of ddpg+path's observation, then the "
        "GT (the rule baseline of the hybrid)",
        [] { return std::make_unique<PathRule>(); });
}

}  // namespace tdctm::harness
