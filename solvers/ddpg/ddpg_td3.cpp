// DDPG's update (Lillicrap et al. 2016; the paper's Algorithm 1) and TD3's (Fujimoto et al.
// 2018: twin critics, target policy smoothing, delayed actor and targets), which extends it,
// on the agent shared with SAC (agent.hpp; SAC's update is sac.cpp).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif

#include <algorithm>
#include <stdexcept>

#include "ddpg/agent.hpp"

namespace tdctm::ddpg {

float actor_loss_and_grad(const Mlp& actor, MlpWorkspace& actor_ws, const Mlp& critic,
                          MlpWorkspace& critic_ws, MatrixRef critic_in, Matrix& dq) {
  const Index s_dim = actor.in_dim(), a_dim = actor.out_dim();
  if (critic_in.rows() != s_dim + a_dim || critic.in_dim() != s_dim + a_dim)
    throw std::invalid_argument("actor_loss_and_grad: critic input is not [state; action]");
  const Matrix& mu = forward(actor, actor_ws, critic_in.topRows(s_dim));
  critic_in.bottomRows(a_dim) = mu;
  const Matrix& q = forward(critic, critic_ws, critic_in);
  const float loss = -q.mean();
  dq.setConstant(-1.0f / static_cast<float>(q.cols()));
  backward(critic, critic_ws, dq, BackwardRequest{false, s_dim, a_dim});
  backward(actor, actor_ws, critic_ws.input_grad().bottomRows(a_dim), BackwardRequest{true, 0, 0});
  return loss;
}

void smooth_target_actions(const Matrix& a_next, const std::vector<float>& noise_scale,
                           float sigma, float clip, util::Rng& rng, MatrixRef out) {
  // The smoothing noise follows the per-output exploration scale, as the exploration does: a
  // pitch explored with 0.25 x the noise is smoothed with 0.25 x the noise and clip too.
  for (Index j = 0; j < out.cols(); ++j)
    for (Index i = 0; i < out.rows(); ++i) {
      const float scale = i < static_cast<Index>(noise_scale.size()) ? noise_scale[i] : 1.0f;
      const float noise =
          std::clamp(scale * sigma * static_cast<float>(rng.normal()), -scale * clip, scale * clip);
      out(i, j) = std::clamp(a_next(i, j) + noise, -1.0f, 1.0f);
    }
}

bool DdpgAgent::update_ddpg_td3() {
  const Index s_dim = state_dim_, a_dim = action_dim_;
  const bool td3 = options_.variant == Variant::kTd3;
  replay_.sample(rng_, critic_in_.topRows(s_dim), critic_in_.bottomRows(a_dim), rewards_,
                 target_in_.topRows(s_dim), dones_);

  // Targets: a' = mu'(s') (TD3: + clip(N(0, sigma^2), -c, c), clipped to [-1, 1]), then
  // y = r + gamma (1 - done) Q'(s', a') (TD3: the smaller of the two target critics).
  const Matrix& a_next = forward(target_actor_, target_actor_ws_, target_in_.topRows(s_dim));
  auto a_target = target_in_.bottomRows(a_dim);
  if (td3) {
    smooth_target_actions(a_next, options_.noise_scale, options_.target_noise_std,
                          options_.target_noise_clip, rng_, a_target);
  } else {
    a_target = a_next;
  }
  const float gamma = options_.gamma;
  const Matrix& q1_next = forward(target_critics_[0], target_critic_ws_[0], target_in_);
  if (td3) {
    const Matrix& q2_next = forward(target_critics_[1], target_critic_ws_[1], target_in_);
    y_.array() =
        rewards_.array() + gamma * (1.0f - dones_.array()) * q1_next.array().min(q2_next.array());
  } else {
    y_.array() = rewards_.array() + gamma * (1.0f - dones_.array()) * q1_next.array();
  }

  // Critic step(s).
  float critic_loss = 0.0f;
  for (int i = 0; i < num_critics(); ++i) {
    critic_loss += critic_loss_and_grad(critics_[i], critic_ws_[i], critic_in_, y_, dq_);
    critic_opts_[i].step(critics_[i].params(), critic_ws_[i].grads());
  }
  last_critic_loss_ = critic_loss;
  ++updates_;

  // Actor step and soft target updates (TD3: every policy_delay-th update).
  if (!td3 || updates_ % options_.policy_delay == 0) {
    last_actor_loss_ =
        actor_loss_and_grad(actor_, actor_ws_, critics_[0], critic_ws_[0], critic_in_, dq_);
    actor_opt_.step(actor_.params(), actor_ws_.grads());
    target_actor_.soft_update_from(actor_, options_.tau);
    for (int i = 0; i < num_critics(); ++i)
      target_critics_[i].soft_update_from(critics_[i], options_.tau);
    ++actor_updates_;
  }
  return true;
}

}  // namespace tdctm::ddpg
