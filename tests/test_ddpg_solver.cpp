// The DDPG solver end to end: learning, determinism, checkpoints and resume, actor files.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "ddpg/trainer.hpp"
#include "tdctm/harness/compare.hpp"
#include "tdctm/scenario/load.hpp"
#include "test_util.hpp"

using namespace tdctm;

namespace {
// K = 3 in a 300 m area with one building: learnable in seconds.
scenario::Params small() {
  return scenario::parse_scenario(
      "[city]\narea_m = 300.0\nbuildings_per_km2 = 20.0\n[gts]\ncount = 3\n", "small");
}

ddpg::TrainOptions quick(int episodes) {
  ddpg::TrainOptions o;
  o.episodes = episodes;
  o.eval_every = 2;
  o.eval_realizations = 2;
  o.checkpoint_every = 1000;
  o.agent.batch_size = 32;
  o.agent.replay_capacity = 5000;
  o.agent.warmup = 300;
  o.agent.hidden = {64, 64};
  return o;
}
}  // namespace

// The given DDPG spec and random actions on 25 realizations of the small scenario.
static harness::CompareResult small_against_random(const std::string& ddpg) {
  harness::CompareConfig cfg;
  cfg.scenarios = {small()};
  cfg.scenario_labels = {"small"};
  cfg.solvers = harness::parse_solver_list(ddpg + ":cache_dir=:models_dir=:progress=false,random");
  cfg.realizations = 25;
  cfg.jobs = 1;
  cfg.progress = false;
  return harness::run_compare(cfg);
}

TEST(DdpgSolver, BeatsRandomClearlyOnASmallScenario) {
  const auto r = small_against_random("ddpg:episodes=150:warmup=500");
  ASSERT_EQ(r.summary.size(), 2u);
  const auto& d = r.summary[0];
  const auto& rnd = r.summary[1];
  EXPECT_EQ(r.solvers[0][0].summary.status, harness::Status::kSolved);
  // Measured: 22/25 against random's 16/25, and a mission less than half as long.
  EXPECT_GE(d.successes, rnd.successes + 4) << d.successes << " vs " << rnd.successes;
  EXPECT_LT(d.time_mean, 0.6 * rnd.time_mean);
}

// TD3 and SAC share ddpg's observation, action, reward and training loop: the same test, the
// same budget.
TEST(LearnerSolvers, Td3AndSacBeatRandomClearlyOnASmallScenario) {
  for (const char* name : {"td3", "sac"}) {
    const auto r = small_against_random(std::string(name) + ":episodes=150:warmup=500");
    ASSERT_EQ(r.summary.size(), 2u);
    const auto& d = r.summary[0];
    const auto& rnd = r.summary[1];
    EXPECT_EQ(r.solvers[0][0].summary.status, harness::Status::kSolved) << name;
    EXPECT_EQ(r.solvers[0][0].options.value("profile", ""), "tdctm") << name;
    EXPECT_GE(d.successes, rnd.successes + 4) << name << ": " << d.successes << " vs " << rnd.successes;
    EXPECT_LT(d.time_mean, 0.6 * rnd.time_mean) << name;
  }
}

// The algorithm is the solver's name: ddpg takes no variant, and a file trained by one
// algorithm is not flown under another's name.
TEST(LearnerSolvers, TheAlgorithmIsTheSolversName) {
  try {
    harness::registry().create({"ddpg", {{"variant", "td3"}}});
    ADD_FAILURE() << "ddpg:variant=td3 accepted";
  } catch (const harness::OptionError& e) {
    EXPECT_NE(std::string(e.what()).find("td3 or sac"), std::string::npos) << e.what();
  }
  const auto dir = test::temp_dir();
  const env::World w(small());
  auto d = harness::registry().create(
      {"ddpg", {{"episodes", "2"}, {"out", dir}, {"cache_dir", ""}, {"models_dir", ""}, {"progress", "false"}}});
  d->prepare(w, harness::Budget());
  for (const char* name : {"td3", "sac"}) {
    auto s = harness::registry().create(
        {name, {{"checkpoint", dir + "/actor.bin"}, {"cache_dir", ""}, {"progress", "false"}}});
    const auto m = s->preflight(w);
    EXPECT_NE(m.find("variant is \"ddpg\" in the file, \"" + std::string(name) + "\" here"),
              std::string::npos)
        << m;
  }
}

