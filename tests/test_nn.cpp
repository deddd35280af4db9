// Tests of the DDPG network module: GEMM wrapper, gradients of every layer type and activation
// and of the MSE loss against central finite differences in double precision, Adam against a
// hand-computed step, soft update and copy, PyTorch-style init, and no allocation in a pass.
// GCC 12 false positive inside its AVX-512 intrinsics (_mm512_undefined_ps, GCC bug 105593).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <vector>

#include "ddpg/nn.hpp"
#include "tdctm/util/rng.hpp"

#ifdef _OPENMP
#include <Eigen/Core>
#endif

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

// Double-precision reference forward pass with the Mlp's parameter layout.
Md ref_forward(const Mlp& net, const Vd& p, const Md& x) {
  Md a = x;
  for (int l = 0; l < net.num_layers(); ++l) {
    const Index in = net.layer_in(l), out = net.layer_out(l);
    const Eigen::Map<const Md> w(p.data() + net.weight_offset(l), out, in);
    const Eigen::Map<const Vd> b(p.data() + net.bias_offset(l), out);
    Md z = w * a;
    z.colwise() += b;
    switch (net.activation(l)) {
      case Activation::kIdentity:
        break;
      case Activation::kRelu:
        z = z.cwiseMax(0.0);
        break;
      case Activation::kTanh:
        z = z.array().tanh().matrix();
        break;
    }
    a = z;
  }
  return a;
}

// Central differences of f at p along the coordinates idx.
Vd fd_grad(const std::function<double(const Vd&)>& f, Vd p, const std::vector<Index>& idx,
           double h = 1e-6) {
  Vd g(static_cast<Index>(idx.size()));
  for (std::size_t i = 0; i < idx.size(); ++i) {
    const double keep = p[idx[i]];
    p[idx[i]] = keep + h;
    const double fp = f(p);
    p[idx[i]] = keep - h;
    const double fm = f(p);
    p[idx[i]] = keep;
    g[static_cast<Index>(i)] = (fp - fm) / (2 * h);
  }
  return g;
}

std::vector<Index> all_indices(Index n) {
  std::vector<Index> v(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) v[static_cast<std::size_t>(i)] = i;
  return v;
}

double relative_error(const Vd& analytic, const Vd& numeric) {
  return (analytic - numeric).norm() / std::max(numeric.norm(), 1e-12);
}

// Checks dL/dparams and dL/dx of L = sum(R .* net(x)) against finite differences.
void check_mlp_gradients(const Mlp& net, Index batch, std::uint64_t seed, double tol = 1e-4) {
  util::Rng rng(seed);
  const Matrix x = random_matrix(rng, net.in_dim(), batch);
  const Matrix r = random_matrix(rng, net.out_dim(), batch);
  MlpWorkspace ws(net, batch);
  forward(net, ws, x);
  backward(net, ws, r, BackwardRequest{true, 0, net.in_dim()});

  const Vd p = net.params().cast<double>();
  const Md xd = x.cast<double>(), rd = r.cast<double>();
  auto loss_p = [&](const Vd& q) { return (rd.array() * ref_forward(net, q, xd).array()).sum(); };
  const Vd g_num = fd_grad(loss_p, p, all_indices(net.num_params()));
  const Vd g = ws.grads().cast<double>();
  EXPECT_LT(relative_error(g, g_num), tol) << "parameter gradient";
  for (Index i = 0; i < g.size(); ++i)
    ASSERT_NEAR(g[i], g_num[i], 1e-3 * std::max(1.0, g_num.cwiseAbs().maxCoeff())) << "param " << i;

  Vd xv = Eigen::Map<const Vd>(xd.data(), xd.size());
  auto loss_x = [&](const Vd& xq) {
    const Md xm = Eigen::Map<const Md>(xq.data(), xd.rows(), xd.cols());
    return (rd.array() * ref_forward(net, p, xm).array()).sum();
  };
  const Vd gx_num = fd_grad(loss_x, xv, all_indices(xv.size()));
  const Matrix& gx = ws.input_grad();
  const Vd gx_v = Eigen::Map<const Eigen::VectorXf>(gx.data(), gx.size()).cast<double>();
  EXPECT_LT(relative_error(gx_v, gx_num), tol) << "input gradient";
}

Mlp make_net(std::vector<Index> sizes, std::vector<Activation> acts, std::uint64_t seed) {
  Mlp net(std::move(sizes), std::move(acts));
  util::Rng rng(seed);
  net.init_uniform_fan_in(rng);
  return net;
}

