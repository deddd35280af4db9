// One update of each learning algorithm (DDPG, TD3, SAC) against the step computed here by
// hand, in double precision: a tiny network, a batch of one transition, the targets written out,
// every gradient by central differences, and Adam's first step (p -= lr g / (|g| + eps), since
// the bias-corrected moments of one step are g and g^2). The draws of the update stream are
// replayed in the order agent.hpp / sac.cpp state. Then SAC's squashed Gaussian on its own: its
// log density against the change of variables, and its gradient against finite differences.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <vector>

#include "ddpg/agent.hpp"
#include "nn_reference.hpp"
#include "tdctm/util/rng.hpp"

namespace tdctm::ddpg {
namespace {

using Md = Eigen::MatrixXd;
using Vd = Eigen::VectorXd;

using reference::fd_grad;
using reference::ref_forward;

// Adam's first step from p with gradient g (PyTorch's form, default betas and eps).
Vd adam_first_step(const Vd& p, const Vd& g, double lr) {
  // m = (1 - b1) g and v = (1 - b2) g^2, corrected by 1 - b1 and 1 - b2: g and |g|.
  const double eps = 1e-8;
  Vd out = p;
  for (Eigen::Index i = 0; i < p.size(); ++i) out[i] -= lr * g[i] / (std::abs(g[i]) + eps);
  return out;
}

// The agent's parameters against the expected ones. Where the gradient is tiny its sign is
// not resolved by the float agent nor by the differences, so those entries are not compared.
void expect_params(const Vector& got, const Vd& want, const Vd& g, const char* what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  int compared = 0;
  for (Eigen::Index i = 0; i < want.size(); ++i) {
    if (std::abs(g[i]) < 1e-4) continue;
    ++compared;
    EXPECT_NEAR(got[i], want[i], 2e-6) << what << " parameter " << i << ", gradient " << g[i];
  }
  EXPECT_GE(compared, 5) << what;  // (dead ReLU units have no gradient)
}

AgentOptions tiny(Variant v) {
  AgentOptions o;
  o.state_dim = 2;
  o.action_dim = 2;
  o.hidden = {5};
  o.batch_size = 3;
  o.replay_capacity = 8;
  o.warmup = 0;
  o.actor_lr = 1e-3;
  o.critic_lr = 2e-3;
  o.gamma = 0.9f;
  o.tau = 0.1f;
  o.variant = v;
  o.policy_delay = 1;
  o.final_layer_init = 0;  // fan-in bounds: gradients of a useful size everywhere
  o.seed = 7;
  return o;
}

// Three transitions (one column each), stored in the agent; then the batch the update drew
// (the replay's three indices are the update stream's first three draws).
struct Batch {
  Md s, a, s2;
  Vd r;
};
Batch store_three(DdpgAgent& agent) {
  Batch t;
  t.s = (Md(2, 3) << 0.3, -0.5, 0.9, -0.8, 0.2, 0.4).finished();
  t.a = (Md(2, 3) << 0.5, -0.7, 0.1, -0.2, 0.6, -0.9).finished();
  t.s2 = (Md(2, 3) << -0.4, 0.1, 0.8, 0.6, -0.3, 0.5).finished();
  t.r = (Vd(3) << -0.7, 0.4, -1.3).finished();
  for (int j = 0; j < 3; ++j) {
    const std::vector<float> s = {float(t.s(0, j)), float(t.s(1, j))}, a = {float(t.a(0, j)), float(t.a(1, j))},
                             s2 = {float(t.s2(0, j)), float(t.s2(1, j))};
    agent.store(s.data(), a.data(), static_cast<float>(t.r[j]), s2.data(), false);
  }
  return t;
}
Batch drawn(const Batch& t, util::Rng& rng) {
  Batch b{Md(2, 3), Md(2, 3), Md(2, 3), Vd(3)};
  for (int j = 0; j < 3; ++j) {
    const auto i = static_cast<Eigen::Index>(rng.below(3));
    b.s.col(j) = t.s.col(i);
    b.a.col(j) = t.a.col(i);
    b.s2.col(j) = t.s2.col(i);
    b.r[j] = t.r[i];
  }
  return b;
}

Md stack(const Md& top, const Md& bottom) {
  Md x(top.rows() + bottom.rows(), top.cols());
  x << top, bottom;
  return x;
}

// mean_j (Q(x_j) - y_j)^2 of a critic with parameters th.
double critic_mse(const Mlp& critic, const Vd& th, const Md& x, const Vd& y) {
  return (ref_forward(critic, th, x).row(0).transpose() - y).squaredNorm() / static_cast<double>(y.size());
}

// min_c Q_c(x) of the twin critics with parameters th[c], one entry per column of x.
Vd twin_min(const DdpgAgent& agent, const Vd (&th)[2], const Md& x) {
  return ref_forward(agent.critic(0), th[0], x)
      .row(0)
      .cwiseMin(ref_forward(agent.critic(1), th[1], x).row(0))
      .transpose();
}

// Both critics' step towards y from th0, checked against the agent (and its critic loss, the
// sum of both); returns the new parameters and the gradients.
struct TwinStep {
  Vd th1[2], g[2];
};
TwinStep expect_twin_critic_step(const DdpgAgent& agent, const Vd (&th0)[2], const Batch& t,
                                 const Vd& y, double lr) {
  TwinStep out;
  double loss_sum = 0;
  for (int c = 0; c < 2; ++c) {
    auto loss = [&](const Vd& th) { return critic_mse(agent.critic(c), th, stack(t.s, t.a), y); };
    loss_sum += loss(th0[c]);
    out.g[c] = fd_grad(loss, th0[c]);
    out.th1[c] = adam_first_step(th0[c], out.g[c], lr);
    expect_params(agent.critic(c).params(), out.th1[c], out.g[c], c == 0 ? "critic 1" : "critic 2");
  }
  EXPECT_NEAR(agent.last_critic_loss(), loss_sum, 1e-5 * (1 + loss_sum));
  return out;
}

TEST(LearnerUpdate, DdpgMatchesAStepComputedByHand) {
  const auto o = tiny(Variant::kDdpg);
  DdpgAgent agent(o);
  const Batch all = store_three(agent);
  const Mlp& actor = agent.actor();
  const Mlp& critic = agent.critic();
  const Vd phi0 = actor.params().cast<double>(), theta0 = critic.params().cast<double>();
  ASSERT_TRUE(agent.update());
  util::Rng rng(o.seed, 1);
  const Batch t = drawn(all, rng);
  // y = r + gamma Q'(s', mu'(s')), the targets still the initial networks.
  const Vd y = t.r + o.gamma * ref_forward(critic, theta0, stack(t.s2, ref_forward(actor, phi0, t.s2))).row(0).transpose();
  auto critic_loss = [&](const Vd& th) { return critic_mse(critic, th, stack(t.s, t.a), y); };
  const Vd gc = fd_grad(critic_loss, theta0);
  const Vd theta1 = adam_first_step(theta0, gc, o.critic_lr);
  // The actor step through the critic just updated.
  auto actor_loss = [&](const Vd& ph) {
    return -ref_forward(critic, theta1, stack(t.s, ref_forward(actor, ph, t.s))).mean();
  };
  const Vd ga = fd_grad(actor_loss, phi0);
  const Vd phi1 = adam_first_step(phi0, ga, o.actor_lr);
  // Adam's first step sees only the signs; the losses carry the magnitudes.
  EXPECT_NEAR(agent.last_critic_loss(), critic_loss(theta0), 1e-5 * (1 + critic_loss(theta0)));
  EXPECT_NEAR(agent.last_actor_loss(), actor_loss(phi0), 1e-5);
  expect_params(agent.critic().params(), theta1, gc, "critic");
  expect_params(agent.actor().params(), phi1, ga, "actor");
  const double tau = o.tau;
  expect_params(agent.target_critic().params(), tau * theta1 + (1 - tau) * theta0, gc, "target critic");
  expect_params(agent.target_actor().params(), tau * phi1 + (1 - tau) * phi0, ga, "target actor");
}

TEST(LearnerUpdate, Td3MatchesAStepComputedByHand) {
  const auto o = tiny(Variant::kTd3);
  DdpgAgent agent(o);
  const Batch all = store_three(agent);
  const Mlp& actor = agent.actor();
  const Vd phi0 = actor.params().cast<double>();
  const Vd th0[2] = {agent.critic(0).params().cast<double>(), agent.critic(1).params().cast<double>()};
  ASSERT_TRUE(agent.update());
  // The update stream: the replay indices, then the smoothing noise of each action entry
  // (column by column).
  util::Rng rng(o.seed, 1);
  const Batch t = drawn(all, rng);
  Md a2 = ref_forward(actor, phi0, t.s2);
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 2; ++i) {
      const double n = std::clamp(o.target_noise_std * rng.normal(), -double(o.target_noise_clip),
                                  double(o.target_noise_clip));
      a2(i, j) = std::clamp(a2(i, j) + n, -1.0, 1.0);
    }
  const Vd y = t.r + o.gamma * twin_min(agent, th0, stack(t.s2, a2));
  const TwinStep step = expect_twin_critic_step(agent, th0, t, y, o.critic_lr);
  // policy_delay = 1: the actor steps on the first critic.
  auto actor_loss = [&](const Vd& ph) {
    return -ref_forward(agent.critic(0), step.th1[0], stack(t.s, ref_forward(actor, ph, t.s))).mean();
  };
  const Vd ga = fd_grad(actor_loss, phi0);
  expect_params(agent.actor().params(), adam_first_step(phi0, ga, o.actor_lr), ga, "actor");
  EXPECT_NEAR(agent.last_actor_loss(), actor_loss(phi0), 1e-5);
}

// SAC's sample in double: means m and raw r; l = -5 + 3.5 (tanh r + 1); u = m + e^l eps;
// a = tanh u; log pi = log N(u; m, e^l) - sum log(1 - a^2 + 1e-6). One column per sample.
struct RefSample {
  Md a;
  Vd logp;
};
RefSample ref_sample(const Md& out, const Md& eps) {
  const Eigen::Index n = eps.rows();
  RefSample r{Md(n, eps.cols()), Vd::Zero(eps.cols())};
  for (Eigen::Index j = 0; j < eps.cols(); ++j)
    for (Eigen::Index i = 0; i < n; ++i) {
      const double m = out(i, j), l = -5 + 3.5 * (std::tanh(out(n + i, j)) + 1), sd = std::exp(l);
      const double u = m + sd * eps(i, j);
      r.a(i, j) = std::tanh(u);
      r.logp[j] += -(u - m) * (u - m) / (2 * sd * sd) - std::log(sd) - 0.5 * std::log(2 * M_PI) -
                   std::log(1 - r.a(i, j) * r.a(i, j) + 1e-6);
    }
  return r;
}

TEST(LearnerUpdate, SacMatchesAStepComputedByHand) {
  auto o = tiny(Variant::kSac);
  o.init_alpha = 0.3;
  o.alpha_lr = 5e-3;
  DdpgAgent agent(o);
  const Batch all = store_three(agent);
  const Mlp& actor = agent.actor();
  ASSERT_EQ(actor.out_dim(), 4);  // two means, two raw log standard deviations
  const Vd phi0 = actor.params().cast<double>();
  const Vd th0[2] = {agent.critic(0).params().cast<double>(), agent.critic(1).params().cast<double>()};
  const double alpha0 = agent.alpha();
  EXPECT_NEAR(alpha0, 0.3, 1e-7);
  ASSERT_TRUE(agent.update());
  // The update stream: the replay indices, the noise of a' ~ pi(s'), the noise of a ~ pi(s)
  // (each column by column).
  util::Rng rng(o.seed, 1);
  const Batch t = drawn(all, rng);
  Md eps_next(2, 3), eps(2, 3);
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 2; ++i) eps_next(i, j) = rng.normal();
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 2; ++i) eps(i, j) = rng.normal();
  const auto next = ref_sample(ref_forward(actor, phi0, t.s2), eps_next);
  const Vd y = t.r + o.gamma * (twin_min(agent, th0, stack(t.s2, next.a)) - alpha0 * next.logp);
  const TwinStep step = expect_twin_critic_step(agent, th0, t, y, o.critic_lr);
  // Soft update of the target critics; SAC has no target actor to move.
  for (int c = 0; c < 2; ++c)
    expect_params(agent.target_critic(c).params(), o.tau * step.th1[c] + (1 - o.tau) * th0[c],
                  step.g[c], "target critic");
  // Actor: mean_j (alpha log pi(a_j|s_j) - min_c Q_c(s_j, a_j)) by the updated critics, eps
  // held fixed; the lesser critic of each sample.
  auto actor_loss = [&](const Vd& ph) {
    const auto smp = ref_sample(ref_forward(actor, ph, t.s), eps);
    return (alpha0 * smp.logp - twin_min(agent, step.th1, stack(t.s, smp.a))).mean();
  };
  const Vd ga = fd_grad(actor_loss, phi0);
  expect_params(agent.actor().params(), adam_first_step(phi0, ga, o.actor_lr), ga, "actor");
  EXPECT_EQ((agent.target_actor().params().cast<double>() - phi0).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_NEAR(agent.last_actor_loss(), actor_loss(phi0), 1e-5);
  // log alpha steps on -(mean log pi + H), H = -action_dim = -2, with the actor step's log pi
  // (Stable-Baselines3's form).
  const double logp = ref_sample(ref_forward(actor, phi0, t.s), eps).logp.mean();
  const double g_alpha = -(logp - 2.0);
  const double log_alpha1 = std::log(alpha0) - o.alpha_lr * g_alpha / (std::abs(g_alpha) + 1e-8);
  EXPECT_NEAR(std::log(agent.alpha()), log_alpha1, 1e-6);
}