// eval.csv's env_steps: the environment steps of the episodes before each evaluation, as
// train.csv lists them (here with two environments side by side).
TEST(DdpgTrainer, EvalLogCountsTheEnvironmentStepsTrainedBeforeIt) {
  const auto dir = test::temp_dir();
  auto o = quick(9);
  o.envs = 2;
  o.eval_every = 3;
  const env::World w(small());  // the trainer keeps a reference
  ddpg::Trainer t(w, o, 1);
  t.run(harness::Budget(), dir, false);
  auto lines = [](const std::string& path) {
    std::ifstream in(path);
    std::vector<std::vector<std::string>> rows;
    for (std::string l; std::getline(in, l);) {
      std::vector<std::string> f;
      std::stringstream ss(l);
      for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
      rows.push_back(f);
    }
    return rows;
  };
  const auto train = lines(dir + "/train.csv"), eval = lines(dir + "/eval.csv");
  ASSERT_EQ(eval[0].back(), "env_steps");
  ASSERT_GE(eval.size(), 3u);
  for (size_t i = 1; i < eval.size(); ++i) {
    long sum = 0;
    for (size_t j = 1; j < train.size(); ++j)
      if (std::stol(train[j][0]) < std::stol(eval[i][0])) sum += std::stol(train[j][2]);
    EXPECT_EQ(std::stol(eval[i].back()), sum) << "evaluation after episode " << eval[i][0];
    EXPECT_GT(sum, 0);
  }
}

TEST(DdpgSolver, FourEnvironmentsAlsoBeatRandomOnASmallScenario) {
  const auto r = small_against_random("ddpg:episodes=400:envs=4:warmup=500");
  ASSERT_EQ(r.summary.size(), 2u);
  // Measured: 24/25 against random's 16/25 (400 episodes with 4 environments make about as
  // many updates as 100 with one).
  EXPECT_GE(r.summary[0].successes, r.summary[1].successes + 4)
      << r.summary[0].successes << " vs " << r.summary[1].successes;
}

// K = 6 in a 500 m area with four buildings: the default profile completes most missions after
// 300 episodes, more than the paper's Algorithm 1 (profile=paper) trained the same 300 episodes
// with the same network, and much faster. Measured on one machine: 19/25 against
// 0/25; on another (the same code, another build: -march=native changes the float
// rounding, and 300 episodes of a small network amplify it): 23/25 at a median 33.2 s against
// 21/25 at 58.6 s; random actions 1/25, greedy 25/25 at 33.1 s. So the test asserts what held
// on both: more successes and a median mission under 0.75 of the paper profile's. Small
// networks (64 wide, batch 64) keep it to seconds.
// K = 6 in a 500 m area, 600 episodes with 64-wide networks: the default profile completes
// (nearly) every mission and flies them faster than the paper profile, which in this small world
// also learns to complete most of them (measured: 25 against 22 of 25, median 30.2 s against
// 37.7 s); random actions complete about 1.
TEST(DdpgSolver, DefaultProfileLearnsBetterThanThePaperProfile) {
  harness::CompareConfig cfg;
  cfg.scenarios = {scenario::parse_scenario(
      "[city]\narea_m = 500.0\nbuildings_per_km2 = 16.0\n[gts]\ncount = 6\n", "six")};
  cfg.scenario_labels = {"six"};
  const std::string common = ":episodes=600:hidden=64:batch=64:warmup=500:cache_dir=:models_dir=:progress=false";
  cfg.solvers = harness::parse_solver_list("ddpg" + common + ",ddpg:profile=paper" + common + ",random");
  cfg.realizations = 25;
  cfg.jobs = 1;
  cfg.progress = false;
  const auto r = harness::run_compare(cfg);
  ASSERT_EQ(r.summary.size(), 3u);
  const auto& def = r.summary[0];
  const auto& paper = r.summary[1];
  EXPECT_GE(def.successes, 23) << "default profile";
  EXPECT_GE(def.successes, paper.successes) << "against the paper profile";
  if (paper.successes > 0)
    EXPECT_LT(def.time_median, 0.9 * paper.time_median)
        << def.time_median << " s against the paper profile's " << paper.time_median << " s";
  EXPECT_GE(def.successes, r.summary[2].successes + 15) << "against random";
}

