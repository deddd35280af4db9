// One DDPG policy over a class of worlds: the ranges and their check, a training
// that draws a fresh world per episode (reproducibly, never a world a scenario names), and the
// general actor used for a scenario inside its ranges and refused outside them.
#include <gtest/gtest.h>

#include <filesystem>
#include <limits>
#include <memory>
#include <set>

#include "ddpg/trainer.hpp"
#include "tdctm/harness/compare.hpp"
#include "tdctm/plan/follower.hpp"
#include "tdctm/scenario/load.hpp"
#include "test_util.hpp"

using namespace tdctm;

namespace {
ddpg::GeneralOptions general(int k_min, int k_max, std::vector<std::string> cities) {
  ddpg::GeneralOptions g;
  g.on = true;
  g.k_min = k_min;
  g.k_max = k_max;
  g.cities = std::move(cities);
  return g;
}

// K = 3 in a 300 m area: each drawn world is generated in microseconds.
scenario::Params small() {
  return scenario::parse_scenario("[city]\narea_m = 300.0\n[gts]\ncount = 3\n", "small");
}

// A general training of the default profile's state and action definition (so that the solver's
// default options accept its actor), two to four GTs, the paper's and urban cities.
ddpg::TrainOptions general_training(int episodes) {
  ddpg::TrainOptions o;
  o.episodes = episodes;
  o.envs = 2;
  o.eval_every = 2;
  o.eval_realizations = 3;
  o.checkpoint_every = 1000;
  o.agent.warmup = 100;
  o.agent.batch_size = 16;
  o.learner.state = ddpg::StateKind::kNearest;
  o.learner.action = ddpg::ActionKind::kCartesian;
  const auto def = harness::registry().create({"ddpg", {}})->options().to_json();
  o.learner.nearest = def["nearest"].get<int>();
  o.learner.stall = def["stall"].get<int>();
  o.general = general(2, 4, {"paper", "urban"});
  return o;
}
// A training of o cut after 4 episodes (a checkpoint every 4) and resumed from its checkpoint
// to the end.
std::unique_ptr<ddpg::Trainer> resumed_half_way(const env::World& w, ddpg::TrainOptions o,
                                                std::uint64_t seed) {
  const auto dir = test::temp_dir();
  o.checkpoint_every = 4;
  ddpg::Trainer first(w, o, seed);
  first.run(harness::Budget(harness::Budget::kNoTimeLimit, 4), dir, false);
  auto second = std::make_unique<ddpg::Trainer>(w, o, seed);
  second->load_checkpoint(dir + "/checkpoint.bin");
  second->run(harness::Budget(), "", false);
  return second;
}
}  // namespace

