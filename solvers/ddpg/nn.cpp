// GCC 12 reports false (maybe-)uninitialised warnings inside its own AVX-512 intrinsics when
// Eigen's packing and transposition code is inlined here: the value is _mm512_undefined_ps()
// (GCC bug 105593).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif

#include "ddpg/nn.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace tdctm::ddpg {

namespace {

namespace ei = Eigen::internal;

// Eigen's cache blocking for a product, computed as Eigen's own dense product does, but with
// packing buffers supplied by us (Eigen's dynamic-size product allocates them on every call;
// above glibc's trim threshold that is an mmap/munmap pair and page faults per product, which
// made a 200x200x256 product 4-5x slower here).
class Blocking : public ei::level3_blocking<float, float> {
 public:
  Blocking(Index m, Index n, Index k) {
    m_mc = m;
    m_nc = n;
    m_kc = k;
    ei::computeProductBlockingSizes<float, float, 1, Index>(m_kc, m_mc, m_nc, Index(1));
  }
  void set_buffers(float* a, float* b) {
    m_blockA = a;
    m_blockB = b;
  }
};

constexpr Index kAlignFloats = 16;  // 64 bytes
Index round_up(Index n) { return (n + kAlignFloats - 1) / kAlignFloats * kAlignFloats; }

template <int LhsOrder, int RhsOrder>
void gebp(Index m, Index n, Index k, const float* a, Index lda, const float* b, Index ldb, float* c,
          Index ldc, Blocking& blocking) {
  ei::general_matrix_matrix_product<Index, float, LhsOrder, false, float, RhsOrder, false,
                                    Eigen::ColMajor, 1>::run(m, n, k, a, lda, b, ldb, c, 1, ldc,
                                                             1.0f, blocking, nullptr);
}

using ConstMap = Eigen::Map<const Matrix, Eigen::Unaligned, Eigen::OuterStride<>>;
using ConstStridedVec = Eigen::Map<const Vector, Eigen::Unaligned, Eigen::InnerStride<>>;

// C[:, 0:n] += op(A) op(B)[:, 0:n] on one thread, with the blocking of the full product.
void gemm_serial(Index m, Index n, Index k, const float* a, Index lda, bool ta, const float* b,
                 Index ldb, bool tb, float* c, Index ldc, const Blocking& full, float* buffer) {
  if (m == 0 || n == 0 || k == 0) return;
  if (n == 1 || m == 1) {
    // Matrix-vector products: Eigen's GEMV (no heap allocation for these sizes).
    if (n == 1) {
      const ConstStridedVec x(b, k, Eigen::InnerStride<>(tb ? ldb : 1));
      Eigen::Map<Vector> y(c, m);
      if (ta)
        y.noalias() += ConstMap(a, k, m, Eigen::OuterStride<>(lda)).transpose() * x;
      else
        y.noalias() += ConstMap(a, m, k, Eigen::OuterStride<>(lda)) * x;
    } else {
      const ConstStridedVec x(a, k, Eigen::InnerStride<>(ta ? 1 : lda));
      Eigen::Map<Vector, Eigen::Unaligned, Eigen::InnerStride<>> y(c, n, Eigen::InnerStride<>(ldc));
      if (tb)
        y.noalias() += ConstMap(b, n, k, Eigen::OuterStride<>(ldb)) * x;
      else
        y.noalias() += ConstMap(b, k, n, Eigen::OuterStride<>(ldb)).transpose() * x;
    }
    return;
  }
  Blocking blocking = full;
  const Index mc = std::min(m, blocking.mc());
  blocking.set_buffers(buffer, buffer + round_up(mc * blocking.kc()));
  if (!ta && !tb) gebp<Eigen::ColMajor, Eigen::ColMajor>(m, n, k, a, lda, b, ldb, c, ldc, blocking);
  if (!ta && tb) gebp<Eigen::ColMajor, Eigen::RowMajor>(m, n, k, a, lda, b, ldb, c, ldc, blocking);
  if (ta && !tb) gebp<Eigen::RowMajor, Eigen::ColMajor>(m, n, k, a, lda, b, ldb, c, ldc, blocking);
  if (ta && tb) gebp<Eigen::RowMajor, Eigen::RowMajor>(m, n, k, a, lda, b, ldb, c, ldc, blocking);
}

// Column chunks for threading: boundaries are multiples of 8 columns (a multiple of Eigen's
// register block nr), so every element of C goes through the same kernel path and summation
// order whatever the number of threads.
constexpr Index kChunkGranularity = 8;
Index chunk_begin(Index n, int chunks, int c) {
  if (c >= chunks) return n;
  return (n * c / chunks) / kChunkGranularity * kChunkGranularity;
}

// Number of threads worth using for a product of m x n x k multiply-adds.
int threads_for(const GemmScratch& scratch, Index m, Index n, Index k) {
  const int t = scratch.active_threads();
  if (t <= 1) return 1;
  if (n < 4 * kChunkGranularity || static_cast<double>(m) * n * k < 1.0e6) return 1;
  return static_cast<int>(std::min<Index>(t, n / (2 * kChunkGranularity)));
}

// Runs f(slot, col_begin, col_end) over `chunks` column chunks of [0, n), on that many threads.
template <class F>
void for_column_chunks(Index n, int chunks, F&& f) {
  if (chunks <= 1) {
    f(0, Index(0), n);
    return;
  }
#ifdef _OPENMP
#pragma omp parallel for num_threads(chunks) schedule(static, 1)
  for (int c = 0; c < chunks; ++c)
    f(omp_get_thread_num(), chunk_begin(n, chunks, c), chunk_begin(n, chunks, c + 1));
#else
  for (int c = 0; c < chunks; ++c) f(0, chunk_begin(n, chunks, c), chunk_begin(n, chunks, c + 1));
#endif
}

// y := act(y) on n contiguous floats.
void apply_activation(Activation act, float* y, Index n) {
  Eigen::Map<Eigen::ArrayXf> v(y, n);
  switch (act) {
    case Activation::kIdentity:
      break;
    case Activation::kRelu:
      v = v.max(0.0f);
      break;
    case Activation::kTanh:
      v = v.tanh();
      break;
  }
}

// d := d * act'(.) expressed through the activation's output y, on n contiguous floats:
// identity 1, ReLU [y > 0], tanh 1 - y^2.
void apply_activation_derivative(Activation act, float* d, const float* y, Index n) {
  switch (act) {
    case Activation::kIdentity:
      return;
    case Activation::kRelu: {
      using Packet = ei::packet_traits<float>::type;
      constexpr Index kSize = sizeof(Packet) / sizeof(float);
      Index i = 0;
      const Packet zero = ei::pset1<Packet>(0.0f);
      for (; i + kSize <= n; i += kSize) {
        const Packet mask = ei::pcmp_lt(zero, ei::ploadu<Packet>(y + i));
        ei::pstoreu(d + i, ei::pand(mask, ei::ploadu<Packet>(d + i)));
      }
      for (; i < n; ++i) d[i] = y[i] > 0.0f ? d[i] : 0.0f;
      return;
    }
    case Activation::kTanh: {
      Eigen::Map<Eigen::ArrayXf> dv(d, n);
      Eigen::Map<const Eigen::ArrayXf> yv(y, n);
      dv *= 1.0f - yv.square();
      return;
    }
  }
}

}  // namespace

