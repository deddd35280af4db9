#include "ddpg/replay.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace tdctm::ddpg {

namespace {
// Prefetches the cache lines of n floats from p.
void prefetch(const float* p, Index n) {
  const char* c = reinterpret_cast<const char*>(p);
  const char* end = reinterpret_cast<const char*>(p + n);
  for (; c < end; c += 64) __builtin_prefetch(c);
  __builtin_prefetch(end - 1);
}
}  // namespace

ReplayBatch::ReplayBatch(Index state_dim, Index action_dim, Index batch_size)
    : states(Matrix::Zero(state_dim, batch_size)),
      actions(Matrix::Zero(action_dim, batch_size)),
      rewards(Matrix::Zero(1, batch_size)),
      next_states(Matrix::Zero(state_dim, batch_size)),
      dones(Matrix::Zero(1, batch_size)) {}

ReplayBuffer::ReplayBuffer(Index state_dim, Index action_dim, Index capacity) {
  if (state_dim <= 0 || action_dim <= 0 || capacity <= 0)
    throw std::invalid_argument("ReplayBuffer: state_dim, action_dim and capacity must be > 0");
  states_ = Matrix::Zero(state_dim, capacity);
  actions_ = Matrix::Zero(action_dim, capacity);
  rewards_ = Matrix::Zero(1, capacity);
  next_states_ = Matrix::Zero(state_dim, capacity);
  dones_ = Matrix::Zero(1, capacity);
}

void ReplayBuffer::store(const float* state, const float* action, float reward,
                         const float* next_state, bool done) {
  store(state, action, reward, next_state, done ? 1.0f : 0.0f);
}

void ReplayBuffer::store(const float* state, const float* action, float reward,
                         const float* next_state, float done) {
  const Index i = position_;
  states_.col(i) = Eigen::Map<const Vector>(state, state_dim());
  actions_.col(i) = Eigen::Map<const Vector>(action, action_dim());
  rewards_(0, i) = reward;
  next_states_.col(i) = Eigen::Map<const Vector>(next_state, state_dim());
  dones_(0, i) = done;
  position_ = (position_ + 1) % capacity();
  if (size_ < capacity()) ++size_;
}

void ReplayBuffer::sample(util::Rng& rng, MatrixRef states, MatrixRef actions, MatrixRef rewards,
                          MatrixRef next_states, MatrixRef dones) const {
  const Index n = states.cols();
  if (size_ == 0) throw std::logic_error("ReplayBuffer::sample: buffer is empty");
  if (states.rows() != state_dim() || next_states.rows() != state_dim() ||
      actions.rows() != action_dim() || rewards.rows() != 1 || dones.rows() != 1 ||
      actions.cols() != n || rewards.cols() != n || next_states.cols() != n || dones.cols() != n)
    throw std::invalid_argument("ReplayBuffer::sample: output shapes do not match");
  // Draw a group of indices and prefetch their columns before copying: the columns are random
  // rows of a large buffer, so each is a cache miss; in groups the misses overlap.
  constexpr Index kGroup = 16;
  Index idx[kGroup];
  for (Index j0 = 0; j0 < n; j0 += kGroup) {
    const Index count = std::min(kGroup, n - j0);
    for (Index c = 0; c < count; ++c) {
      idx[c] = static_cast<Index>(rng.below(static_cast<std::uint64_t>(size_)));
      prefetch(states_.col(idx[c]).data(), state_dim());
      prefetch(next_states_.col(idx[c]).data(), state_dim());
      prefetch(actions_.col(idx[c]).data(), action_dim());
      prefetch(rewards_.data() + idx[c], 1);
      prefetch(dones_.data() + idx[c], 1);
    }
    for (Index c = 0; c < count; ++c) {
      const Index i = idx[c], j = j0 + c;
      states.col(j) = states_.col(i);
      actions.col(j) = actions_.col(i);
      rewards(0, j) = rewards_(0, i);
      next_states.col(j) = next_states_.col(i);
      dones(0, j) = dones_(0, i);
    }
  }
}

void ReplayBuffer::sample(util::Rng& rng, ReplayBatch& batch) const {
  sample(rng, batch.states, batch.actions, batch.rewards, batch.next_states, batch.dones);
}

void ReplayBuffer::clear() {
  size_ = 0;
  position_ = 0;
}

void ReplayBuffer::restore_fill(Index size, Index position) {
  if (size < 0 || size > capacity() || position < 0 || position >= capacity() ||
      (size < capacity() && position != size))
    throw std::invalid_argument("ReplayBuffer::restore_fill: size " + std::to_string(size) +
                                " / position " + std::to_string(position) +
                                " inconsistent with capacity " + std::to_string(capacity()));
  size_ = size;
  position_ = position;
}

}  // namespace tdctm::ddpg