TEST(GeneralRanges, InsideAndOutsideEachNamedByKeyAndValue) {
  const auto base = scenario::load_scenario("");
  const auto r = ddpg::general_ranges(general(10, 40, {"paper", "urban"}), base);
  EXPECT_EQ(r["class"], scenario::world_class_hash(base));
  ASSERT_EQ(r["cities"].size(), 2u);
  EXPECT_EQ(ddpg::general_mismatch(r, base), "");
  // Another GT layout, city seed, K inside the range, or the urban generator: inside.
  auto p = base;
  p.gts.seed = 77;
  p.city.seed = 5;
  p.gts.count = 10;
  EXPECT_EQ(ddpg::general_mismatch(r, p), "");
  p.gts.count = 40;
  scenario::apply_preset(p, "urban");
  EXPECT_EQ(ddpg::general_mismatch(r, p), "");
  // The evaluation settings are not part of a world.
  p.mission.seed = 99;
  p.mission.realizations = 3;
  EXPECT_EQ(ddpg::general_mismatch(r, p), "");
  // Outside, each by name.
  auto k = base;
  k.gts.count = 41;
  EXPECT_NE(ddpg::general_mismatch(r, k).find("gts.count = 41, trained on [10, 40]"),
            std::string::npos);
  k.gts.count = 9;
  EXPECT_NE(ddpg::general_mismatch(r, k).find("gts.count = 9"), std::string::npos);
  auto hr = base;
  scenario::apply_preset(hr, "high-rise");
  EXPECT_NE(ddpg::general_mismatch(r, hr).find("trained on the cities of paper, urban"),
            std::string::npos)
      << ddpg::general_mismatch(r, hr);
  auto tall = base;  // the paper's preset name with one generator value changed
  tall.city.height_max_m = 60;
  EXPECT_NE(ddpg::general_mismatch(r, tall).find("city generator"), std::string::npos);
  auto ch = base;
  ch.channel.antennas = 8;
  EXPECT_NE(ddpg::general_mismatch(r, ch).find("another class of worlds"), std::string::npos);
  auto mdp = base;
  mdp.mission.max_steps = 300;
  EXPECT_NE(ddpg::general_mismatch(r, mdp).find("another class of worlds"), std::string::npos);
  auto file = base;
  file.city.file = "my_city.csv";
  EXPECT_NE(ddpg::general_mismatch(r, file).find("city.file = my_city.csv"), std::string::npos);
  // A malformed header is a message, not a crash.
  EXPECT_NE(ddpg::general_mismatch(nlohmann::json::object(), base).find("malformed"),
            std::string::npos);
  EXPECT_NE(ddpg::general_distance(nlohmann::json::object(), base).find("malformed"),
            std::string::npos);
  // The distance names every way a world of the class lies outside; the class check only
  // what makes another class.
  auto far = hr;
  far.gts.count = 45;
  EXPECT_EQ(ddpg::general_class_mismatch(r, far), "");
  const auto d = ddpg::general_distance(r, far);
  EXPECT_EQ(d.rfind("gts.count = 45, trained on [10, 40]; city generator of preset \"high-rise\"", 0), 0u) << d;
  EXPECT_EQ(ddpg::general_distance(r, base), "");
  EXPECT_NE(ddpg::general_class_mismatch(r, ch).find("another class of worlds"), std::string::npos);
  // A city from a file, in the generator's terms: two 100 m x 100 m buildings in 1 km2.
  file.city.buildings = {{100, 100, 200, 200, 40, ""}, {300, 300, 400, 400, 60, ""}};
  EXPECT_NE(ddpg::general_distance(r, file).find("city.file = my_city.csv (built share 0.02, 2 "
                                                 "buildings per km2, heights in [40, 60] m): "
                                                 "trained on the generated cities of paper, urban"),
            std::string::npos)
      << ddpg::general_distance(r, file);
}

TEST(GeneralTraining, DrawsAFreshWorldPerEpisodeReproduciblyAndNamesItsRanges) {
  const env::World w(small());
  auto run = [&](std::uint64_t seed) {
    ddpg::Trainer t(w, general_training(12), seed);
    t.run(harness::Budget(), "", false);
    return std::make_pair(t.log(), t.identity());
  };
  const auto [log, id] = run(1);
  ASSERT_EQ(log.size(), 12u);
  std::set<int> ks;
  for (const auto& e : log) {
    EXPECT_GE(e.gts, 2);
    EXPECT_LE(e.gts, 4);
    ks.insert(e.gts);
  }
  EXPECT_GE(ks.size(), 2u) << "K is drawn per episode";
  // The same seed draws the same worlds and trains the same; another seed, other worlds.
  const auto [again, id2] = run(1);
  const auto [other, id3] = run(2);
  bool differs = false;
  for (size_t i = 0; i < log.size(); ++i) {
    EXPECT_EQ(log[i].gts, again[i].gts);
    EXPECT_EQ(log[i].reward, again[i].reward);
    differs = differs || log[i].gts != other[i].gts || log[i].reward != other[i].reward;
  }
  EXPECT_TRUE(differs);
  // The identity names the ranges instead of one world.
  EXPECT_EQ(id, id2);
  ASSERT_TRUE(id.contains("general"));
  EXPECT_EQ(id["world_hash"], "general-" + scenario::world_class_hash(w.params));
  EXPECT_EQ(id["general"]["k_min"], 2);
  EXPECT_EQ(id["general"]["k_max"], 4);
  // The scenario must itself lie inside the ranges; a K-sized state cannot be general.
  auto o = general_training(1);
  o.general.k_min = 5;
  o.general.k_max = 6;
  EXPECT_THROW(ddpg::Trainer(w, o, 1), std::invalid_argument);
  o = general_training(1);
  o.learner.state = ddpg::StateKind::kPaper;
  o.learner.action = ddpg::ActionKind::kPolar;
  o.learner.stall = 0;
  EXPECT_THROW(ddpg::Trainer(w, o, 1), std::invalid_argument);
  o = general_training(1);
  o.general.cities = {"nowhere"};
  EXPECT_THROW(ddpg::Trainer(w, o, 1), std::exception);
}