const char* to_string(Activation a) {
  switch (a) {
    case Activation::kIdentity:
      return "identity";
    case Activation::kRelu:
      return "relu";
    case Activation::kTanh:
      return "tanh";
  }
  return "?";
}

// ---------------------------------------------------------------------------------------------
// GEMM

GemmScratch::GemmScratch(int threads) {
#ifdef _OPENMP
  slots_ = threads > 0 ? threads : std::max(1, omp_get_num_procs());
#else
  slots_ = 1;
  (void)threads;
#endif
}

void GemmScratch::reserve(Index floats_per_thread) {
  if (floats_per_thread <= per_slot_) return;
  per_slot_ = round_up(floats_per_thread);
  buffers_.assign(static_cast<std::size_t>(per_slot_ * slots_), 0.0f);
}

int GemmScratch::active_threads() const {
#ifdef _OPENMP
  if (omp_in_parallel()) return 1;
  return std::max(1, std::min(Eigen::nbThreads(), slots_));
#else
  return 1;
#endif
}

Index gemm_scratch_floats(Index m, Index n, Index k) {
  // Eigen packs at most mc x kc of op(A) and kc x nc of op(B), with mc <= m, nc <= n, kc <= k.
  return round_up(m * k) + round_up(k * n) + kAlignFloats;
}

