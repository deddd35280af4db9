// Tests of the replay buffer and the DDPG/TD3 agent: critic and actor loss gradients against
// finite differences, a one-step bandit it must learn, terminal handling, determinism,
// checkpoint round trips and rejection of bad streams, and no allocation in update().
// GCC 12 false positive inside its AVX-512 intrinsics (_mm512_undefined_ps, GCC bug 105593).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <functional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "ddpg/agent.hpp"
#include "nn_reference.hpp"
#include "ddpg/replay.hpp"
#include "tdctm/util/rng.hpp"

#include "alloc_counter.hpp"

namespace tdctm::ddpg {
namespace {

using Md = Eigen::MatrixXd;
using Vd = Eigen::VectorXd;

Matrix random_matrix(util::Rng& rng, Index rows, Index cols, double scale = 1.0) {
  Matrix m(rows, cols);
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(scale * rng.normal());
  return m;
}

using reference::fd_grad;
using reference::ref_forward;

double relative_error(const Vd& analytic, const Vd& numeric) {
  return (analytic - numeric).norm() / std::max(numeric.norm(), 1e-12);
}

AgentOptions small_options(Variant variant = Variant::kDdpg) {
  AgentOptions o;
  o.state_dim = 6;
  o.action_dim = 3;
  o.hidden = {16, 12};
  o.batch_size = 8;
  o.replay_capacity = 500;
  o.warmup = 50;
  o.variant = variant;
  o.seed = 1234;
  return o;
}

// A reproducible stream of transitions.
struct Transitions {
  Transitions(Index s_dim, Index a_dim, std::uint64_t seed)
      : rng(seed), s(s_dim), a(a_dim), s2(s_dim) {}
  void next() {
    for (auto& v : s) v = static_cast<float>(rng.normal());
    for (auto& v : a) v = static_cast<float>(rng.uniform(-1.0, 1.0));
    for (auto& v : s2) v = static_cast<float>(rng.normal());
    r = static_cast<float>(rng.normal());
    done = rng.uniform() < 0.1;
  }
  void feed(DdpgAgent& agent) {
    next();
    agent.store(s.data(), a.data(), r, s2.data(), done);
  }
  util::Rng rng;
  std::vector<float> s, a, s2;
  float r = 0;
  bool done = false;
};

bool same_bits(const Vector& a, const Vector& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(float) * a.size()) == 0;
}

void expect_same_state(const DdpgAgent& x, const DdpgAgent& y) {
  EXPECT_TRUE(same_bits(x.actor().params(), y.actor().params()));
  EXPECT_TRUE(same_bits(x.target_actor().params(), y.target_actor().params()));
  for (int i = 0; i < x.num_critics(); ++i) {
    EXPECT_TRUE(same_bits(x.critic(i).params(), y.critic(i).params())) << "critic " << i;
    EXPECT_TRUE(same_bits(x.target_critic(i).params(), y.target_critic(i).params()));
    EXPECT_TRUE(
        same_bits(x.critic_optimizer(i).second_moment(), y.critic_optimizer(i).second_moment()));
  }
  EXPECT_TRUE(same_bits(x.actor_optimizer().first_moment(), y.actor_optimizer().first_moment()));
  EXPECT_EQ(x.num_updates(), y.num_updates());
  EXPECT_EQ(x.update_rng().counter(), y.update_rng().counter());
  EXPECT_EQ(x.explore_rng().counter(), y.explore_rng().counter());
}

std::string expect_load_error(DdpgAgent& agent, const std::string& bytes, bool actor = false) {
  std::istringstream in(bytes);
  try {
    if (actor)
      agent.load_actor(in);
    else
      agent.load(in);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << "load accepted a bad stream";
  return "";
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// ---------------------------------------------------------------------------------------------
// Replay buffer

TEST(Replay, WrapAroundOverwritesOldest) {
  ReplayBuffer buf(2, 1, 5);
  for (int i = 0; i < 7; ++i) {
    const float s[2] = {float(i), float(10 * i)}, a[1] = {float(-i)}, s2[2] = {float(i + 1), 0};
    buf.store(s, a, float(100 + i), s2, i % 2 == 1);
    EXPECT_EQ(buf.size(), std::min(i + 1, 5));
  }
  EXPECT_TRUE(buf.full());
  EXPECT_EQ(buf.position(), 2);
  // Transitions 0 and 1 were overwritten by 5 and 6; 2, 3, 4 remain in place.
  const float expect_r[5] = {105, 106, 102, 103, 104};
  for (int c = 0; c < 5; ++c) {
    const int i = static_cast<int>(expect_r[c]) - 100;
    EXPECT_EQ(buf.rewards()(0, c), expect_r[c]);
    EXPECT_EQ(buf.states()(0, c), float(i));
    EXPECT_EQ(buf.states()(1, c), float(10 * i));
    EXPECT_EQ(buf.actions()(0, c), float(-i));
    EXPECT_EQ(buf.next_states()(0, c), float(i + 1));
    EXPECT_EQ(buf.dones()(0, c), i % 2 == 1 ? 1.0f : 0.0f);
  }
}

TEST(Replay, SamplesOnlyStoredTransitions) {
  ReplayBuffer buf(3, 2, 100);
  for (int i = 0; i < 7; ++i) {
    const float s[3] = {float(i), 1, 2}, a[2] = {float(i), -1}, s2[3] = {float(i), 3, 4};
    buf.store(s, a, float(i), s2, false);
  }
  util::Rng rng(5);
  ReplayBatch batch(3, 2, 1000);
  buf.sample(rng, batch);
  std::set<int> seen;
  for (Index j = 0; j < 1000; ++j) {
    const float id = batch.rewards(0, j);
    ASSERT_GE(id, 0.0f);
    ASSERT_LT(id, 7.0f);                // never an unwritten column
    EXPECT_EQ(batch.states(0, j), id);  // columns are copied whole, not mixed
    EXPECT_EQ(batch.actions(0, j), id);
    EXPECT_EQ(batch.next_states(0, j), id);
    EXPECT_EQ(batch.states(2, j), 2.0f);
    seen.insert(static_cast<int>(id));
  }
  EXPECT_EQ(seen.size(), 7u);  // uniform over all of them

  ReplayBuffer empty(3, 2, 10);
  EXPECT_THROW(empty.sample(rng, batch), std::logic_error);
}

TEST(Replay, SampleIntoRowBlocks) {
  ReplayBuffer buf(2, 1, 10);
  const float s[2] = {1, 2}, a[1] = {3}, s2[2] = {4, 5};
  buf.store(s, a, 6, s2, true);
  Matrix critic_in(3, 4), target_in = Matrix::Zero(3, 4), r(1, 4), d(1, 4);
  util::Rng rng(1);
  buf.sample(rng, critic_in.topRows(2), critic_in.bottomRows(1), r, target_in.topRows(2), d);
  for (Index j = 0; j < 4; ++j) {
    EXPECT_EQ(critic_in.col(j), (Vector(3) << 1, 2, 3).finished());
    EXPECT_EQ(target_in.col(j), (Vector(3) << 4, 5, 0).finished());
    EXPECT_EQ(r(0, j), 6);
    EXPECT_EQ(d(0, j), 1);
  }
}

// ---------------------------------------------------------------------------------------------
// Options

TEST(AgentOptions, ValidationNamesTheField) {
  std::string err;
  AgentOptions o;
  EXPECT_FALSE(o.is_valid(&err));
  EXPECT_TRUE(contains(err, "state_dim")) << err;
  o.state_dim = 84;
  EXPECT_TRUE(o.is_valid(&err)) << err;
  o.tau = 0;
  EXPECT_FALSE(o.is_valid(&err));
  EXPECT_TRUE(contains(err, "tau")) << err;
  o.tau = 0.005f;
  o.warmup = o.replay_capacity;
  EXPECT_FALSE(o.is_valid(&err));
  EXPECT_TRUE(contains(err, "warmup")) << err;
  o.warmup = 10;
  o.hidden = {200, 0};
  EXPECT_FALSE(o.is_valid(&err));
  EXPECT_TRUE(contains(err, "hidden[1]")) << err;
  EXPECT_THROW(DdpgAgent{o}, std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Loss gradients through the agent's own networks and code path

TEST(AgentGradients, CriticLoss) {
  for (Variant v : {Variant::kDdpg, Variant::kTd3}) {
    const DdpgAgent agent(small_options(v));
    const Mlp critic = agent.critic(v == Variant::kTd3 ? 1 : 0);
    const Index b = 8, in = critic.in_dim();
    util::Rng rng(77);
    const Matrix x = random_matrix(rng, in, b);
    const Matrix y = random_matrix(rng, 1, b);
    MlpWorkspace ws(critic, b);
    Matrix dq(1, b);
    const float loss = critic_loss_and_grad(critic, ws, x, y, dq);
    const Md xd = x.cast<double>(), yd = y.cast<double>();
    auto f = [&](const Vd& p) { return (ref_forward(critic, p, xd) - yd).squaredNorm() / b; };
    const Vd p = critic.params().cast<double>();
    EXPECT_NEAR(loss, f(p), 1e-5 * f(p));
    const Vd g_num = fd_grad(f, p);
    EXPECT_LT(relative_error(ws.grads().cast<double>(), g_num), 1e-4) << to_string(v);
  }
}

TEST(AgentGradients, ActorLossThroughCritic) {
  const DdpgAgent agent(small_options());
  const Mlp actor = agent.actor();
  const Mlp critic = agent.critic();
  const Index b = 8, s_dim = actor.in_dim(), a_dim = actor.out_dim();
  util::Rng rng(78);
  Matrix critic_in = random_matrix(rng, s_dim + a_dim, b);
  const Md s = critic_in.topRows(s_dim).cast<double>();
  MlpWorkspace actor_ws(actor, b), critic_ws(critic, b);
  Matrix dq(1, b);
  const float loss = actor_loss_and_grad(actor, actor_ws, critic, critic_ws, critic_in, dq);
  // L(phi) = -mean Q(s, mu_phi(s)), in double.
  const Vd theta = critic.params().cast<double>();
  auto f = [&](const Vd& phi) {
    Md x(s_dim + a_dim, b);
    x.topRows(s_dim) = s;
    x.bottomRows(a_dim) = ref_forward(actor, phi, s);
    return -ref_forward(critic, theta, x).mean();
  };
  const Vd phi = actor.params().cast<double>();
  EXPECT_NEAR(loss, f(phi), 1e-5 * std::abs(f(phi)) + 1e-7);
  // The bottom rows now hold mu(s).
  EXPECT_LT((critic_in.bottomRows(a_dim).cast<double>() - ref_forward(actor, phi, s))
                .cwiseAbs()
                .maxCoeff(),
            1e-6);
  const Vd g_num = fd_grad(f, phi);
  const Vd g = actor_ws.grads().cast<double>();
  EXPECT_GT(g_num.norm(), 1e-6);
  EXPECT_LT(relative_error(g, g_num), 1e-4);
  // The critic's parameter gradients were not touched.
  EXPECT_EQ(critic_ws.grads().cwiseAbs().maxCoeff(), 0.0f);
}

// ---------------------------------------------------------------------------------------------
// Acting, warm-up, learning

TEST(Agent, ActInRangeAndExploreClips) {
  DdpgAgent agent(small_options());
  util::Rng rng(3);
  std::vector<float> s(6), a(3), e(3);
  for (int k = 0; k < 50; ++k) {
    for (auto& v : s) v = static_cast<float>(10 * rng.normal());
    agent.act(s.data(), a.data());
    agent.act_explore(s.data(), 5.0f, e.data());
    for (int i = 0; i < 3; ++i) {
      EXPECT_LE(std::abs(a[i]), 1.0f);
      EXPECT_LE(std::abs(e[i]), 1.0f);
    }
  }
  // Zero noise gives the deterministic action.
  agent.act(s.data(), a.data());
  agent.act_explore(s.data(), 0.0f, e.data());
  EXPECT_EQ(a, e);
}

TEST(Agent, UpdatesStartAfterWarmup) {
  AgentOptions o = small_options();
  o.warmup = 20;
  DdpgAgent agent(o);
  Transitions t(6, 3, 9);
  for (int i = 0; i < 20; ++i) {
    t.feed(agent);
    EXPECT_FALSE(agent.ready());
    EXPECT_FALSE(agent.update());
  }
  EXPECT_TRUE(std::isnan(agent.last_critic_loss()));
  t.feed(agent);  // 21 > 20
  EXPECT_TRUE(agent.ready());
  EXPECT_TRUE(agent.update());
  EXPECT_EQ(agent.num_updates(), 1);
  EXPECT_TRUE(std::isfinite(agent.last_critic_loss()));
}

TEST(Agent, Td3DelaysActorAndTargets) {
  DdpgAgent agent(small_options(Variant::kTd3));
  Transitions t(6, 3, 10);
  for (int i = 0; i < 60; ++i) t.feed(agent);
  const Vector target0 = agent.target_actor().params();
  ASSERT_TRUE(agent.update());
  EXPECT_EQ(agent.num_actor_updates(), 0);
  EXPECT_TRUE(same_bits(agent.target_actor().params(), target0));
  ASSERT_TRUE(agent.update());
  EXPECT_EQ(agent.num_actor_updates(), 1);
  EXPECT_FALSE(same_bits(agent.target_actor().params(), target0));
  for (int i = 0; i < 8; ++i) agent.update();
  EXPECT_EQ(agent.num_updates(), 10);
  EXPECT_EQ(agent.num_actor_updates(), 5);
}

// One-step bandit: reward -||a - a*||^2, every transition terminal. The critic fits Q(s, a) and
// the actor must climb it to a*.
// Every algorithm learns the bandit's one best action (TD3 and SAC: the same test, the
// same budget).
class AgentLearns : public ::testing::TestWithParam<Variant> {};
INSTANTIATE_TEST_SUITE_P(Variants, AgentLearns,
                         ::testing::Values(Variant::kDdpg, Variant::kTd3, Variant::kSac),
                         [](const auto& info) { return std::string(to_string(info.param)); });

TEST_P(AgentLearns, OneStepBandit) {
  AgentOptions o;
  o.variant = GetParam();
  o.policy_delay = 1;
  o.state_dim = 2;
  o.action_dim = 3;
  o.hidden = {64, 64};
  o.batch_size = 32;
  o.replay_capacity = 20000;
  o.warmup = 256;
  o.actor_lr = 1e-3;
  o.critic_lr = 1e-3;
  o.tau = 0.05f;
  o.seed = 42;
  DdpgAgent agent(o);
  const float target[3] = {0.5f, -0.3f, 0.2f};
  util::Rng rng(43);
  auto distance = [&](const float* s) {
    float a[3];
    agent.act(s, a);
    float d = 0;
    for (int i = 0; i < 3; ++i) d += (a[i] - target[i]) * (a[i] - target[i]);
    return std::sqrt(d);
  };
  const float probe[2] = {0.3f, -0.6f};
  const float before = distance(probe);
  for (int step = 0; step < 3000; ++step) {
    float s[2] = {static_cast<float>(rng.uniform(-1, 1)), static_cast<float>(rng.uniform(-1, 1))};
    float a[3];
    agent.act_explore(s, 0.3f, a);
    float r = 0;
    for (int i = 0; i < 3; ++i) r -= (a[i] - target[i]) * (a[i] - target[i]);
    agent.store(s, a, r, s, true);
    agent.update();
  }
  EXPECT_GT(before, 0.3f);
  EXPECT_LT(distance(probe), 0.2f) << "before " << before;
  // The same a* for every state (here about 0.05 to 0.13 from it, from about 0.7).
  float sum = 0;
  for (int k = 0; k < 20; ++k) {
    const float s[2] = {static_cast<float>(rng.uniform(-1, 1)),
                        static_cast<float>(rng.uniform(-1, 1))};
    const float d = distance(s);
    EXPECT_LT(d, 0.25f);
    sum += d;
  }
  EXPECT_LT(sum / 20, 0.15f);
  // The critic agrees that the actor's actions are worth about 0, the best reward (SAC's
  // actor loss also holds alpha log pi, small once alpha has been tuned down).
  EXPECT_NEAR(agent.last_actor_loss(), 0.0f, GetParam() == Variant::kSac ? 0.15f : 0.05f);
  if (GetParam() == Variant::kSac) {
    EXPECT_LT(agent.alpha(), 0.5) << "alpha starts at 1";
  }
}

// Q of a constant reward 1 with gamma 0.5: 1 if every step is terminal, 1 / (1 - 0.5) = 2 if
// none is (bootstrapping through the target networks). Actions cover the whole box so that the
// critic is not queried outside its data.
// TD3's target smoothing follows the per-output noise scale: with pitch_noise = 0.25 the
// pitch target jitters by 0.25 x sigma and is clipped at 0.25 x clip. (Before the fix all three
// outputs got sigma 0.2 and clip 0.5, +-18 degrees of pitch at 1 sigma.)
TEST(Agent, Td3TargetSmoothingFollowsTheNoiseScaleOfEachOutput) {
  const Index n = 20000;
  Matrix a_next = Matrix::Zero(3, n), out(3, n);
  util::Rng rng(5, 1);
  smooth_target_actions(a_next, {1.0f, 0.25f, 1.0f}, 0.2f, 0.5f, rng, out);
  for (Index i = 0; i < 3; ++i) {
    const float scale = i == 1 ? 0.25f : 1.0f;
    double sum2 = 0, maxabs = 0;
    for (Index j = 0; j < n; ++j) {
      sum2 += double(out(i, j)) * out(i, j);
      maxabs = std::max(maxabs, std::abs(double(out(i, j))));
    }
    const double sd = std::sqrt(sum2 / n);
    // A normal clipped at 2.5 sigma keeps 99 % of its std.
    EXPECT_NEAR(sd, 0.2 * scale, 0.01 * scale) << "output " << i;
    EXPECT_LE(maxabs, 0.5 * scale + 1e-6) << "output " << i;
  }
  // Without a scale every output gets sigma, and the result stays inside [-1, 1].
  Matrix edge = Matrix::Constant(3, 100, 0.95f);
  smooth_target_actions(edge, {}, 0.2f, 0.5f, rng, out.leftCols(100));
  EXPECT_LE(out.leftCols(100).maxCoeff(), 1.0f);
  EXPECT_LT(out.leftCols(100).minCoeff(), 0.95f);
}

TEST(Agent, TerminalStopsBootstrapping) {
  for (bool done : {true, false}) {
    AgentOptions o = small_options();
    o.state_dim = 2;
    o.gamma = 0.5f;
    o.tau = 0.1f;
    o.batch_size = 32;
    o.critic_lr = 3e-3;
    DdpgAgent agent(o);
    util::Rng rng(50);
    auto u = [&] { return static_cast<float>(rng.uniform(-1, 1)); };
    for (int step = 0; step < 1500; ++step) {
      const float s[2] = {u(), u()};
      const float a[3] = {u(), u(), u()};
      agent.store(s, a, 1.0f, s, done);
      agent.update();
    }
    const Index n = 64;
    Matrix x(5, n);
    for (Index i = 0; i < x.size(); ++i) x.data()[i] = u();
    MlpWorkspace ws(agent.critic(), n);
    const float q = forward(agent.critic(), ws, x).mean();
    EXPECT_NEAR(q, done ? 1.0f : 2.0f, 0.15f) << "done=" << done;
  }
}

// ---------------------------------------------------------------------------------------------
// Determinism, checkpoints

TEST(Agent, DeterministicGivenSeedAndTransitions) {
  for (Variant v : {Variant::kDdpg, Variant::kTd3, Variant::kSac}) {
    DdpgAgent x(small_options(v)), y(small_options(v));
    Transitions tx(6, 3, 11), ty(6, 3, 11);
    std::vector<float> ax(3), ay(3);
    for (int i = 0; i < 120; ++i) {
      tx.feed(x);
      ty.feed(y);
      x.update();
      y.update();
      x.act_explore(tx.s.data(), 0.3f, ax.data());
      y.act_explore(ty.s.data(), 0.3f, ay.data());
      ASSERT_EQ(ax, ay);
    }
    EXPECT_EQ(x.num_updates(), 70);
    expect_same_state(x, y);
    EXPECT_EQ(x.last_critic_loss(), y.last_critic_loss());
    // Another seed gives other parameters.
    AgentOptions o = small_options(v);
    o.seed = 99;
    DdpgAgent z(o);
    EXPECT_FALSE(same_bits(z.actor().params(), DdpgAgent(small_options(v)).actor().params()));
  }
}

TEST(Agent, SaveLoadContinuesBitForBit) {
  for (Variant v : {Variant::kDdpg, Variant::kTd3, Variant::kSac}) {
    DdpgAgent a(small_options(v));
    Transitions t(6, 3, 12);
    std::vector<float> act(3);
    for (int i = 0; i < 90; ++i) {
      t.feed(a);
      a.update();
      a.act_explore(t.s.data(), 0.3f, act.data());
    }
    std::stringstream saved;
    a.save(saved);
    DdpgAgent b(small_options(v));
    b.load(saved);
    expect_same_state(a, b);
    EXPECT_EQ(b.replay().size(), a.replay().size());
    EXPECT_EQ(b.replay().position(), a.replay().position());

    Transitions tb = t;  // the same continuation for both
    std::vector<float> act_b(3);
    for (int i = 0; i < 500; ++i) {  // wraps the 500-transition buffer
      t.feed(a);
      tb.feed(b);
      a.update();
      b.update();
      a.act_explore(t.s.data(), 0.3f, act.data());
      b.act_explore(tb.s.data(), 0.3f, act_b.data());
      ASSERT_EQ(act, act_b) << "step " << i;
    }
    expect_same_state(a, b);
    std::stringstream sa, sb;
    a.save(sa);
    b.save(sb);
    EXPECT_EQ(sa.str(), sb.str()) << to_string(v);
  }
}

TEST(Agent, LoadRejectsBadStreams) {
  DdpgAgent a(small_options());
  Transitions t(6, 3, 13);
  for (int i = 0; i < 80; ++i) {
    t.feed(a);
    a.update();
  }
  std::stringstream out;
  a.save(out);
  const std::string good = out.str();

  DdpgAgent b(small_options());
  const Vector before = b.actor().params();
  std::string bad = good;
  bad[bad.size() / 2] ^= 0x5a;
  EXPECT_TRUE(contains(expect_load_error(b, bad), "checksum")) << expect_load_error(b, bad);
  bad = good;
  bad[bad.size() - 1] ^= 1;  // the checksum itself
  EXPECT_TRUE(contains(expect_load_error(b, bad), "checksum"));
  EXPECT_TRUE(contains(expect_load_error(b, good.substr(0, good.size() / 2)), "truncated"));
  EXPECT_TRUE(contains(expect_load_error(b, good.substr(0, good.size() - 3)), "truncated"));
  EXPECT_TRUE(contains(expect_load_error(b, good.substr(0, 30)), "truncated"));
  EXPECT_TRUE(contains(expect_load_error(b, ""), "truncated"));
  bad = good;
  bad[0] = 'X';
  EXPECT_TRUE(contains(expect_load_error(b, bad), "magic"));
  bad = good;
  bad[16] = 7;  // format version
  EXPECT_TRUE(contains(expect_load_error(b, bad), "version"));
  // A stream of other dimensions: state_dim, hidden width, variant.
  AgentOptions o = small_options();
  o.state_dim = 7;
  DdpgAgent c(o);
  EXPECT_TRUE(contains(expect_load_error(c, good), "state_dim is 6 in the stream but 7"))
      << expect_load_error(c, good);
  o = small_options();
  o.hidden = {16, 13};
  DdpgAgent d(o);
  EXPECT_TRUE(contains(expect_load_error(d, good), "hidden[1]"));
  DdpgAgent e(small_options(Variant::kTd3));
  EXPECT_TRUE(contains(expect_load_error(e, good), "variant"));
  // An actor file is not a checkpoint.
  std::stringstream actor_file;
  a.save_actor(actor_file);
  EXPECT_TRUE(contains(expect_load_error(b, actor_file.str()), "load_actor"));
  // Nothing was changed by the failed loads.
  EXPECT_TRUE(same_bits(b.actor().params(), before));
  EXPECT_EQ(b.replay().size(), 0);
  // And the good stream still loads.
  std::istringstream in(good);
  b.load(in);
  expect_same_state(a, b);
}

TEST(Agent, SaveLoadActorOnly) {
  DdpgAgent a(small_options());
  Transitions t(6, 3, 14);
  for (int i = 0; i < 80; ++i) {
    t.feed(a);
    a.update();
  }
  std::stringstream out;
  a.save_actor(out);
  const std::string good = out.str();
  DdpgAgent b(small_options());
  std::istringstream in(good);
  b.load_actor(in);
  EXPECT_TRUE(same_bits(a.actor().params(), b.actor().params()));
  EXPECT_TRUE(same_bits(b.target_actor().params(), b.actor().params()));
  std::vector<float> xa(3), xb(3);
  a.act(t.s.data(), xa.data());
  b.act(t.s.data(), xb.data());
  EXPECT_EQ(xa, xb);

  std::string bad = good;
  bad[bad.size() / 2] ^= 1;
  EXPECT_TRUE(contains(expect_load_error(b, bad, true), "checksum"));
  EXPECT_TRUE(contains(expect_load_error(b, good.substr(0, good.size() - 1), true), "truncated"));
  AgentOptions o = small_options();
  o.action_dim = 2;
  DdpgAgent c(o);
  EXPECT_TRUE(contains(expect_load_error(c, good, true), "action_dim"));
  std::stringstream full;
  a.save(full);
  EXPECT_TRUE(contains(expect_load_error(b, full.str(), true), "use load()"));
}

TEST(Agent, NoAllocationInUpdateActStore) {
#if !TDCTM_COUNT_MALLOC
  GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
#else
  for (Variant v : {Variant::kDdpg, Variant::kTd3, Variant::kSac}) {
    AgentOptions o;
    o.state_dim = 84;
    o.replay_capacity = 3000;
    o.warmup = 300;
    o.variant = v;
    DdpgAgent agent(o);
    Transitions t(84, 3, 15);
    for (int i = 0; i < 301; ++i) t.feed(agent);
    std::vector<float> a(3);
    ASSERT_TRUE(agent.update());
    g_allocations = 0;
    g_counting = true;
    for (int i = 0; i < 4; ++i) {
      agent.store(t.s.data(), t.a.data(), t.r, t.s2.data(), t.done);
      agent.update();
      agent.act(t.s.data(), a.data());
      agent.act_explore(t.s.data(), 0.5f, a.data());
    }
    g_counting = false;
    EXPECT_EQ(g_allocations.load(), 0) << to_string(v);
  }
#endif
}

#ifdef _OPENMP
// Built with OpenMP, the products split over Eigen::nbThreads() threads at fixed boundaries:
// training is bit-for-bit the same on one thread and on two.
TEST(Agent, SameResultOnOneAndTwoThreads) {
  const int saved = Eigen::nbThreads();
  AgentOptions o;
  o.state_dim = 84;
  o.replay_capacity = 3000;
  o.warmup = 300;
  o.variant = Variant::kTd3;
  DdpgAgent x(o), y(o);
  Transitions tx(84, 3, 16), ty(84, 3, 16);
  for (int i = 0; i < 320; ++i) {
    tx.feed(x);
    ty.feed(y);
    Eigen::setNbThreads(1);
    x.update();
    Eigen::setNbThreads(2);
    y.update();
  }
  Eigen::setNbThreads(saved);
  EXPECT_EQ(x.num_updates(), 20);
  expect_same_state(x, y);
}
#endif

TEST(Agent, FlopsPerUpdate) {
  AgentOptions o;
  o.state_dim = 84;
  o.replay_capacity = 3000;
  const DdpgAgent agent(o);
  // Forward passes: actor 57400 and critic 57600 multiply-adds per sample; see the benchmark.
  const double b = 256, fa = 2 * b * (84 * 200 + 200 * 200 + 200 * 3),
               fc = 2 * b * (87 * 200 + 200 * 200 + 200);
  const double expect = fa + fc                                          // targets
                        + fc + fc + 2 * b * (200 * 200 + 200)            // critic step
                        + fa + fc + 2 * b * (3 * 200 + 200 * 200 + 200)  // actor: mu, Q, dQ/da
                        + fa + 2 * b * (200 * 200 + 200 * 3);            // actor backward
  EXPECT_DOUBLE_EQ(agent.flops_per_update(), expect);
}

}  // namespace
}  // namespace tdctm::ddpg