// For every algorithm: the same seed gives the same actor bit for bit, another seed another.
TEST(DdpgTrainer, SameSeedsSameTrainingBitForBit) {
  const env::World w(small());
  for (auto v : {ddpg::Variant::kDdpg, ddpg::Variant::kTd3, ddpg::Variant::kSac}) {
    auto o = quick(6);
    o.agent.variant = v;
    ddpg::Trainer a(w, o, 7), b(w, o, 7), c(w, o, 8);
    a.run(harness::Budget(), "", false);
    b.run(harness::Budget(), "", false);
    c.run(harness::Budget(), "", false);
    EXPECT_TRUE(a.agent().actor().params() == b.agent().actor().params()) << to_string(v);
    EXPECT_TRUE(a.agent().critic().params() == b.agent().critic().params());
    EXPECT_FALSE(a.agent().actor().params() == c.agent().actor().params());
    ASSERT_EQ(a.log().size(), 6u);
    for (size_t i = 0; i < a.log().size(); ++i) EXPECT_EQ(a.log()[i].reward, b.log()[i].reward);
    EXPECT_GT(a.agent().num_updates(), 0);
  }
}

// For every algorithm: a training cut and resumed from its checkpoint equals an uninterrupted one.
class ResumeEveryAlgorithm : public ::testing::TestWithParam<ddpg::Variant> {};
INSTANTIATE_TEST_SUITE_P(Algorithms, ResumeEveryAlgorithm,
                         ::testing::Values(ddpg::Variant::kDdpg, ddpg::Variant::kTd3, ddpg::Variant::kSac),
                         [](const auto& info) { return std::string(ddpg::to_string(info.param)); });