TEST(GeneralTraining, ResumeEqualsAnUninterruptedRun) {
  const env::World w(small());
  ddpg::Trainer whole(w, general_training(8), 3);
  whole.run(harness::Budget(), "", false);
  const auto second = resumed_half_way(w, general_training(8), 3);
  ASSERT_EQ(second->log().size(), whole.log().size());
  for (size_t i = 0; i < whole.log().size(); ++i) {
    EXPECT_EQ(second->log()[i].gts, whole.log()[i].gts) << i;
    EXPECT_EQ(second->log()[i].reward, whole.log()[i].reward) << i;
  }
  EXPECT_EQ(second->agent().actor().params(), whole.agent().actor().params());
}

// gt_noise_m: the actor observes and acts in a believed world whose GTs are moved per episode,
// while the truth is flown and scored. The first episode already flies elsewhere than without
// noise (same seed, same exploration draws: only the observation differs), the training is
// reproducible and resumes bit for bit, and its identity names the noise (absent at 0).
TEST(GeneralTraining, GtNoiseTrainsOnWrongPositionsReproducibly) {
  const env::World w(small());
  auto o = general_training(8);
  auto plain = o;
  o.gt_noise_m = 50;
  ddpg::Trainer a(w, o, 5), b(w, o, 5), c(w, plain, 5);
  a.run(harness::Budget(), "", false);
  b.run(harness::Budget(), "", false);
  c.run(harness::Budget(), "", false);
  ASSERT_EQ(a.log().size(), 8u);
  EXPECT_NE(a.log()[0].distance_m, c.log()[0].distance_m);
  for (size_t i = 0; i < a.log().size(); ++i) {
    EXPECT_EQ(a.log()[i].reward, b.log()[i].reward) << i;
    EXPECT_EQ(a.log()[i].gts, c.log()[i].gts) << "the same worlds are drawn " << i;
  }
  EXPECT_EQ(a.agent().actor().params(), b.agent().actor().params());
  EXPECT_EQ(a.identity().value("gt_noise_m", 0.0), 50.0);
  EXPECT_FALSE(c.identity().contains("gt_noise_m"));
  // Resumed from a checkpoint half-way: the same training.
  EXPECT_EQ(resumed_half_way(w, o, 5)->agent().actor().params(), a.agent().actor().params());
  // Per-world training too (one world, its GTs moved per episode).
  ddpg::TrainOptions one = plain;
  one.general = {};
  auto noisy = one;
  noisy.gt_noise_m = 50;
  ddpg::Trainer d(w, one, 5), e(w, noisy, 5);
  d.run(harness::Budget(harness::Budget::kNoTimeLimit, 1), "", false);
  e.run(harness::Budget(harness::Budget::kNoTimeLimit, 1), "", false);
  EXPECT_NE(d.log()[0].distance_m, e.log()[0].distance_m);
  auto bad = o;
  bad.gt_noise_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(ddpg::Trainer(w, bad, 1), std::invalid_argument);
}

