// A small float32 neural-network module for DDPG/TD3: dense layers, ReLU/tanh/identity, an MLP
// with forward and backward passes on whole batches, MSE loss, Adam, soft update.
//
// Why hand-written instead of a general autograd library: the networks are tiny (two hidden
// layers of 200) and their shapes are fixed for a whole training run. A general library spends
// more time building graphs, dispatching and allocating than computing at this size; here a
// training step is a fixed sequence of matrix products on buffers allocated once.
//
// Conventions: every matrix is column-major with one column per sample, so a layer is
// Y = act(W X + b) with W (out x in), X (in x batch). All buffers that a pass needs live in an
// MlpWorkspace that is built once for a fixed batch size (the model / workspace split: an Mlp
// holds only parameters; gradients and activations are in the workspace). forward(), backward(),
// Adam::step() and soft updates allocate nothing.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "tdctm/util/rng.hpp"

namespace tdctm::ddpg {

using Index = Eigen::Index;
using Matrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor>;
using Vector = Eigen::VectorXf;
// Read-only input of a pass: a Matrix, a Map, or a block with unit inner stride such as
// m.topRows(k). Anything else would be copied into a temporary, so pass only such views.
using ConstMatrixRef = Eigen::Ref<const Matrix>;
using MatrixRef = Eigen::Ref<Matrix>;

enum class Activation { kIdentity, kRelu, kTanh };
const char* to_string(Activation a);

// Per-thread packing buffers for the matrix products (Eigen's GEMM kernels with blocking buffers
// that are allocated once here instead of on every product, as Eigen's own product does for
// dynamic sizes). One scratch may be shared by several workspaces that are used one after the
// other on the same thread (an agent shares one across all its networks, which also keeps the
// packing buffers warm in cache). Not for concurrent use by two callers.
class GemmScratch {
 public:
  // threads: number of thread slots; 0 means every processor when built with OpenMP, else 1.
  explicit GemmScratch(int threads = 0);
  // Makes room for products of up to `floats_per_thread` packed floats per thread. Allocates;
  // called when workspaces are built, never during a pass.
  void reserve(Index floats_per_thread);
  int slots() const { return slots_; }
  // Threads a product will use now: min(Eigen::nbThreads(), slots()), and 1 inside a parallel
  // region. Eigen::setNbThreads() therefore steers the networks too.
  int active_threads() const;
  float* block(int slot) { return buffers_.data() + static_cast<Index>(slot) * per_slot_; }
  Index floats_per_thread() const { return per_slot_; }

 private:
  int slots_ = 1;
  Index per_slot_ = 0;
  std::vector<float, Eigen::aligned_allocator<float>> buffers_;
};

// Packed floats per thread that gemm_accumulate(m, n, k, ...) may need (an upper bound).
Index gemm_scratch_floats(Index m, Index n, Index k);

// C (m x n, leading dimension ldc) += op(A) * op(B), op(A) m x k, op(B) k x n; A and B are
// column-major with leading dimensions lda, ldb (op(X) = X^T if trans_x). Large products split
// the columns of C over scratch.active_threads() threads, at fixed boundaries independent of
// the thread count, so the result is bit-for-bit the same for any number of threads.
void gemm_accumulate(Index m, Index n, Index k, const float* a, Index lda, bool trans_a,
                     const float* b, Index ldb, bool trans_b, float* c, Index ldc,
                     GemmScratch& scratch);

// Parameters of a multilayer perceptron, all in one flat vector (layer by layer: W column-major,
// then b), so that Adam, soft update, copy and serialisation are single loops.
class Mlp {
 public:
  // sizes = {in, hidden..., out}; one activation per layer (sizes.size() - 1 of them).
  // Parameters start at zero; call init_uniform_fan_in().
  Mlp(std::vector<Index> sizes, std::vector<Activation> activations);

  // PyTorch's default nn.Linear init: W and b uniform in +-1/sqrt(fan_in), drawn layer by layer
  // (W in storage order, then b) from rng. last_bound > 0 draws the last layer uniform in
  // +-last_bound instead (DDPG's 3e-3, Lillicrap et al. 2016), with the same draws.
  void init_uniform_fan_in(util::Rng& rng, double last_bound = 0);

  int num_layers() const { return static_cast<int>(activations_.size()); }
  Index in_dim() const { return sizes_.front(); }
  Index out_dim() const { return sizes_.back(); }
  Index layer_in(int l) const { return sizes_[l]; }
  Index layer_out(int l) const { return sizes_[l + 1]; }
  Activation activation(int l) const { return activations_[l]; }
  const std::vector<Index>& sizes() const { return sizes_; }
  const std::vector<Activation>& activations() const { return activations_; }

  Index num_params() const { return params_.size(); }
  Vector& params() { return params_; }
  const Vector& params() const { return params_; }
  Index weight_offset(int l) const { return offsets_[l]; }
  Index bias_offset(int l) const { return offsets_[l] + layer_out(l) * layer_in(l); }
  Eigen::Map<Matrix> weight(int l);
  Eigen::Map<const Matrix> weight(int l) const;
  Eigen::Map<Vector> bias(int l);
  Eigen::Map<const Vector> bias(int l) const;