// ---------------------------------------------------------------------------------------------

TEST(Gemm, MatchesReferenceForAllTranspositions) {
  util::Rng rng(1);
  GemmScratch scratch;
  struct Shape {
    Index m, n, k;
  };
  const Shape shapes[] = {{1, 1, 1},      {3, 5, 2},       {1, 37, 20},    {20, 1, 37},
                          {17, 1, 1},     {64, 48, 1},     {200, 256, 3},  {3, 256, 200},
                          {200, 256, 87}, {200, 200, 256}, {87, 256, 200}, {1, 256, 200}};
  for (const Shape& s : shapes) {
    for (int t = 0; t < 4; ++t) {
      const bool ta = t & 1, tb = t & 2;
      const Matrix a = ta ? random_matrix(rng, s.k, s.m) : random_matrix(rng, s.m, s.k);
      const Matrix b = tb ? random_matrix(rng, s.n, s.k) : random_matrix(rng, s.k, s.n);
      Matrix c = random_matrix(rng, s.m, s.n);
      const Md ad = ta ? Md(a.cast<double>().transpose()) : Md(a.cast<double>());
      const Md bd = tb ? Md(b.cast<double>().transpose()) : Md(b.cast<double>());
      const Md expect = c.cast<double>() + ad * bd;
      scratch.reserve(gemm_scratch_floats(s.m, s.n, s.k));
      gemm_accumulate(s.m, s.n, s.k, a.data(), a.rows(), ta, b.data(), b.rows(), tb, c.data(),
                      c.rows(), scratch);
      const double err = (c.cast<double>() - expect).cwiseAbs().maxCoeff();
      EXPECT_LT(err, 1e-4 * std::sqrt(static_cast<double>(s.k)) + 1e-5)
          << s.m << "x" << s.n << "x" << s.k << " ta=" << ta << " tb=" << tb;
    }
  }
}

TEST(Gemm, HonoursLeadingDimensions) {
  // op(A) and op(B) as blocks of larger matrices, C a block too.
  util::Rng rng(2);
  GemmScratch scratch;
  const Matrix a = random_matrix(rng, 70, 50), b = random_matrix(rng, 60, 90);
  Matrix c = Matrix::Zero(80, 100);
  scratch.reserve(gemm_scratch_floats(30, 40, 20));
  // C[5:35, 10:50] += A[3:33, 7:27] * B[2:22, 4:44]
  gemm_accumulate(30, 40, 20, a.data() + 3 + 7 * 70, 70, false, b.data() + 2 + 4 * 60, 60, false,
                  c.data() + 5 + 10 * 80, 80, scratch);
  const Matrix expect = a.block(3, 7, 30, 20) * b.block(2, 4, 20, 40);
  EXPECT_LT((c.block(5, 10, 30, 40) - expect).cwiseAbs().maxCoeff(), 1e-4);
  c.block(5, 10, 30, 40).setZero();
  EXPECT_EQ(c.cwiseAbs().maxCoeff(), 0.0f) << "wrote outside the C block";
}

#ifdef _OPENMP
TEST(Gemm, BitIdenticalForAnyThreadCount) {
  util::Rng rng(3);
  GemmScratch scratch(2);
  const int saved = Eigen::nbThreads();
  for (auto [m, n, k] : {std::array<Index, 3>{200, 256, 200},
                         {200, 200, 256},
                         {200, 256, 87},
                         {87, 256, 200},
                         {200, 84, 256}}) {
    const Matrix a = random_matrix(rng, m, k), b = random_matrix(rng, k, n);
    scratch.reserve(gemm_scratch_floats(m, n, k));
    Matrix c1 = Matrix::Zero(m, n), c2 = Matrix::Zero(m, n);
    Eigen::setNbThreads(1);
    gemm_accumulate(m, n, k, a.data(), m, false, b.data(), k, false, c1.data(), m, scratch);
    Eigen::setNbThreads(2);
    gemm_accumulate(m, n, k, a.data(), m, false, b.data(), k, false, c2.data(), m, scratch);
    EXPECT_EQ(std::memcmp(c1.data(), c2.data(), sizeof(float) * c1.size()), 0) << m << "x" << n;
  }
  Eigen::setNbThreads(saved);
}
#endif

