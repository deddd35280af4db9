// The reference pieces of the learner tests (test_ddpg_agent, test_learner_updates): a forward
// pass in double from a parameter vector, and gradients by central differences.
#pragma once
#include <Eigen/Core>
#include <functional>

#include "ddpg/nn.hpp"

namespace tdctm::ddpg::reference {

using Md = Eigen::MatrixXd;
using Vd = Eigen::VectorXd;

// Forward pass of net's shape in double, with parameters p laid out as Mlp::params().
inline Md ref_forward(const Mlp& net, const Vd& p, const Md& x) {
  Md a = x;
  for (int l = 0; l < net.num_layers(); ++l) {
    const Eigen::Map<const Md> w(p.data() + net.weight_offset(l), net.layer_out(l), net.layer_in(l));
    const Eigen::Map<const Vd> b(p.data() + net.bias_offset(l), net.layer_out(l));
    Md z = w * a;
    z.colwise() += b;
    if (net.activation(l) == Activation::kRelu) z = z.cwiseMax(0.0);
    if (net.activation(l) == Activation::kTanh) z = z.array().tanh().matrix();
    a = z;
  }
  return a;
}

// The gradient of f at p by central differences of step h.
inline Vd fd_grad(const std::function<double(const Vd&)>& f, Vd p, double h = 1e-6) {
  Vd g(p.size());
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    const double keep = p[i];
    p[i] = keep + h;
    const double fp = f(p);
    p[i] = keep - h;
    const double fm = f(p);
    p[i] = keep;
    g[i] = (fp - fm) / (2 * h);
  }
  return g;
}

}  // namespace tdctm::ddpg::reference
