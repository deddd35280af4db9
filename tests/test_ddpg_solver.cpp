// The DDPG solver end to end: learning, determinism, checkpoints and resume, actor files.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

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

TEST(DdpgSolver, FourEnvironmentsAlsoBeatRandomOnASmallScenario) {
  const auto r = small_against_random("ddpg:episodes=400:envs=4:warmup=500");
  ASSERT_EQ(r.summary.size(), 2u);
  // Measured: 24/25 against random's 16/25 (400 episodes with 4 environments make about as
  // many updates as 100 with one).
  EXPECT_GE(r.summary[0].successes, r.summary[1].successes + 4)
      << r.summary[0].successes << " vs " << r.summary[1].successes;
}

TEST(DdpgTrainer, SameSeedsSameTrainingBitForBit) {
  const env::World w(small());
  ddpg::Trainer a(w, quick(6), 7), b(w, quick(6), 7), c(w, quick(6), 8);
  a.run(harness::Budget(), "", false);
  b.run(harness::Budget(), "", false);
  c.run(harness::Budget(), "", false);
  EXPECT_TRUE(a.agent().actor().params() == b.agent().actor().params());
  EXPECT_TRUE(a.agent().critic().params() == b.agent().critic().params());
  EXPECT_FALSE(a.agent().actor().params() == c.agent().actor().params());
  ASSERT_EQ(a.log().size(), 6u);
  for (size_t i = 0; i < a.log().size(); ++i) EXPECT_EQ(a.log()[i].reward, b.log()[i].reward);
  EXPECT_GT(a.agent().num_updates(), 0);
}

TEST(DdpgTrainer, ResumeEqualsAnUninterruptedRun) {
  const env::World w(small());
  const auto dir = test::temp_dir();
  ddpg::Trainer whole(w, quick(10), 3);
  whole.run(harness::Budget(), "", false);
  ddpg::Trainer first(w, quick(10), 3);
  first.run(harness::Budget(harness::Budget::kNoTimeLimit, 6), dir, false);  // stops after 6
  ASSERT_EQ(first.episodes_done(), 6);
  ASSERT_TRUE(std::filesystem::exists(dir + "/checkpoint.bin"));
  ddpg::Trainer second(w, quick(10), 3);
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
  // The actor file of this world is used as given.
  auto s = harness::registry().create({"ddpg", {{"checkpoint", dir + "/actor.bin"}, {"progress", "false"}}});
  const auto sum = s->prepare(w, harness::Budget());
  EXPECT_NE(sum.message.find("using the given actor"), std::string::npos) << sum.message;
  env::Env e(w.params, w.city, w.model);
  const auto real = env::make_realization(w.params, w.city, 0);
  const auto r1 = env::rollout(e, real, s->episode(w, real).policy);
  // Identical decisions from a second load (save and load round trip of the actor).
  auto s2 = harness::registry().create({"ddpg", {{"checkpoint", dir + "/checkpoint.bin"}, {"progress", "false"}}});
  s2->prepare(w, harness::Budget());
  const auto r2 = env::rollout(e, real, s2->episode(w, real).policy);
  ASSERT_EQ(r1.trajectory.size(), r2.trajectory.size());
  EXPECT_EQ(r1.trajectory.back().position, r2.trajectory.back().position);
  // Another world refuses it with a clear message.
  auto p4 = small();
  p4.gts.count = 4;
  const env::World w4(p4);
  auto s3 = harness::registry().create({"ddpg", {{"checkpoint", dir + "/actor.bin"}, {"progress", "false"}}});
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
                                         {"variant", "td3"},
                                         {"episodes", "1"}}});
  const auto sum2 = s2->prepare(w, harness::Budget());
  EXPECT_EQ(sum2.message.find("shipped"), std::string::npos) << sum2.message;
  EXPECT_EQ(sum2.status, harness::Status::kSolved);
  // Another world never takes it.
  auto p4 = small();
  p4.gts.count = 4;
  const env::World w4(p4);
  auto s3 = harness::registry().create(
      {"ddpg", {{"models_dir", models}, {"cache_dir", ""}, {"progress", "false"}, {"episodes", "1"}}});
  EXPECT_EQ(s3->prepare(w4, harness::Budget()).message.find("shipped"), std::string::npos);
}