// Plain ddpg never flies a general actor trained on wrong GT positions unasked: it says why
// that file does not fit and trains (one episode here); given by name, the file flies.
TEST(GeneralActor, AnActorTrainedUnderGtNoiseIsFlownOnlyWhenAskedFor) {
  const auto dir = test::temp_dir();
  const env::World w(small());
  auto o = general_training(2);
  o.gt_noise_m = 25;
  ddpg::Trainer t(w, o, 1);
  t.run(harness::Budget(), dir, false);
  const auto models = dir + "/models";
  std::filesystem::create_directories(models);
  const auto file = models + "/general-" + scenario::world_class_hash(w.params) + "-00000000.actor";
  t.save_policy_actor(file);
  auto p = small();
  p.gts.seed = 777;
  const env::World unseen(p);
  auto lookup = harness::registry().create(
      {"ddpg", {{"models_dir", models}, {"cache_dir", ""}, {"progress", "false"}}});
  const auto why = lookup->prepare(unseen, harness::Budget(harness::Budget::kNoTimeLimit, 1));
  EXPECT_EQ(why.message.find("using shipped actor"), std::string::npos) << why.message;
  EXPECT_NE(why.extra.value("trained_because", std::string()).find("trained with gt_noise_m = 25.0, asked for 0.0"),
            std::string::npos)
      << why.extra.dump();
  auto named = harness::registry().create(
      {"ddpg", {{"checkpoint", file}, {"cache_dir", ""}, {"progress", "false"}}});
  const auto flown = named->prepare(unseen, harness::Budget());
  EXPECT_NE(flown.message.find("using the given actor"), std::string::npos) << flown.message;
  EXPECT_EQ(flown.iterations, 0);
  // The options recorded as flown name the noise the file was trained under.
  EXPECT_EQ(flown.extra["flown_options"].value("gt_noise_m", 0.0), 25.0) << flown.extra.dump();
}

TEST(GeneralActor, UsedForAnyScenarioInsideItsRangesAndRefusedOutside) {
  const auto dir = test::temp_dir();
  const env::World w(small());
  ddpg::Trainer t(w, general_training(4), 1);
  t.run(harness::Budget(), dir, false);
  const auto models = dir + "/models";
  std::filesystem::create_directories(models);
  const auto file = models + "/general-" + scenario::world_class_hash(w.params) + "-0123abcd.actor";
  t.save_policy_actor(file);
  auto solver = [&](std::vector<std::pair<std::string, std::string>> extra) {
    harness::SolverSpec spec{"ddpg", {{"models_dir", models}, {"cache_dir", ""}, {"progress", "false"}}};
    for (auto& kv : extra) spec.options.push_back(kv);
    return harness::registry().create(spec);
  };
  // A world nobody trained for (another GT seed and K, the urban city): the shipped general
  // actor, with no training, and its policy flies.
  auto p = small();
  p.gts.seed = 12345;
  p.gts.count = 4;
  scenario::apply_preset(p, "urban");
  const env::World unseen(p);
  auto s = solver({});
  const auto sum = s->prepare(unseen, harness::Budget());
  EXPECT_NE(sum.message.find("using shipped actor"), std::string::npos) << sum.message;
  EXPECT_NE(sum.message.find("a general actor: trained on K in [2, 4]"), std::string::npos)
      << sum.message;
  EXPECT_EQ(sum.iterations, 0);
  env::Env e(unseen.params, unseen.city, unseen.model);
  const auto real = env::make_realization(unseen.params, unseen.city, 0);
  const auto run = env::rollout(e, real, s->episode(unseen, real).policy);
  EXPECT_GT(run.trajectory.size(), 1u);
  // Outside its ranges (K = 5) but of its class of worlds: flown as it is, with no training,
  // the distance to its ranges stated in the message and kept with the run.
  auto q = small();
  q.gts.count = 5;
  const env::World outside(q);
  const auto near = solver({})->prepare(outside, harness::Budget());
  EXPECT_EQ(near.iterations, 0);
  EXPECT_NE(near.message.find("this scenario lies outside those ranges (gts.count = 5, trained on [2, 4])"),
            std::string::npos)
      << near.message;
  EXPECT_EQ(near.extra.value("outside_ranges", std::string()), "gts.count = 5, trained on [2, 4]");
  EXPECT_EQ(solver({{"checkpoint", file}})->preflight(outside), "");
  // Another class of worlds (another speed limit): not used; the solver trains instead (one
  // episode here).
  auto c = small();
  c.uav.max_speed_mps = 25;
  const env::World other(c);
  auto s2 = solver({{"episodes", "1"}});
  const auto trained = s2->prepare(other, harness::Budget());
  EXPECT_EQ(trained.message.find("shipped"), std::string::npos);
  // Why it trained, named before the training and kept with the run: the general actor's class.
  const auto because = trained.extra.value("trained_because", std::string());
  EXPECT_NE(because.find("general-" + scenario::world_class_hash(w.params) + "-0123abcd.actor: another class of worlds"),
            std::string::npos)
      << because;
  // Asked for by name in another class: refused with the reason, before any run.
  auto s3 = solver({{"checkpoint", file}});
  const auto why = s3->preflight(other);
  EXPECT_NE(why.find("outside the ranges it was trained on: another class of worlds"), std::string::npos) << why;
  EXPECT_THROW(s3->prepare(other, harness::Budget()), std::runtime_error);
  EXPECT_EQ(solver({{"checkpoint", file}})->preflight(unseen), "");
}