TEST(Mlp, InitIsPytorchUniformFanIn) {
  Mlp net({84, 200, 3}, {Activation::kRelu, Activation::kTanh});
  util::Rng rng(7);
  net.init_uniform_fan_in(rng);
  for (int l = 0; l < net.num_layers(); ++l) {
    const float bound = 1.0f / std::sqrt(static_cast<float>(net.layer_in(l)));
    EXPECT_LE(net.weight(l).cwiseAbs().maxCoeff(), bound);
    EXPECT_LE(net.bias(l).cwiseAbs().maxCoeff(), bound);
    // Uniform on +-bound: mean |w| = bound / 2.
    EXPECT_NEAR(net.weight(l).cwiseAbs().mean(), bound / 2, 0.05 * bound);
  }
  // Deterministic: the same seed gives the same parameters.
  Mlp again({84, 200, 3}, {Activation::kRelu, Activation::kTanh});
  util::Rng rng2(7);
  again.init_uniform_fan_in(rng2);
  EXPECT_EQ(std::memcmp(net.params().data(), again.params().data(), 4 * net.num_params()), 0);
}

TEST(Mlp, ForwardMatchesReference) {
  const Mlp net = make_net({84 + 3, 200, 200, 1},
                           {Activation::kRelu, Activation::kRelu, Activation::kIdentity}, 11);
  util::Rng rng(12);
  const Matrix x = random_matrix(rng, net.in_dim(), 256);
  MlpWorkspace ws(net, 256);
  const Matrix& y = forward(net, ws, x);
  const Md ref = ref_forward(net, net.params().cast<double>(), x.cast<double>());
  EXPECT_LT((y.cast<double>() - ref).cwiseAbs().maxCoeff(), 1e-4 * ref.cwiseAbs().maxCoeff());
}

TEST(Mlp, ForwardOnRowBlockOfLargerMatrix) {
  // The actor reads the state rows of the critic's input in place.
  const Mlp net = make_net({5, 8, 3}, {Activation::kRelu, Activation::kTanh}, 13);
  util::Rng rng(14);
  const Matrix big = random_matrix(rng, 5 + 3, 6);
  const Matrix top = big.topRows(5);
  MlpWorkspace ws1(net, 6), ws2(net, 6);
  const Matrix& y1 = forward(net, ws1, big.topRows(5));
  const Matrix& y2 = forward(net, ws2, top);
  EXPECT_EQ(y1, y2);
}

TEST(Gradients, DenseIdentity) {
  check_mlp_gradients(make_net({7, 5}, {Activation::kIdentity}, 21), 9, 22);
}
TEST(Gradients, DenseRelu) {
  check_mlp_gradients(make_net({7, 5}, {Activation::kRelu}, 23), 9, 24);
}
TEST(Gradients, DenseTanh) {
  check_mlp_gradients(make_net({7, 5}, {Activation::kTanh}, 25), 9, 26);
}
TEST(Gradients, DeepMixedActivations) {
  check_mlp_gradients(
      make_net({6, 16, 12, 4}, {Activation::kRelu, Activation::kTanh, Activation::kIdentity}, 27),
      11, 28);
}
TEST(Gradients, ActorAndCriticShapes) {
  check_mlp_gradients(
      make_net({5, 10, 10, 3}, {Activation::kRelu, Activation::kRelu, Activation::kTanh}, 29), 7,
      30);
  check_mlp_gradients(
      make_net({8, 10, 10, 1}, {Activation::kRelu, Activation::kRelu, Activation::kIdentity}, 31),
      7, 32);
}