// The density of a = tanh(u), u ~ N(m, s^2), on (-1, 1) integrates to 1: sac_sample's log pi
// at a (found by inverting the squash for the noise) against the change of variables.
TEST(SacSample, LogDensityIsTheSquashedGaussiansAndIntegratesToOne) {
  Matrix out(2, 1);
  out << 0.4f, -0.3f;  // mean 0.4, raw log std -0.3
  const double l = -5 + 3.5 * (std::tanh(-0.3) + 1), sd = std::exp(l);
  double integral = 0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const double a = -1 + (k + 0.5) * 2.0 / n;
    const double u = std::atanh(a);
    Matrix eps(1, 1), act(1, 1), logp(1, 1);
    eps(0, 0) = static_cast<float>((u - 0.4) / sd);
    sac_sample(out, eps, act, logp);
    const double exact = -0.5 * std::pow((u - 0.4) / sd, 2) - std::log(sd) - 0.5 * std::log(2 * M_PI) -
                         std::log(1 - a * a);
    if (std::abs(a) < 0.9) {
      EXPECT_NEAR(act(0, 0), a, 2e-5);
      EXPECT_NEAR(logp(0, 0), exact, 2e-3) << "a = " << a;
    }
    // Where the density is not negligible (|a| < 0.9 holds all of it for this mean and
    // spread), sac_sample's own log pi is integrated.
    if (std::abs(a) < 0.9) integral += std::exp(logp(0, 0)) * 2.0 / n;
  }
  EXPECT_NEAR(integral, 1.0, 1e-3);
}