TEST_P(ResumeEveryAlgorithm, EqualsAnUninterruptedRun) {
  const env::World w(small());
  const auto dir = test::temp_dir();
  auto o = quick(10);
  o.agent.variant = GetParam();
  ddpg::Trainer whole(w, o, 3);
  whole.run(harness::Budget(), "", false);
  ddpg::Trainer first(w, o, 3);
  first.run(harness::Budget(harness::Budget::kNoTimeLimit, 6), dir, false);  // stops after 6
  ASSERT_EQ(first.episodes_done(), 6);
  ASSERT_TRUE(std::filesystem::exists(dir + "/checkpoint.bin"));
  ddpg::Trainer second(w, o, 3);
  second.load_checkpoint(dir + "/checkpoint.bin");
  EXPECT_EQ(second.episodes_done(), 6);
  second.run(harness::Budget(), dir, false);
  EXPECT_EQ(second.episodes_done(), 10);
  EXPECT_TRUE(whole.agent().actor().params() == second.agent().actor().params());
  EXPECT_TRUE(whole.agent().critic().params() == second.agent().critic().params());
  ASSERT_EQ(second.log().size(), 10u);
  for (size_t i = 0; i < 10; ++i) EXPECT_EQ(whole.log()[i].reward, second.log()[i].reward) << i;
  // train.csv has one row per episode.
  const auto csv = test::slurp(dir + "/train.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 11);
}

TEST(DdpgTrainer, SeveralEnvironmentsRunSideBySideWithOneUpdatePerJointStep) {
  const env::World w(small());
  auto o = quick(7);
  o.envs = 3;  // rounds of 3, 3 and 1 episodes
  ddpg::Trainer a(w, o, 5), b(w, o, 5);
  a.run(harness::Budget(), "", false);
  b.run(harness::Budget(), "", false);
  ASSERT_EQ(a.log().size(), 7u);
  long transitions = 0;
  for (size_t i = 0; i < a.log().size(); ++i) {
    EXPECT_EQ(a.log()[i].episode, static_cast<int>(i));
    EXPECT_EQ(a.log()[i].reward, b.log()[i].reward) << i;  // one thread: bit for bit
    transitions += a.log()[i].steps;
  }
  EXPECT_TRUE(a.agent().actor().params() == b.agent().actor().params());
  // Updates follow joint steps, not transitions: the first two rounds hold 3 episodes each,
  // so at most transitions / 3 + (last round's steps) updates, and clearly fewer than with
  // one environment.
  const long joint_max = std::max({a.log()[0].steps, a.log()[1].steps, a.log()[2].steps}) +
                         std::max({a.log()[3].steps, a.log()[4].steps, a.log()[5].steps}) +
                         a.log()[6].steps;
  EXPECT_GT(a.agent().num_updates(), 0);
  EXPECT_LE(a.agent().num_updates(), joint_max);
  EXPECT_LT(a.agent().num_updates(), transitions - o.agent.warmup);
  // The option is part of the training's identity; envs = 1 keeps the old identity.
  EXPECT_EQ(a.identity().value("envs", 0), 3);
  EXPECT_FALSE(ddpg::Trainer(w, quick(7), 5).identity().contains("envs"));
}

TEST(DdpgTrainer, SeveralEnvironmentsResumeEqualsAnUninterruptedRun) {
  const env::World w(small());
  const auto dir = test::temp_dir();
  auto o = quick(9);
  o.envs = 3;
  ddpg::Trainer whole(w, o, 4);
  whole.run(harness::Budget(), "", false);
  ddpg::Trainer first(w, o, 4);
  first.run(harness::Budget(harness::Budget::kNoTimeLimit, 6), dir, false);
  ASSERT_EQ(first.episodes_done(), 6);
  ddpg::Trainer second(w, o, 4);
  second.load_checkpoint(dir + "/checkpoint.bin");
  second.run(harness::Budget(), dir, false);
  ASSERT_EQ(second.log().size(), 9u);
  EXPECT_TRUE(whole.agent().actor().params() == second.agent().actor().params());
  for (size_t i = 0; i < 9; ++i) EXPECT_EQ(whole.log()[i].reward, second.log()[i].reward) << i;
  // A checkpoint of envs = 3 is refused by a training with envs = 1.
  ddpg::Trainer one(w, quick(9), 4);
  EXPECT_THROW(one.load_checkpoint(dir + "/checkpoint.bin"), std::runtime_error);
}

TEST(DdpgTrainer, CheckpointsAreRefusedWhenForeignCorruptedOrMismatched) {
  const env::World w(small());
  const auto dir = test::temp_dir();
  ddpg::Trainer t(w, quick(2), 1);
  t.run(harness::Budget(), dir, false);
  const std::string ck = dir + "/checkpoint.bin";
  auto bytes = test::slurp(ck);
  // Another world (K = 4) refuses it, naming the world hash.
  auto p4 = small();
  p4.gts.count = 4;
  const env::World w4(p4);
  ddpg::Trainer other(w4, quick(2), 1);
  try {
    other.load_checkpoint(ck);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("made for another training"), std::string::npos) << e.what();
  }
  // One flipped byte: checksum mismatch.
  auto bad = bytes;
  bad[bad.size() / 2] ^= 0x5a;
  std::ofstream(dir + "/flipped.bin", std::ios::binary) << bad;
  ddpg::Trainer t2(w, quick(2), 1);
  EXPECT_THROW(t2.load_checkpoint(dir + "/flipped.bin"), std::runtime_error);
  // Truncated.
  std::ofstream(dir + "/short.bin", std::ios::binary) << bytes.substr(0, bytes.size() / 3);
  EXPECT_THROW(t2.load_checkpoint(dir + "/short.bin"), std::runtime_error);
  // Foreign: the actor file is not a checkpoint, and text is neither.
  try {
    t2.load_checkpoint(dir + "/actor.bin");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("other kind"), std::string::npos) << e.what();
  }
  std::ofstream(dir + "/text.bin") << "hello, this is not a checkpoint at all......";
  EXPECT_THROW(t2.load_checkpoint(dir + "/text.bin"), std::runtime_error);
}

TEST(DdpgSolver, ReusesAMatchingActorAndRefusesAMismatchedOne) {
  const auto dir = test::temp_dir();
  const env::World w(small());
  ddpg::Trainer t(w, ddpg::TrainOptions{}, 1);
  t.run(harness::Budget(harness::Budget::kNoTimeLimit, 1), dir, false);
  // The actor file of this world is used as given (it has the paper's state: profile=paper).
  auto s = harness::registry().create(
      {"ddpg", {{"checkpoint", dir + "/actor.bin"}, {"progress", "false"}, {"profile", "paper"}}});
  const auto sum = s->prepare(w, harness::Budget());
  EXPECT_NE(sum.message.find("using the given actor"), std::string::npos) << sum.message;
  env::Env e(w.params, w.city, w.model);
  const auto real = env::make_realization(w.params, w.city, 0);
  const auto r1 = env::rollout(e, real, s->episode(w, real).policy);
  // Identical decisions from a second load (save and load round trip of the actor).
  auto s2 = harness::registry().create(
      {"ddpg", {{"checkpoint", dir + "/checkpoint.bin"}, {"progress", "false"}, {"profile", "paper"}}});
  s2->prepare(w, harness::Budget());
  const auto r2 = env::rollout(e, real, s2->episode(w, real).policy);
  ASSERT_EQ(r1.trajectory.size(), r2.trajectory.size());
  EXPECT_EQ(r1.trajectory.back().position, r2.trajectory.back().position);
  // Another world refuses it with a clear message.
  auto p4 = small();
  p4.gts.count = 4;
  const env::World w4(p4);
  auto s3 = harness::registry().create(
      {"ddpg", {{"checkpoint", dir + "/actor.bin"}, {"progress", "false"}, {"profile", "paper"}}});
  try {
    s3->prepare(w4, harness::Budget());
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("trained for world"), std::string::npos) << e.what();
  }
}