TEST(Gradients, FullSizeDirectionalDerivative) {
  // The real critic (87 -> 200 -> 200 -> 1) at batch 256 exercises the blocked GEMM paths; a
  // directional derivative needs two evaluations per direction.
  const Mlp net = make_net({87, 200, 200, 1},
                           {Activation::kRelu, Activation::kRelu, Activation::kIdentity}, 33);
  util::Rng rng(34);
  const Index batch = 256;
  const Matrix x = random_matrix(rng, 87, batch);
  const Matrix r = random_matrix(rng, 1, batch);
  MlpWorkspace ws(net, batch);
  forward(net, ws, x);
  backward(net, ws, r, BackwardRequest{true, 84, 3});
  const Vd p = net.params().cast<double>();
  const Md xd = x.cast<double>(), rd = r.cast<double>();
  for (int dir = 0; dir < 3; ++dir) {
    Vd v(p.size());
    for (Index i = 0; i < v.size(); ++i) v[i] = rng.normal();
    const double h = 1e-8;
    const double fp = (rd.array() * ref_forward(net, p + h * v, xd).array()).sum();
    const double fm = (rd.array() * ref_forward(net, p - h * v, xd).array()).sum();
    const double numeric = (fp - fm) / (2 * h);
    const double analytic = ws.grads().cast<double>().dot(v);
    EXPECT_NEAR(analytic, numeric, 1e-4 * std::abs(numeric)) << "direction " << dir;
  }
  // Input gradient of the action rows, for a few columns (each evaluation is a full pass).
  for (Index j = 0; j < 8; ++j)
    for (Index i = 0; i < 3; ++i) {
      Md xp = xd, xm = xd;
      xp(84 + i, j) += 1e-6;
      xm(84 + i, j) -= 1e-6;
      const double numeric = ((rd.array() * ref_forward(net, p, xp).array()).sum() -
                              (rd.array() * ref_forward(net, p, xm).array()).sum()) /
                             2e-6;
      EXPECT_NEAR(ws.input_grad()(84 + i, j), numeric, 1e-4 * std::max(1.0, std::abs(numeric)))
          << i << "," << j;
    }
}