TEST(SacSample, BackwardMatchesFiniteDifferences) {
  util::Rng rng(5);
  const Index n = 3, b = 4;
  Matrix out(2 * n, b), eps(n, b), wa(n, b), wl(1, b);
  for (Index i = 0; i < out.size(); ++i) out.data()[i] = static_cast<float>(0.7 * rng.normal());
  for (Index i = 0; i < eps.size(); ++i) eps.data()[i] = static_cast<float>(rng.normal());
  for (Index i = 0; i < wa.size(); ++i) wa.data()[i] = static_cast<float>(rng.normal());
  for (Index i = 0; i < wl.size(); ++i) wl.data()[i] = static_cast<float>(rng.normal());
  // L = sum wa . a + sum wl log pi.
  auto loss = [&](const Vd& p) {
    double s = 0;
    for (Index j = 0; j < b; ++j) {
      Md o(2 * n, 1);
      for (Index i = 0; i < 2 * n; ++i) o(i, 0) = p[j * 2 * n + i];
      const auto smp = ref_sample(o, eps.col(j).cast<double>());
      s += wa.col(j).cast<double>().dot(smp.a.col(0)) + wl(0, j) * smp.logp[0];
    }
    return s;
  };
  const Vd p = Eigen::Map<const Vector>(out.data(), out.size()).cast<double>();
  const Vd g_num = fd_grad(loss, p);
  EXPECT_GT(g_num.norm(), 1e-3);
  Matrix a(n, b), logp(1, b), dout(2 * n, b);
  sac_sample(out, eps, a, logp);
  sac_sample_backward(out, eps, a, wa, wl, dout);
  const Vd g = Eigen::Map<const Vector>(dout.data(), dout.size()).cast<double>();
  EXPECT_LT((g - g_num).norm() / g_num.norm(), 1e-3);
}

// The deterministic action of SAC's actor is tanh of its means; of DDPG's, its output.
TEST(SacSample, DeterministicActionIsTanhOfTheMeans) {
  DdpgAgent sac(tiny(Variant::kSac)), ddpg(tiny(Variant::kDdpg));
  const float s[2] = {0.2f, -0.5f};
  float a[2], b[2];
  sac.act(s, a);
  MlpWorkspace ws(sac.actor(), 1);
  const Matrix& y = forward(sac.actor(), ws, Eigen::Map<const Matrix>(s, 2, 1));
  EXPECT_FLOAT_EQ(a[0], std::tanh(y(0, 0)));
  EXPECT_FLOAT_EQ(a[1], std::tanh(y(1, 0)));
  EXPECT_EQ(action_dim_of(sac.actor()), 2);
  ddpg.act(s, b);
  MlpWorkspace wd(ddpg.actor(), 1);
  const Matrix& yd = forward(ddpg.actor(), wd, Eigen::Map<const Matrix>(s, 2, 1));
  EXPECT_EQ(b[0], yd(0, 0));
  EXPECT_EQ(action_dim_of(ddpg.actor()), 2);
}

}  // namespace
}  // namespace tdctm::ddpg