// A shipped general actor trained with rotate = true, path = true (path_exact = 4, path_cover = 3) and
// stay_inside = true is found for an unseen world by ddpg+path (not by ddpg, whose network
// decides alone: it refuses the file by name, naming ddpg+path) and flown with its own state and
// action map: every action of the solver's policy is that map of the actor's output for that
// state (two floats longer than the plain one), and it differs from the plain map. The options
// it records are the definition flown: the header's.
TEST(GeneralActor, ShippedActorIsFlownWithTheDefinitionItWasTrainedWith) {
  const auto dir = test::temp_dir();
  const env::World w(small());
  auto o = general_training(4);
  o.learner.stay_inside = true;
  o.learner.rotate = true;
  o.learner.path = true;
  o.learner.path_exact = 4;
  o.learner.path_cover = 3;
  ddpg::Trainer t(w, o, 1);
  t.run(harness::Budget(), dir, false);
  const auto models = dir + "/models";
  std::filesystem::create_directories(models);
  t.save_policy_actor(models + "/general-" + scenario::world_class_hash(w.params) + "-0123abcd.actor");
  auto p = small();
  p.gts.seed = 777;
  const env::World unseen(p);
  // ddpg does not take it: with no training option it would train (here: one episode), and
  // asked for by name it refuses it before any run.
  const auto file = models + "/general-" + scenario::world_class_hash(w.params) + "-0123abcd.actor";
  {
    auto plain = harness::registry().create(
        {"ddpg", {{"models_dir", models}, {"cache_dir", ""}, {"progress", "false"}, {"episodes", "1"}}});
    EXPECT_EQ(plain->prepare(unseen, harness::Budget()).message.find("shipped"), std::string::npos);
    auto named = harness::registry().create(
        {"ddpg", {{"checkpoint", file}, {"cache_dir", ""}, {"progress", "false"}}});
    const auto why = named->preflight(unseen);
    EXPECT_NE(why.find("path=true"), std::string::npos) << why;
    EXPECT_NE(why.find("fly it with solver ddpg+path"), std::string::npos) << why;
    EXPECT_THROW(harness::registry().create({"ddpg", {{"path", "true"}}}), harness::OptionError);
  }
  auto s = harness::registry().create(
      {"ddpg+path",
       {{"models_dir", models}, {"cache_dir", ""}, {"progress", "false"}, {"path_exact", "4"},
        {"path_cover", "3"}}});
  const auto sum = s->prepare(unseen, harness::Budget());
  EXPECT_EQ(sum.iterations, 0);
  EXPECT_NE(sum.message.find("flown with its own approach=false, lookahead=false"),
            std::string::npos)
      << sum.message;
  // The recorded options are the definition flown: the header's (approach and lookahead, on in
  // ddpg+path's profile, are off in this file), and the flight options given.
  const auto flown = sum.extra.at("flown_options");
  EXPECT_EQ(flown.at("rotate"), true);
  EXPECT_EQ(flown.at("path"), true);
  EXPECT_EQ(flown.at("stay_inside"), true);
  EXPECT_EQ(flown.at("approach"), false);
  EXPECT_EQ(flown.at("lookahead"), false);
  EXPECT_EQ(flown.at("path_exact"), 4);
  EXPECT_EQ(flown.at("path_cover"), 3);
  EXPECT_EQ(sum.extra.at("uses_city_map"), true);  // the spot tour sees GTs on the map
  EXPECT_NE(sum.decided_by.find("planner output"), std::string::npos) << sum.decided_by;
  EXPECT_EQ(s->options().to_json(), flown);
  const ddpg::Learner inside(unseen.params, o.learner);
  auto plain_options = o.learner;
  plain_options.stay_inside = false;
  plain_options.rotate = false;
  plain_options.path = false;
  plain_options.path_exact = 0;
  plain_options.path_cover = 0;
  const ddpg::Learner plain(unseen.params, plain_options);
  const auto actor = t.policy_actor();
  ASSERT_EQ(actor.in_dim(), inside.state_dim(unseen.params.gts.count));
  ASSERT_EQ(actor.in_dim(), plain.state_dim(unseen.params.gts.count) + 2);
  ddpg::MlpWorkspace ws(actor, 1);
  ddpg::Matrix x(actor.in_dim(), 1);
  env::Env e(unseen.params, unseen.city, unseen.model);
  auto real = env::make_realization(unseen.params, unseen.city, 0);
  const auto policy = s->episode(unseen, real).policy;
  int differs = 0;
  // From each of the flight box's 8 corners, and from its middle.
  const double d = unseen.params.city.area_m;
  std::vector<Vec3> starts{{d / 2, d / 2, 100}};
  for (const double z : {unseen.params.uav.z_min_m, unseen.params.uav.z_max_m})
    for (const double x : {0.0, d})
      for (const double y : {0.0, d}) starts.push_back({x, y, z});
  for (const Vec3& start : starts) {
    real.start = start;
    e.reset(real);
    inside.observe(e, x.data());
    const auto& u = ddpg::forward(actor, ws, x);
    const auto got = policy(e), want = inside.action(e, u.data()), other = plain.action(e, u.data());
    EXPECT_DOUBLE_EQ(got.v, want.v);
    EXPECT_DOUBLE_EQ(got.phi, want.phi);
    EXPECT_DOUBLE_EQ(got.theta, want.theta);
    if (got.v != other.v || got.phi != other.phi || got.theta != other.theta) ++differs;
  }
  // The plain map neither turns the move nor cuts it back.
  EXPECT_GT(differs, 0);
}