void gemm_accumulate(Index m, Index n, Index k, const float* a, Index lda, bool trans_a,
                     const float* b, Index ldb, bool trans_b, float* c, Index ldc,
                     GemmScratch& scratch) {
  if (scratch.floats_per_thread() < gemm_scratch_floats(m, n, k))
    throw std::logic_error("gemm_accumulate: scratch too small (call GemmScratch::reserve)");
  const Blocking full(m, n, k);
  for_column_chunks(n, threads_for(scratch, m, n, k), [&](int slot, Index c0, Index c1) {
    gemm_serial(m, c1 - c0, k, a, lda, trans_a, trans_b ? b + c0 : b + c0 * ldb, ldb, trans_b,
                c + c0 * ldc, ldc, full, scratch.block(slot));
  });
}

// ---------------------------------------------------------------------------------------------
// Mlp

Mlp::Mlp(std::vector<Index> sizes, std::vector<Activation> activations)
    : sizes_(std::move(sizes)), activations_(std::move(activations)) {
  if (sizes_.size() < 2)
    throw std::invalid_argument("Mlp: need at least an input and an output size");
  if (activations_.size() != sizes_.size() - 1)
    throw std::invalid_argument("Mlp: " + std::to_string(sizes_.size() - 1) + " layers but " +
                                std::to_string(activations_.size()) + " activations");
  Index total = 0;
  for (std::size_t l = 0; l + 1 < sizes_.size(); ++l) {
    if (sizes_[l] <= 0 || sizes_[l + 1] <= 0)
      throw std::invalid_argument("Mlp: layer sizes must be positive");
    offsets_.push_back(total);
    total += sizes_[l + 1] * sizes_[l] + sizes_[l + 1];
  }
  params_ = Vector::Zero(total);
}

void Mlp::init_uniform_fan_in(util::Rng& rng, double last_bound) {
  for (int l = 0; l < num_layers(); ++l) {
    const double bound = l == num_layers() - 1 && last_bound > 0
                             ? last_bound
                             : 1.0 / std::sqrt(static_cast<double>(layer_in(l)));
    float* p = params_.data() + offsets_[l];
    const Index n = layer_out(l) * layer_in(l) + layer_out(l);
    for (Index i = 0; i < n; ++i) p[i] = static_cast<float>(rng.uniform(-bound, bound));
  }
}

Eigen::Map<Matrix> Mlp::weight(int l) {
  return {params_.data() + weight_offset(l), layer_out(l), layer_in(l)};
}
Eigen::Map<const Matrix> Mlp::weight(int l) const {
  return {params_.data() + weight_offset(l), layer_out(l), layer_in(l)};
}
Eigen::Map<Vector> Mlp::bias(int l) { return {params_.data() + bias_offset(l), layer_out(l)}; }
Eigen::Map<const Vector> Mlp::bias(int l) const {
  return {params_.data() + bias_offset(l), layer_out(l)};
}

bool Mlp::same_shape(const Mlp& other) const {
  return sizes_ == other.sizes_ && activations_ == other.activations_;
}

void Mlp::copy_from(const Mlp& src) {
  if (!same_shape(src)) throw std::invalid_argument("Mlp::copy_from: shapes differ");
  params_ = src.params_;
}

void Mlp::soft_update_from(const Mlp& src, float tau) {
  if (!same_shape(src)) throw std::invalid_argument("Mlp::soft_update_from: shapes differ");
  params_.array() = tau * src.params_.array() + (1.0f - tau) * params_.array();
}

double Mlp::forward_flops(Index batch) const {
  double f = 0;
  for (int l = 0; l < num_layers(); ++l) f += 2.0 * layer_out(l) * layer_in(l) * batch;
  return f;
}

double Mlp::backward_flops(Index batch, bool param_grads, Index input_rows) const {
  if (!param_grads && input_rows == 0) return 0;
  double f = 0;
  for (int l = 0; l < num_layers(); ++l) {
    if (param_grads) f += 2.0 * layer_out(l) * layer_in(l) * batch;
    const Index rows = l > 0 ? layer_in(l) : input_rows;
    f += 2.0 * layer_out(l) * rows * batch;
  }
  return f;
}

// ---------------------------------------------------------------------------------------------
// Workspace, forward, backward