TEST(Gradients, InputRowsSubsetOnly) {
  const Mlp net = make_net({6, 8, 2}, {Activation::kTanh, Activation::kIdentity}, 35);
  util::Rng rng(36);
  const Matrix x = random_matrix(rng, 6, 4), r = random_matrix(rng, 2, 4);
  MlpWorkspace full(net, 4), part(net, 4);
  forward(net, full, x);
  backward(net, full, r, BackwardRequest{false, 0, 6});
  forward(net, part, x);
  backward(net, part, r, BackwardRequest{false, 2, 3});
  EXPECT_LT((part.input_grad().middleRows(2, 3) - full.input_grad().middleRows(2, 3))
                .cwiseAbs()
                .maxCoeff(),
            1e-6);
  EXPECT_EQ(part.input_grad().topRows(2).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_EQ(part.input_grad().bottomRows(1).cwiseAbs().maxCoeff(), 0.0f);
  // No parameter gradient was asked for: grads stay zero.
  EXPECT_EQ(part.grads().cwiseAbs().maxCoeff(), 0.0f);
}

TEST(Gradients, MseLoss) {
  util::Rng rng(41);
  const Matrix pred = random_matrix(rng, 1, 13), target = random_matrix(rng, 1, 13);
  Matrix grad(1, 13);
  const float loss = mse_loss(pred, target, grad);
  const Md pd = pred.cast<double>(), td = target.cast<double>();
  EXPECT_NEAR(loss, (pd - td).squaredNorm() / 13.0, 1e-6);
  auto f = [&](const Vd& q) {
    return (Eigen::Map<const Md>(q.data(), 1, 13) - td).squaredNorm() / 13.0;
  };
  const Vd g_num = fd_grad(f, Eigen::Map<const Vd>(pd.data(), 13), all_indices(13));
  EXPECT_LT(relative_error(grad.transpose().cast<double>(), g_num), 1e-6);
}

TEST(Adam, TwoHandComputedSteps) {
  // lr 0.1, b1 0.9, b2 0.999, eps 1e-8; p0 = (1, -2, 0.5), g1 = (0.5, -1, 0), g2 = (-0.25, 2, 0).
  // t=1: m = (0.05, -0.1), v = (2.5e-4, 1e-3); m/(1-0.9) = g1, v/(1-0.999) = g1^2, so each
  //      coordinate moves by lr * sign(g1): p1 = (0.9, -1.9, 0.5) (eps shifts the 9th digit).
  // t=2: m = 0.9 m + 0.1 g2 = (0.02, 0.11); v = 0.999 v + 0.001 g2^2 = (3.1225e-4, 4.999e-3);
  //      mhat = m / 0.19 = (0.105263, 0.578947); vhat = v / 0.001999 = (0.156203, 2.500750);
  //      step = 0.1 mhat / sqrt(vhat) = (0.0266337, 0.0366104): p2 = (0.8733663, -1.9366104).
  // A zero gradient leaves its parameter in place.
  Adam adam(3, AdamOptions{0.1, 0.9, 0.999, 1e-8});
  Vector p(3);
  p << 1.0f, -2.0f, 0.5f;
  Vector g(3);
  g << 0.5f, -1.0f, 0.0f;
  adam.step(p, g);
  EXPECT_NEAR(p[0], 0.9000000020, 1e-6);
  EXPECT_NEAR(p[1], -1.9000000010, 1e-6);
  EXPECT_EQ(p[2], 0.5f);
  g << -0.25f, 2.0f, 0.0f;
  adam.step(p, g);
  EXPECT_NEAR(p[0], 0.8733662987, 1e-6);
  EXPECT_NEAR(p[1], -1.9366103535, 1e-6);
  EXPECT_EQ(p[2], 0.5f);
  EXPECT_EQ(adam.step_count(), 2);
  EXPECT_NEAR(adam.first_moment()[1], 0.11, 1e-7);
  EXPECT_NEAR(adam.second_moment()[1], 4.999e-3, 1e-9 + 4.999e-3 * 1e-6);
}

TEST(Mlp, SoftUpdateAndCopy) {
  Mlp a = make_net({3, 4, 2}, {Activation::kRelu, Activation::kTanh}, 51);
  Mlp b = make_net({3, 4, 2}, {Activation::kRelu, Activation::kTanh}, 52);
  const Vector a0 = a.params(), b0 = b.params();
  b.soft_update_from(a, 0.25f);
  for (Index i = 0; i < a.num_params(); ++i)
    EXPECT_NEAR(b.params()[i], 0.25f * a0[i] + 0.75f * b0[i], 1e-7);
  b.copy_from(a);
  EXPECT_EQ(b.params(), a.params());
  Mlp c({3, 5, 2}, {Activation::kRelu, Activation::kTanh});
  EXPECT_THROW(c.copy_from(a), std::invalid_argument);
  EXPECT_THROW(c.soft_update_from(a, 0.5f), std::invalid_argument);
}

TEST(Mlp, RejectsBadShapes) {
  EXPECT_THROW(Mlp({3}, {}), std::invalid_argument);
  EXPECT_THROW(Mlp({3, 4}, {}), std::invalid_argument);
  EXPECT_THROW(Mlp({3, 0, 2}, {Activation::kRelu, Activation::kRelu}), std::invalid_argument);
  const Mlp net = make_net({3, 4}, {Activation::kRelu}, 1);
  MlpWorkspace ws(net, 5);
  EXPECT_THROW(forward(net, ws, Matrix::Zero(3, 4)), std::invalid_argument);
  EXPECT_THROW(backward(net, ws, Matrix::Zero(4, 5)), std::logic_error);  // no forward yet
}

TEST(Mlp, FlopCounts) {
  const Mlp net({87, 200, 200, 1}, {Activation::kRelu, Activation::kRelu, Activation::kIdentity});
  EXPECT_DOUBLE_EQ(net.forward_flops(256), 2.0 * 256 * (87 * 200 + 200 * 200 + 200));
  EXPECT_DOUBLE_EQ(net.backward_flops(256, true, 0),
                   2.0 * 256 * ((87 * 200 + 200 * 200 + 200) + (200 * 200 + 200)));
  EXPECT_DOUBLE_EQ(net.backward_flops(256, false, 3), 2.0 * 256 * (3 * 200 + 200 * 200 + 200));
}

TEST(Mlp, NoAllocationInForwardBackwardAdam) {
#if !TDCTM_COUNT_MALLOC
  GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
#else
  const Mlp net = make_net({87, 200, 200, 1},
                           {Activation::kRelu, Activation::kRelu, Activation::kIdentity}, 61);
  Mlp target = net;
  util::Rng rng(62);
  const Matrix x = random_matrix(rng, 87, 256), r = random_matrix(rng, 1, 256);
  Matrix grad(1, 256);
  MlpWorkspace ws(net, 256);
  MlpWorkspace one(net, 1);
  const Matrix x1 = x.leftCols(1);
  Mlp trained = net;
  Adam adam(net.num_params());
  auto pass = [&] {
    forward(trained, ws, x);
    mse_loss(ws.output(), r, grad);
    backward(trained, ws, grad, BackwardRequest{true, 84, 3});
    adam.step(trained.params(), ws.grads());
    target.soft_update_from(trained, 0.005f);
    forward(trained, one, x1);
  };
  pass();
  // The counter itself works.
  g_allocations = 0;
  g_counting = true;
  std::vector<float>* probe = new std::vector<float>(100);
  g_counting = false;
  delete probe;
  ASSERT_GE(g_allocations.load(), 2);
  g_allocations = 0;
  g_counting = true;
  for (int i = 0; i < 5; ++i) pass();
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 0);
#endif
}

}  // namespace
}  // namespace tdctm::ddpg