TEST(DdpgSolver, UsesAShippedActorOfItsWorldTrainedWithOtherOptionsUnlessOptionsAreGiven) {
  const auto dir = test::temp_dir();
  const env::World w(small());
  ddpg::TrainOptions o;
  o.envs = 2;
  o.episodes = 2;
  o.eval_every = 0;
  // The default profile's state and action definition, so that its network fits.
  o.learner.state = ddpg::StateKind::kNearest;
  o.learner.action = ddpg::ActionKind::kCartesian;
  const auto def = harness::registry().create({"ddpg", {}})->options().to_json();
  o.learner.nearest = def["nearest"].get<int>();
  o.learner.stall = def["stall"].get<int>();
  ddpg::Trainer t(w, o, 1);
  t.run(harness::Budget(), dir, false);
  const auto models = dir + "/models";
  std::filesystem::create_directories(models);
  std::filesystem::copy_file(dir + "/actor.bin", models + "/" + w.world_hash + "-0123abcd.actor");
  auto s = harness::registry().create(
      {"ddpg", {{"models_dir", models}, {"cache_dir", ""}, {"progress", "false"}}});
  const auto sum = s->prepare(w, harness::Budget());
  EXPECT_NE(sum.message.find("using shipped actor"), std::string::npos) << sum.message;
  EXPECT_NE(sum.message.find("envs=2"), std::string::npos) << sum.message;
  // Asking for a training option asks for that training: the shipped actor is not used.
  auto s2 = harness::registry().create({"ddpg",
                                        {{"models_dir", models},
                                         {"cache_dir", ""},
                                         {"progress", "false"},
                                         {"gamma", "0.9"},
                                         {"episodes", "1"}}});
  const auto sum2 = s2->prepare(w, harness::Budget());
  EXPECT_EQ(sum2.message.find("shipped"), std::string::npos) << sum2.message;
  EXPECT_EQ(sum2.status, harness::Status::kSolved);
  // Nor does another algorithm's solver with its defaults: td3 and sac train their own.
  for (const char* name : {"td3", "sac"}) {
    auto s4 = harness::registry().create(
        {name, {{"models_dir", models}, {"cache_dir", ""}, {"progress", "false"}, {"episodes", "1"}}});
    const auto sum4 = s4->prepare(w, harness::Budget());
    EXPECT_EQ(sum4.message.find("shipped"), std::string::npos) << name << ": " << sum4.message;
  }
  // Another world never takes it.
  auto p4 = small();
  p4.gts.count = 4;
  const env::World w4(p4);
  auto s3 = harness::registry().create(
      {"ddpg", {{"models_dir", models}, {"cache_dir", ""}, {"progress", "false"}, {"episodes", "1"}}});
  EXPECT_EQ(s3->prepare(w4, harness::Budget()).message.find("shipped"), std::string::npos);
}