MlpWorkspace::MlpWorkspace(const Mlp& net, Index batch, std::shared_ptr<GemmScratch> scratch)
    : sizes_(net.sizes()), batch_(batch), scratch_(std::move(scratch)) {
  if (batch <= 0) throw std::invalid_argument("MlpWorkspace: batch must be positive");
  if (!scratch_) scratch_ = std::make_shared<GemmScratch>();
  Index need = 0;
  for (int l = 0; l < net.num_layers(); ++l) {
    const Index in = net.layer_in(l), out = net.layer_out(l);
    outputs_.emplace_back(Matrix::Zero(out, batch));
    deltas_.emplace_back(Matrix::Zero(out, batch));
    need = std::max({need, gemm_scratch_floats(out, batch, in),  // forward
                     gemm_scratch_floats(out, in, batch),        // weight gradient
                     gemm_scratch_floats(in, batch, out)});      // input gradient
  }
  scratch_->reserve(need);
  input_grad_ = Matrix::Zero(net.in_dim(), batch);
  grads_ = Vector::Zero(net.num_params());
}

Eigen::Map<const Matrix> MlpWorkspace::weight_grad(int l) const {
  const Index in = sizes_[l], out = sizes_[l + 1];
  Index off = 0;
  for (int i = 0; i < l; ++i) off += sizes_[i + 1] * sizes_[i] + sizes_[i + 1];
  return {grads_.data() + off, out, in};
}

Eigen::Map<const Vector> MlpWorkspace::bias_grad(int l) const {
  const Index in = sizes_[l], out = sizes_[l + 1];
  Index off = 0;
  for (int i = 0; i < l; ++i) off += sizes_[i + 1] * sizes_[i] + sizes_[i + 1];
  return {grads_.data() + off + out * in, out};
}

const Matrix& forward(const Mlp& net, MlpWorkspace& ws, const ConstMatrixRef& x) {
  if (net.sizes() != ws.sizes_)
    throw std::invalid_argument("forward: workspace built for another shape");
  if (x.rows() != net.in_dim() || x.cols() != ws.batch_)
    throw std::invalid_argument("forward: input is " + std::to_string(x.rows()) + "x" +
                                std::to_string(x.cols()) + ", expected " +
                                std::to_string(net.in_dim()) + "x" + std::to_string(ws.batch_));
  ws.input_ = x.data();
  ws.input_stride_ = x.outerStride();
  GemmScratch& scratch = *ws.scratch_;
  const Index n = ws.batch_;
  const float* in = ws.input_;
  Index ld_in = ws.input_stride_;
  for (int l = 0; l < net.num_layers(); ++l) {
    const Index rows = net.layer_out(l), depth = net.layer_in(l);
    const float* w = net.params().data() + net.weight_offset(l);
    const auto b = net.bias(l);
    Matrix& y = ws.outputs_[l];
    const Activation act = net.activation(l);
    const Blocking full(rows, n, depth);
    // Per column chunk: y = b, y += W x, y = act(y) (bias as the accumulator's start value).
    for_column_chunks(n, threads_for(scratch, rows, n, depth), [&](int slot, Index c0, Index c1) {
      for (Index j = c0; j < c1; ++j) y.col(j) = b;  // (colwise() = b is not vectorised)
      gemm_serial(rows, c1 - c0, depth, w, rows, false, in + c0 * ld_in, ld_in, false,
                  y.data() + c0 * rows, rows, full, scratch.block(slot));
      apply_activation(act, y.data() + c0 * rows, rows * (c1 - c0));
    });
    in = y.data();
    ld_in = rows;
  }
  return ws.outputs_.back();
}