// An actor given by name (checkpoint=FILE) brings its own state and action definition and
// network width: no option needs repeating, and an explicit one that differs is refused.
TEST(GeneralActor, AGivenActorBringsItsOwnDefinition) {
  const auto dir = test::temp_dir();
  const env::World w(small());
  auto o = general_training(2);
  o.learner.stay_inside = true;
  o.learner.rotate = true;
  o.learner.nearest = 3;
  o.agent.hidden = {16, 16};
  ddpg::Trainer t(w, o, 1);
  t.run(harness::Budget(), dir, false);
  const auto file = dir + "/given.actor";
  t.save_policy_actor(file);
  auto p = small();
  p.gts.seed = 4242;
  const env::World unseen(p);
  auto s = harness::registry().create({"ddpg", {{"checkpoint", file}, {"cache_dir", ""}, {"progress", "false"}}});
  EXPECT_EQ(s->preflight(unseen), "");
  const auto sum = s->prepare(unseen, harness::Budget());
  EXPECT_EQ(sum.iterations, 0);
  const auto flown = sum.extra.at("flown_options");
  EXPECT_EQ(flown.at("rotate"), true);
  EXPECT_EQ(flown.at("stay_inside"), true);
  EXPECT_EQ(flown.at("nearest"), 3);
  EXPECT_EQ(flown.at("hidden"), 16);
  // The network's decisions are the file's: the same as the trainer's own actor.
  auto real = env::make_realization(unseen.params, unseen.city, 0);
  const auto policy = s->episode(unseen, real).policy;
  const ddpg::Learner l(unseen.params, o.learner);
  const auto actor = t.policy_actor();
  ddpg::MlpWorkspace ws(actor, 1);
  ddpg::Matrix x(actor.in_dim(), 1);
  env::Env e(unseen.params, unseen.city, unseen.model);
  e.reset(real);
  l.observe(e, x.data());
  const auto& u = ddpg::forward(actor, ws, x);
  const auto got = policy(e), want = l.action(e, u.data());
  EXPECT_DOUBLE_EQ(got.v, want.v);
  EXPECT_DOUBLE_EQ(got.theta, want.theta);
  // An explicit option against the file is named, with both values.
  auto against = harness::registry().create(
      {"ddpg", {{"checkpoint", file}, {"rotate", "false"}, {"cache_dir", ""}, {"progress", "false"}}});
  const auto why = against->preflight(unseen);
  EXPECT_NE(why.find("rotate is true in the file, false here"), std::string::npos) << why;
}