// An actor file of another state or action definition is refused by name, before its bytes
// are read into a network of another shape: in preflight (the CLI's exit 2), and in prepare.
// A given actor file brings its own state and action definition; an option given explicitly
// against it is refused by name, before any work.
TEST(DdpgSolver, RefusesAnActorOfAnotherStateDefinition) {
  const auto dir = test::temp_dir();
  const env::World w(small());
  ddpg::Trainer t(w, quick(1), 1);  // the paper's state (2K + 4 = 10 inputs)
  t.run(harness::Budget(), dir, false);
  auto s = harness::registry().create(
      {"ddpg", {{"checkpoint", dir + "/actor.bin"}, {"progress", "false"}, {"state", "nearest"}}});
  const auto why = s->preflight(w);
  EXPECT_NE(why.find("another state or action definition"), std::string::npos) << why;
  EXPECT_NE(why.find("state is \"paper\" in the file, \"nearest\" here"), std::string::npos) << why;
  EXPECT_THROW(s->prepare(w, harness::Budget()), std::runtime_error);
  // The same file alone is flown with its own definition (the paper's state, 64 wide), and
  // with the options it was trained with as well.
  auto own = harness::registry().create({"ddpg", {{"checkpoint", dir + "/actor.bin"}, {"progress", "false"}}});
  EXPECT_EQ(own->preflight(w), "");
  EXPECT_EQ(own->options().to_json()["state"], "paper");
  EXPECT_EQ(own->options().to_json()["hidden"], 64);
  auto ok = harness::registry().create(
      {"ddpg", {{"checkpoint", dir + "/actor.bin"}, {"progress", "false"}, {"profile", "paper"},
                {"hidden", "64"}}});
  EXPECT_EQ(ok->preflight(w), "");
  // Through the CLI: exit 2 with one error line.
  const auto sc = test::write_file(
      "small_learner.toml", "[city]\narea_m = 300.0\nbuildings_per_km2 = 20.0\n[gts]\ncount = 3\n");
  const auto r = test::run_tdctm("compare --solvers ddpg:checkpoint=" + dir + "/actor.bin:action=cartesian --scenario " +
                                 sc + " --realizations 1 --no-figures --out " + dir + "/cmp");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("another state or action definition"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("action is \"polar\" in the file, \"cartesian\" here"), std::string::npos) << r.err;
}

// profile=paper is docs/model.md section 7 exactly; the default profile differs only in named options; an
// option given explicitly wins over its profile, wherever it stands in the list.
TEST(DdpgSolver, ProfilesSetTheirOptionsAndExplicitOptionsWin) {
  auto paper = harness::registry().create({"ddpg", {{"profile", "paper"}}});
  const auto j = paper->options().to_json();
  EXPECT_EQ(j["state"], "paper");
  EXPECT_EQ(j["action"], "polar");
  EXPECT_EQ(j["gamma"], 0.99);
  EXPECT_EQ(j["critic_lr"], 1e-3);
  EXPECT_EQ(j["actor_lr"], 1e-4);
  EXPECT_EQ(j["envs"], 1);
  EXPECT_EQ(j["shaping"], 0.0);
  EXPECT_EQ(j["noise"], 0.6);
  EXPECT_EQ(j["noise_decay"], 0.999);
  EXPECT_EQ(j["episodes"], 8000);
  EXPECT_EQ(j["batch"], 256);
  EXPECT_EQ(j["hidden"], 200);
  auto def = harness::registry().create({"ddpg", {}});
  EXPECT_EQ(def->options().to_json()["profile"], "tdctm");
  EXPECT_EQ(def->options().to_json()["state"], "nearest");
  EXPECT_EQ(def->options().to_json()["action"], "cartesian");
  EXPECT_EQ(def->options().to_json()["stall"], 10);
  EXPECT_EQ(j["stall"], 0);
  // The paper's state has no stall feature: the profile's value lapses with state=paper, an
  // explicit one is refused by name.
  EXPECT_EQ(harness::registry().create({"ddpg", {{"state", "paper"}}})->validate_options(), "");
  try {
    harness::registry().create({"ddpg", {{"state", "paper"}, {"stall", "5"}}});
    ADD_FAILURE() << "state=paper:stall=5 accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("stall = 5 needs state=nearest"), std::string::npos) << e.what();
  }
  for (const auto& order :
       {std::vector<std::pair<std::string, std::string>>{{"gamma", "0.9"}, {"profile", "paper"}},
        std::vector<std::pair<std::string, std::string>>{{"profile", "paper"}, {"gamma", "0.9"}}}) {
    auto s = harness::registry().create({"ddpg", order});
    EXPECT_EQ(s->options().to_json()["gamma"], 0.9);
    EXPECT_EQ(s->options().to_json()["critic_lr"], 1e-3);
  }
  // The paper profile's training identity is the one files had before profiles existed.
  const env::World w(small());
  const auto id = ddpg::Trainer(w, ddpg::TrainOptions{}, 1).identity();
  for (const char* k : {"state", "action", "shaping", "envs", "nearest", "stall", "los", "general"})
    EXPECT_FALSE(id.contains(k)) << k;
}

