// Replay buffer of fixed capacity for off-policy training: transitions (s, a, r, s', done) as
// float columns of preallocated column-major matrices, overwritten oldest-first once full, and
// sampled uniformly into preallocated batch matrices.
#pragma once

#include <Eigen/Core>

#include "ddpg/nn.hpp"
#include "tdctm/util/rng.hpp"

namespace tdctm::ddpg {

// Preallocated destination of ReplayBuffer::sample(): one column per sampled transition.
struct ReplayBatch {
  ReplayBatch(Index state_dim, Index action_dim, Index batch_size);
  Matrix states;       // state_dim x batch
  Matrix actions;      // action_dim x batch
  Matrix rewards;      // 1 x batch
  Matrix next_states;  // state_dim x batch
  Matrix dones;        // 1 x batch, 1 for a true terminal, 0 for a one-step bootstrap
};

class ReplayBuffer {
 public:
  // Allocates (state_dim + action_dim + 1 + state_dim + 1) x capacity floats up front.
  ReplayBuffer(Index state_dim, Index action_dim, Index capacity = 125000);

  // Appends one transition (copies state_dim / action_dim floats); once full, overwrites the
  // oldest. done: s' is a true terminal (not a time-limit truncation).
  void store(const float* state, const float* action, float reward, const float* next_state,
             bool done);
  // The same with the done column given as a number in [0, 1]: the target bootstraps with
  // gamma (1 - done) Q'(s', mu'(s')).
  void store(const float* state, const float* action, float reward, const float* next_state,
             float done);

  // Draws out.cols() indices uniformly from the stored transitions (with replacement, by
  // rng.below(size())) and copies those columns into the outputs, whose column counts must
  // agree. Outputs may be blocks of larger matrices (e.g. the top rows of a critic input).
  // Requires size() > 0. Allocates nothing.
  void sample(util::Rng& rng, MatrixRef states, MatrixRef actions, MatrixRef rewards,
              MatrixRef next_states, MatrixRef dones) const;
  void sample(util::Rng& rng, ReplayBatch& batch) const;

  Index state_dim() const { return states_.rows(); }
  Index action_dim() const { return actions_.rows(); }
  Index capacity() const { return states_.cols(); }
  Index size() const { return size_; }
  // Column the next store() writes.
  Index position() const { return position_; }
  bool full() const { return size_ == capacity(); }
  void clear();

  // Storage, column i = transition i (valid for i < size()); for checkpoints and tests.
  const Matrix& states() const { return states_; }
  const Matrix& actions() const { return actions_; }
  const Matrix& rewards() const { return rewards_; }
  const Matrix& next_states() const { return next_states_; }
  const Matrix& dones() const { return dones_; }
  Matrix& mutable_states() { return states_; }
  Matrix& mutable_actions() { return actions_; }
  Matrix& mutable_rewards() { return rewards_; }
  Matrix& mutable_next_states() { return next_states_; }
  Matrix& mutable_dones() { return dones_; }
  // Sets the fill level and write position after the storage was restored from a checkpoint.
  void restore_fill(Index size, Index position);

 private:
  Matrix states_;
  Matrix actions_;
  Matrix rewards_;
  Matrix next_states_;
  Matrix dones_;
  Index size_ = 0;
  Index position_ = 0;
};

}  // namespace tdctm::ddpg