// profile=general is the recipe of the shipped general actor: its options, and the key under
// which the shipped planner-free actor is stored (so plain ddpg:profile=general flies it on an
// unseen world of its class with no training).
TEST(GeneralActor, ProfileGeneralIsTheShippedRecipe) {
  const auto s = harness::registry().create({"ddpg", {{"profile", "general"}, {"cache_dir", ""}, {"progress", "false"}}});
  const auto j = s->options().to_json();
  EXPECT_EQ(j["general"], true);
  EXPECT_EQ(j["rotate"], true);
  EXPECT_EQ(j["stay_inside"], true);
  EXPECT_EQ(j["keep_best"], true);
  EXPECT_EQ(j["episodes"], 10000);
  EXPECT_EQ(j["state"], "nearest");
  EXPECT_EQ(j["k_min"], 10);
  EXPECT_EQ(j["k_max"], 40);
  // An explicit option still wins over the profile.
  const auto e = harness::registry().create({"ddpg", {{"profile", "general"}, {"rotate", "false"}}});
  EXPECT_EQ(e->options().to_json()["rotate"], false);
  // The hybrid's recipe: trained with 2-opt paths and no spot tour.
  const auto h = harness::registry().create({"ddpg+path", {{"profile", "general"}}})->options().to_json();
  EXPECT_EQ(h["general"], true);
  EXPECT_EQ(h["path_exact"], 0);
  EXPECT_EQ(h["path_cover"], 0);
  EXPECT_EQ(h["episodes"], 30000);
  // On an unseen world of the class (urban, another seed, K = 17): the shipped actor, found by
  // its key, no training.
  auto p = scenario::load_scenario("");
  scenario::apply_preset(p, "urban");
  p.city.seed = 4711;
  p.gts.seed = 4711;
  p.gts.count = 17;
  const env::World unseen(p);
  auto f = harness::registry().create({"ddpg",
                                       {{"profile", "general"},
                                        {"models_dir", std::string(TDCTM_SOURCE_DIR) + "/results/models"},
                                        {"cache_dir", ""},
                                        {"progress", "false"}}});
  const auto sum = f->prepare(unseen, harness::Budget());
  EXPECT_EQ(sum.iterations, 0) << sum.message;
  EXPECT_NE(sum.message.find("general-f6f4e49a7292ff9e-4a84727e.actor"), std::string::npos) << sum.message;
}