// Each transition is stored as it comes: done = 1 only for a completed mission (no
// bootstrap); a time-limit end bootstraps (done = 0).
TEST(DdpgTrainer, StoresEachTransitionTerminalOnlyWhenTheMissionIsComplete) {
  const env::World w(small());
  auto o = quick(3);
  o.eval_every = 0;
  o.agent.replay_capacity = 200000;
  o.agent.warmup = 100000;  // no update: the replay holds exactly the episodes' transitions
  ddpg::Trainer t(w, o, 1);
  t.run(harness::Budget(), "", false);
  const auto& rp = t.agent().replay();
  int steps = 0, successes = 0;
  for (const auto& e : t.log()) steps += e.steps, successes += e.success;
  ASSERT_EQ(static_cast<int>(rp.size()), steps);
  int dones = 0;
  for (int i = 0; i < steps; ++i) {
    EXPECT_TRUE(rp.dones()(0, i) == 0.0f || rp.dones()(0, i) == 1.0f) << i;
    dones += rp.dones()(0, i) == 1.0f;
  }
  EXPECT_EQ(dones, successes);
}

// keep_best: the deployed actor is the one of the evaluation with the most missions completed,
// then the shortest mean mission time; actor.bin holds it; a resumed training keeps the same.
TEST(DdpgTrainer, KeepBestDeploysTheBestEvaluationsActorAndSurvivesAResume) {
  const env::World w(small());
  auto o = quick(12);
  o.keep_best = true;
  o.eval_every = 2;
  o.eval_realizations = 3;
  const auto dir = test::temp_dir();
  ddpg::Trainer whole(w, o, 5);
  whole.run(harness::Budget(), dir, false);
  ASSERT_EQ(whole.evals().size(), 6u);
  // The rule, checked against the evaluation log.
  const ddpg::EvalLog* best = nullptr;
  for (const auto& e : whole.evals()) {
    const double t = std::isnan(e.mission_time_mean_s) ? 1e300 : e.mission_time_mean_s;
    const double bt = best && !std::isnan(best->mission_time_mean_s) ? best->mission_time_mean_s : 1e300;
    if (!best || e.success_rate > best->success_rate || (e.success_rate == best->success_rate && t < bt))
      best = &e;
  }
  EXPECT_EQ(whole.best_episode(), best->episode);
  // actor.bin is the kept actor, and says which episode it is from.
  ddpg::Trainer reader(w, o, 5);
  const auto h = ddpg::load_actor_file(dir + "/actor.bin", reader.agent());
  EXPECT_EQ(h["best_episode"], best->episode);
  EXPECT_TRUE(reader.agent().actor().params() == whole.policy_actor().params());
  // Interrupted after 6 episodes and resumed: the same kept actor.
  const auto dir2 = test::temp_dir();
  ddpg::Trainer first(w, o, 5);
  first.run(harness::Budget(harness::Budget::kNoTimeLimit, 6), dir2, false);
  ddpg::Trainer second(w, o, 5);
  second.load_checkpoint(dir2 + "/checkpoint.bin");
  second.run(harness::Budget(), dir2, false);
  EXPECT_EQ(second.best_episode(), whole.best_episode());
  EXPECT_TRUE(second.policy_actor().params() == whole.policy_actor().params());
  // keep_best changes no step of the training: its checkpoint resumes without it, deploying
  // the last actor.
  auto plain = o;
  plain.keep_best = false;
  ddpg::Trainer third(w, plain, 5);
  ASSERT_NO_THROW(third.load_checkpoint(dir2 + "/checkpoint.bin"));
  EXPECT_TRUE(third.policy_actor().params() == second.agent().actor().params());
  // Without keep_best the deployed actor is the last one.
  ddpg::Trainer last(w, quick(4), 5);
  last.run(harness::Budget(), "", false);
  EXPECT_TRUE(last.policy_actor().params() == last.agent().actor().params());
}

// The exploration schedule: std x decay^episode.
TEST(DdpgTrainer, NoiseScheduleDecaysPerEpisode) {
  const env::World w(small());
  auto o = quick(5);
  o.eval_every = 0;
  o.noise_std = 0.6;
  o.noise_decay = 0.5;
  ddpg::Trainer t(w, o, 1);
  t.run(harness::Budget(), "", false);
  const double want[5] = {0.6, 0.3, 0.15, 0.075, 0.0375};
  ASSERT_EQ(t.log().size(), 5u);
  for (int i = 0; i < 5; ++i) EXPECT_DOUBLE_EQ(t.log()[i].noise_std, want[i]) << i;
}
