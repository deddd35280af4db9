// SAC's update (Haarnoja et al. 2018, "Soft Actor-Critic Algorithms and Applications": twin
// critics, a squashed Gaussian actor, automatic entropy tuning), written as CleanRL's
// sac_continuous_action.py does it, on the agent shared with DDPG and TD3 (agent.hpp).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#include <algorithm>
#include <cmath>

#include "ddpg/agent.hpp"

namespace tdctm::ddpg {

namespace {
constexpr float kHalfLog2Pi = 0.918938533204672742f;
constexpr float kLogStdHalfSpan = 0.5f * (kSacLogStdMax - kSacLogStdMin);
}  // namespace

void sac_sample(const ConstMatrixRef& out, const ConstMatrixRef& eps, MatrixRef a, MatrixRef logp) {
  const Index n = eps.rows();
  for (Index j = 0; j < eps.cols(); ++j) {
    float lp = 0;
    for (Index i = 0; i < n; ++i) {
      const float l = kSacLogStdMin + kLogStdHalfSpan * (std::tanh(out(n + i, j)) + 1.0f);
      const float e = eps(i, j);
      const float t = std::tanh(out(i, j) + std::exp(l) * e);
      a(i, j) = t;
      lp += -0.5f * e * e - l - kHalfLog2Pi - std::log(1.0f - t * t + kSacSquashEps);
    }
    logp(0, j) = lp;
  }
}

void sac_sample_backward(const ConstMatrixRef& out, const ConstMatrixRef& eps,
                         const ConstMatrixRef& a, const ConstMatrixRef& da,
                         const ConstMatrixRef& dlogp, MatrixRef dout) {
  const Index n = eps.rows();
  for (Index j = 0; j < eps.cols(); ++j) {
    const float gl = dlogp(0, j);
    for (Index i = 0; i < n; ++i) {
      // u = m + exp(l) eps, a = tanh(u): da/du = 1 - a^2; d log pi / du = 2 a (1 - a^2) /
      // (1 - a^2 + eps_s) (the squash term); d log pi / dl = -1 (eps held fixed).
      const float t = a(i, j), g = 1.0f - t * t;
      const float du = da(i, j) * g + gl * 2.0f * t * g / (g + kSacSquashEps);
      const float th = std::tanh(out(n + i, j));
      const float l = kSacLogStdMin + kLogStdHalfSpan * (th + 1.0f);
      dout(i, j) = du;
      dout(n + i, j) = (du * std::exp(l) * eps(i, j) - gl) * kLogStdHalfSpan * (1.0f - th * th);
    }
  }
}

// The draws of one update from the update stream, in order: the batch's replay indices, the
// noise of a' ~ pi(s') (column by column), the noise of a ~ pi(s).
bool DdpgAgent::update_sac() {
  const Index s_dim = state_dim_, a_dim = action_dim_;
  replay_.sample(rng_, critic_in_.topRows(s_dim), critic_in_.bottomRows(a_dim), rewards_,
                 target_in_.topRows(s_dim), dones_);
  const float alpha = std::exp(log_alpha_[0]);
  auto draw_noise = [&] {
    for (Index j = 0; j < eps_.cols(); ++j)
      for (Index i = 0; i < a_dim; ++i) eps_(i, j) = static_cast<float>(rng_.normal());
  };

  // Targets: a' ~ pi(s') from the current actor, y = r + gamma (1 - done) (min Q'(s', a') -
  // alpha log pi(a'|s')).
  const Matrix& out_next = forward(actor_, target_actor_ws_, target_in_.topRows(s_dim));
  draw_noise();
  sac_sample(out_next, eps_, target_in_.bottomRows(a_dim), logp_);
  const Matrix& q1_next = forward(target_critics_[0], target_critic_ws_[0], target_in_);
  const Matrix& q2_next = forward(target_critics_[1], target_critic_ws_[1], target_in_);
  y_.array() = rewards_.array() + options_.gamma * (1.0f - dones_.array()) *
                                      (q1_next.array().min(q2_next.array()) - alpha * logp_.array());
  float critic_loss = 0.0f;
  for (int i = 0; i < 2; ++i) {
    critic_loss += critic_loss_and_grad(critics_[i], critic_ws_[i], critic_in_, y_, dq_);
    critic_opts_[i].step(critics_[i].params(), critic_ws_[i].grads());
  }
  last_critic_loss_ = critic_loss;
  ++updates_;

  // Actor: L = mean(alpha log pi(a|s) - min_i Q_i(s, a)), a = tanh(m + sigma eps) by the
  // (just updated) critics; the gradient of the minimum flows through the lesser critic of
  // each sample (ties: the first).
  const Matrix& out = forward(actor_, actor_ws_, critic_in_.topRows(s_dim));
  draw_noise();
  sac_sample(out, eps_, a_pi_, logp_);
  critic_in_.bottomRows(a_dim) = a_pi_;
  const Matrix& q1 = forward(critics_[0], critic_ws_[0], critic_in_);
  const Matrix& q2 = forward(critics_[1], critic_ws_[1], critic_in_);
  const Index b = critic_in_.cols();
  const float inv_b = 1.0f / static_cast<float>(b);
  double loss = 0;
  for (Index j = 0; j < b; ++j) {
    const bool first = q1(0, j) <= q2(0, j);
    dq_(0, j) = first ? -inv_b : 0.0f;
    dq2_(0, j) = first ? 0.0f : -inv_b;
    loss += alpha * logp_(0, j) - std::min(q1(0, j), q2(0, j));
  }
  backward(critics_[0], critic_ws_[0], dq_, BackwardRequest{false, s_dim, a_dim});
  backward(critics_[1], critic_ws_[1], dq2_, BackwardRequest{false, s_dim, a_dim});
  da_ = critic_ws_[0].input_grad().bottomRows(a_dim) + critic_ws_[1].input_grad().bottomRows(a_dim);
  dq_.setConstant(alpha * inv_b);  // dL / dlog pi
  sac_sample_backward(out, eps_, a_pi_, da_, dq_, dout_);
  backward(actor_, actor_ws_, dout_, BackwardRequest{true, 0, 0});
  actor_opt_.step(actor_.params(), actor_ws_.grads());
  last_actor_loss_ = static_cast<float>(loss / static_cast<double>(b));
  ++actor_updates_;

  // Temperature: J(log alpha) = -mean(log alpha (log pi + H)), with this step's log pi.
  if (options_.alpha_lr > 0) {
    const double h = std::isnan(options_.target_entropy) ? -static_cast<double>(a_dim)
                                                         : options_.target_entropy;
    Eigen::Matrix<float, 1, 1> g;
    g(0) = static_cast<float>(-(logp_.mean() + h));
    alpha_opt_.step(log_alpha_, g);
  }
  for (int i = 0; i < 2; ++i) target_critics_[i].soft_update_from(critics_[i], options_.tau);
  return true;
}

}  // namespace tdctm::ddpg