void backward(const Mlp& net, MlpWorkspace& ws, const ConstMatrixRef& dy,
              const BackwardRequest& request) {
  if (net.sizes() != ws.sizes_)
    throw std::invalid_argument("backward: workspace built for another shape");
  if (ws.input_ == nullptr) throw std::logic_error("backward: no forward pass to go back through");
  if (dy.rows() != net.out_dim() || dy.cols() != ws.batch_)
    throw std::invalid_argument("backward: dL/dy has the wrong shape");
  if (request.input_rows < 0 || request.input_row_begin < 0 ||
      request.input_row_begin + request.input_rows > net.in_dim())
    throw std::invalid_argument("backward: input rows out of range");
  if (!request.param_grads && request.input_rows == 0) return;

  GemmScratch& scratch = *ws.scratch_;
  const Index n = ws.batch_;
  const int last = net.num_layers() - 1;
  {
    Matrix& d = ws.deltas_[last];
    d = dy;
    apply_activation_derivative(net.activation(last), d.data(), ws.outputs_[last].data(), d.size());
  }
  for (int l = last; l >= 0; --l) {
    const Index out = net.layer_out(l), in = net.layer_in(l);
    const float* x = l > 0 ? ws.outputs_[l - 1].data() : ws.input_;
    const Index ldx = l > 0 ? in : ws.input_stride_;
    const float* w = net.params().data() + net.weight_offset(l);
    const Matrix& d = ws.deltas_[l];
    if (request.param_grads) {
      // dW = delta x^T (out x in, summed over the batch), split over the columns of dW.
      float* gw = ws.grads_.data() + net.weight_offset(l);
      const Blocking full(out, in, n);
      for_column_chunks(in, threads_for(scratch, out, in, n), [&](int slot, Index c0, Index c1) {
        Eigen::Map<Matrix>(gw + c0 * out, out, c1 - c0).setZero();
        gemm_serial(out, c1 - c0, n, d.data(), out, false, x + c0, ldx, true, gw + c0 * out, out,
                    full, scratch.block(slot));
      });
      Eigen::Map<Vector>(ws.grads_.data() + net.bias_offset(l), out).noalias() = d.rowwise().sum();
    }
    if (l > 0) {
      // delta_{l-1} = (W^T delta_l) * act'_{l-1}, per column chunk of the batch.
      Matrix& dprev = ws.deltas_[l - 1];
      const Matrix& yprev = ws.outputs_[l - 1];
      const Activation act = net.activation(l - 1);
      const Blocking full(in, n, out);
      for_column_chunks(n, threads_for(scratch, in, n, out), [&](int slot, Index c0, Index c1) {
        dprev.middleCols(c0, c1 - c0).setZero();
        gemm_serial(in, c1 - c0, out, w, out, true, d.data() + c0 * out, out, false,
                    dprev.data() + c0 * in, in, full, scratch.block(slot));
        apply_activation_derivative(act, dprev.data() + c0 * in, yprev.data() + c0 * in,
                                    in * (c1 - c0));
      });
    } else if (request.input_rows > 0) {
      const Index r0 = request.input_row_begin, rows = request.input_rows;
      ws.input_grad_.middleRows(r0, rows).setZero();
      gemm_accumulate(rows, n, out, w + r0 * out, out, true, d.data(), out, false,
                      ws.input_grad_.data() + r0, ws.input_grad_.rows(), scratch);
    }
  }
}

float mse_loss(const ConstMatrixRef& pred, const ConstMatrixRef& target, MatrixRef grad) {
  if (pred.rows() != target.rows() || pred.cols() != target.cols() || grad.rows() != pred.rows() ||
      grad.cols() != pred.cols())
    throw std::invalid_argument("mse_loss: shapes differ");
  const float scale = 2.0f / static_cast<float>(pred.size());
  grad = pred - target;
  const float loss = grad.squaredNorm() / static_cast<float>(pred.size());
  grad *= scale;
  return loss;
}

// ---------------------------------------------------------------------------------------------
// Adam

Adam::Adam(Index num_params, AdamOptions options)
    : options_(options), m_(Vector::Zero(num_params)), v_(Vector::Zero(num_params)) {}

void Adam::step(Eigen::Ref<Vector> params, const Eigen::Ref<const Vector>& grads) {
  if (params.size() != m_.size() || grads.size() != m_.size())
    throw std::invalid_argument("Adam::step: size mismatch");
  ++step_count_;
  const double t = static_cast<double>(step_count_);
  const auto b1 = static_cast<float>(options_.beta1), b2 = static_cast<float>(options_.beta2);
  const auto c1 = static_cast<float>(1.0 - options_.beta1);
  const auto c2 = static_cast<float>(1.0 - options_.beta2);
  const auto step_size =
      static_cast<float>(options_.learning_rate / (1.0 - std::pow(options_.beta1, t)));
  const auto inv_sqrt_bc2 = static_cast<float>(1.0 / std::sqrt(1.0 - std::pow(options_.beta2, t)));
  const auto eps = static_cast<float>(options_.epsilon);
  auto m = m_.array();
  auto v = v_.array();
  const auto g = grads.array();
  m = b1 * m + c1 * g;
  v = b2 * v + c2 * g.square();
  params.array() -= step_size * m / (v.sqrt() * inv_sqrt_bc2 + eps);
}

}  // namespace tdctm::ddpg