  bool same_shape(const Mlp& other) const;
  // Parameters := src's (same shape required).
  void copy_from(const Mlp& src);
  // Polyak averaging: this = tau * src + (1 - tau) * this.
  void soft_update_from(const Mlp& src, float tau);

  // Floating-point operations (2 per multiply-add) of the matrix products of one forward pass,
  // and of one backward pass (parameter gradients if param_grads; the gradient of input_rows
  // input rows), for a batch. Element-wise work is not counted.
  double forward_flops(Index batch) const;
  double backward_flops(Index batch, bool param_grads, Index input_rows) const;

 private:
  std::vector<Index> sizes_;
  std::vector<Activation> activations_;
  std::vector<Index> offsets_;
  Vector params_;
};

// What backward() computes.
struct BackwardRequest {
  // Gradient of the loss with respect to every parameter, into MlpWorkspace::grads().
  bool param_grads = true;
  // Gradient with respect to input rows [input_row_begin, input_row_begin + input_rows), into
  // the same rows of MlpWorkspace::input_grad(); 0 rows: none. (The actor loss needs only the
  // action rows of the critic's input.)
  Index input_row_begin = 0;
  Index input_rows = 0;
};

// Activations, deltas and gradients of one Mlp shape for a fixed batch size.
class MlpWorkspace {
 public:
  // Allocates everything a pass of `net` on `batch` samples needs. A null scratch gets a private
  // one; pass a shared one to reuse packing buffers across networks.
  MlpWorkspace(const Mlp& net, Index batch, std::shared_ptr<GemmScratch> scratch = nullptr);

  Index batch() const { return batch_; }
  const Matrix& output() const { return outputs_.back(); }
  const Matrix& layer_output(int l) const { return outputs_[l]; }
  // dL/dx of the last backward() (in_dim x batch; only the requested rows are written).
  const Matrix& input_grad() const { return input_grad_; }
  // dL/dparams of the last backward() with param_grads, laid out like Mlp::params().
  const Vector& grads() const { return grads_; }
  Vector& grads() { return grads_; }
  Eigen::Map<const Matrix> weight_grad(int l) const;
  Eigen::Map<const Vector> bias_grad(int l) const;
  GemmScratch& scratch() { return *scratch_; }

 private:
  friend const Matrix& forward(const Mlp&, MlpWorkspace&, const ConstMatrixRef&);
  friend void backward(const Mlp&, MlpWorkspace&, const ConstMatrixRef&, const BackwardRequest&);

  std::vector<Index> sizes_;  // shape it was built for, checked on use
  Index batch_;
  std::shared_ptr<GemmScratch> scratch_;
  std::vector<Matrix> outputs_;  // post-activation output of each layer
  std::vector<Matrix> deltas_;   // dL/d(pre-activation) of each layer
  Matrix input_grad_;
  Vector grads_;
  // The input of the last forward pass, kept by address for backward (no copy).
  const float* input_ = nullptr;
  Index input_stride_ = 0;
};

// Forward pass of net on x (net.in_dim() x ws.batch()). Keeps the layer outputs and the address
// of x in ws for backward(): x must stay alive and unchanged until then, so pass a Matrix, Map or
// block, not an expression that Eigen would evaluate into a temporary. Returns ws.output().
const Matrix& forward(const Mlp& net, MlpWorkspace& ws, const ConstMatrixRef& x);

// Back-propagates dL/dy (net.out_dim() x ws.batch()) through the last forward pass in ws.
void backward(const Mlp& net, MlpWorkspace& ws, const ConstMatrixRef& dy,
              const BackwardRequest& request = {});

// Mean squared error over all entries, L = mean((pred - target)^2); writes dL/dpred into grad
// (same shape as pred). Returns L.
float mse_loss(const ConstMatrixRef& pred, const ConstMatrixRef& target, MatrixRef grad);

// Hyperparameters in double so that 1 - beta and beta^t are exact to float precision (a float
// 0.999 would make 1 - beta2 off by 1.3e-5 relative).
struct AdamOptions {
  double learning_rate = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double epsilon = 1e-8;
};

// Adam (Kingma & Ba) with bias correction, in PyTorch's form:
//   m = b1 m + (1 - b1) g,  v = b2 v + (1 - b2) g^2,  t += 1,
//   p -= lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps).
class Adam {
 public:
  Adam(Index num_params, AdamOptions options = {});
  // One step on params with gradient grads (both num_params() long).
  void step(Eigen::Ref<Vector> params, const Eigen::Ref<const Vector>& grads);

  Index num_params() const { return m_.size(); }
  const AdamOptions& options() const { return options_; }
  void set_learning_rate(double lr) { options_.learning_rate = lr; }
  std::int64_t step_count() const { return step_count_; }
  // Moments and step count, for saving and restoring the optimiser.
  Vector& first_moment() { return m_; }
  Vector& second_moment() { return v_; }
  const Vector& first_moment() const { return m_; }
  const Vector& second_moment() const { return v_; }
  void set_step_count(std::int64_t t) { step_count_ = t; }

 private:
  AdamOptions options_;
  Vector m_;
  Vector v_;
  std::int64_t step_count_ = 0;
};

}  // namespace tdctm::ddpg
