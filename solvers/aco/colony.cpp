#include "aco/colony.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "tdctm/util/rng.hpp"

namespace tdctm::aco {

namespace {

template <typename T>
std::string out_of_range(const char* name, const T& value, const char* range) {
  std::ostringstream os;
  os << "ColonyOptions." << name << " = " << value << " is out of range: must be " << range;
  return os.str();
}

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// All buffers are sized in the constructor; run() allocates nothing per ant or per step.
class Colony {
 public:
  Colony(const plan::CostMatrix& cost, const ColonyOptions& options)
      : cost_(cost),
        opt_(options),
        mmas_(options.variant == "mmas"),
        n_(cost.num_points()),
        m_(n_ + 1),
        rng_(options.seed, 0x61636fULL /* "aco" */) {
    const std::size_t mm = static_cast<std::size_t>(m_) * m_;
    tau_.assign(mm, 0.0);
    choice_.assign(mm, 0.0);
    eta_beta_.assign(mm, 0.0);
    build_heuristic();
    build_candidates();
    tours_.assign(static_cast<std::size_t>(opt_.ants) * m_, 0);
    visited_.assign(static_cast<std::size_t>(opt_.ants) * m_, 0);
    lengths_.assign(opt_.ants, 0.0);
    weights_.assign(m_, 0.0);
    iter_order_.assign(n_, 0);
    best_order_.assign(n_, 0);
    path_.assign(m_, 0);
  }

  ColonyResult run(const std::function<bool()>& should_stop) {
    const Clock::time_point t0 = Clock::now();
    ColonyResult result;
    result.progress.reserve(64);

    best_order_ = plan::nearest_neighbour_order(cost_);
    best_cost_ = plan::open_path_cost(cost_, best_order_);
    const double l_nn = positive_length(best_cost_);
    if (mmas_) {
      set_trail_limits(l_nn);
      result.tau0 = tau_max_;
    } else {
      tau0_ = 1.0 / (n_ * l_nn);
      result.tau0 = tau0_;
    }
    std::fill(tau_.begin(), tau_.end(), result.tau0);
    for (std::size_t e = 0; e < tau_.size(); ++e) choice_[e] = weight(tau_[e], e);
    result.progress.push_back({0, best_cost_, seconds_since(t0)});

    result.status = ColonyStatus::kCompleted;
    int done = 0;
    for (int it = 1; it <= opt_.iterations; ++it) {
      if (should_stop && should_stop()) {
        result.status = ColonyStatus::kStopped;
        break;
      }
      construct();
      const double iter_cost = iteration_best();
      const bool improved = iter_cost < best_cost_;
      if (improved) {
        best_cost_ = iter_cost;
        best_order_ = iter_order_;  // same size: no allocation
      }
      if (mmas_) {
        mmas_update(it);
      } else {
        acs_global_update();
      }
      done = it;
      if (improved) result.progress.push_back({it, best_cost_, seconds_since(t0)});
    }
    if (result.progress.back().iteration != done) {
      result.progress.push_back({done, best_cost_, seconds_since(t0)});
    }
    result.iterations = done;
    result.order = best_order_;
    result.cost = plan::open_path_cost(cost_, best_order_);
    result.elapsed_s = seconds_since(t0);
    return result;
  }

 private:
  std::size_t at(int i, int j) const { return static_cast<std::size_t>(i) * m_ + j; }

  // Lengths of 0 (all points at the start) would make 1 / L infinite.
  double positive_length(double l) const { return std::max(l, min_cost_ * std::max(n_, 1)); }

  double weight(double tau, std::size_t e) const {
    return (opt_.alpha == 1.0 ? tau : std::pow(tau, opt_.alpha)) * eta_beta_[e];
  }

  void set_edge(int i, int j, double tau) {
    const std::size_t a = at(i, j);
    const std::size_t b = at(j, i);
    tau_[a] = tau_[b] = tau;
    choice_[a] = choice_[b] = weight(tau, a);
  }

  void build_heuristic() {
    double sum = 0.0;
    int count = 0;
    for (int i = 0; i < m_; ++i) {
      for (int j = i + 1; j < m_; ++j) {
        if (cost_(i, j) > 0.0) {
          sum += cost_(i, j);
          ++count;
        }
      }
    }
    // eta = 1 / max(c, min_cost_): zero costs get a large but finite attraction.
    min_cost_ = count > 0 ? 1e-9 * sum / count : 1.0;
    for (int i = 0; i < m_; ++i) {
      for (int j = 0; j < m_; ++j) {
        const double eta = 1.0 / std::max(cost_(i, j), min_cost_);
        eta_beta_[at(i, j)] = opt_.beta == 0.0 ? 1.0 : std::min(std::pow(eta, opt_.beta), 1e300);
      }
    }
  }

  void build_candidates() {
    stride_ = std::max(1, std::min(opt_.candidates, n_));
    cand_.assign(static_cast<std::size_t>(m_) * stride_, 0);
    cand_count_.assign(m_, 0);
    std::vector<int> nodes;
    nodes.reserve(n_);
    for (int i = 0; i < m_; ++i) {
      nodes.clear();
      for (int j = 1; j < m_; ++j) {
        if (j != i) nodes.push_back(j);
      }
      const int k = std::min(stride_, static_cast<int>(nodes.size()));
      std::partial_sort(nodes.begin(), nodes.begin() + k, nodes.end(), [&](int a, int b) {
        return cost_(i, a) < cost_(i, b) || (cost_(i, a) == cost_(i, b) && a < b);
      });
      std::copy(nodes.begin(), nodes.begin() + k,
                cand_.begin() + static_cast<std::ptrdiff_t>(i) * stride_);
      cand_count_[i] = k;
    }
  }

  // Roulette over all unvisited points (used when every candidate of `i` is visited).
  int sample_any(int i, const char* visited) {
    const double* w = &choice_[at(i, 0)];
    double sum = 0.0;
    int fallback = -1;
    for (int j = 1; j < m_; ++j) {
      if (visited[j]) continue;
      if (fallback < 0) fallback = j;
      sum += w[j];
    }
    if (sum > 0.0 && std::isfinite(sum)) {
      const double r = rng_.uniform() * sum;
      double acc = 0.0;
      int last = fallback;
      for (int j = 1; j < m_; ++j) {
        if (visited[j]) continue;
        acc += w[j];
        last = j;
        if (r < acc) return j;
      }
      return last;  // rounding: r landed on the total
    }
    return fallback;
  }

  int best_any(int i, const char* visited) const {
    const double* w = &choice_[at(i, 0)];
    int best = -1;
    for (int j = 1; j < m_; ++j) {
      if (!visited[j] && (best < 0 || w[j] > w[best])) best = j;
    }
    return best;
  }

  int choose_next(int i, const char* visited) {
    const int* cl = &cand_[static_cast<std::size_t>(i) * stride_];
    const int count = cand_count_[i];
    const double* w = &choice_[at(i, 0)];
    const bool exploit = !mmas_ && rng_.uniform() < opt_.q0;
    if (exploit) {
      int best = -1;
      for (int c = 0; c < count; ++c) {
        const int j = cl[c];
        if (!visited[j] && (best < 0 || w[j] > w[best])) best = j;
      }
      return best >= 0 ? best : best_any(i, visited);
    }
    double sum = 0.0;
    int first = -1;
    for (int c = 0; c < count; ++c) {
      const int j = cl[c];
      const double x = visited[j] ? 0.0 : w[j];
      if (!visited[j] && first < 0) first = j;
      weights_[c] = x;
      sum += x;
    }
    if (first < 0) return sample_any(i, visited);
    if (!(sum > 0.0) || !std::isfinite(sum)) return first;
    const double r = rng_.uniform() * sum;
    double acc = 0.0;
    int last = first;
    for (int c = 0; c < count; ++c) {
      if (weights_[c] <= 0.0) continue;
      acc += weights_[c];
      last = cl[c];
      if (r < acc) return cl[c];
    }
    return last;
  }

  // All ants step together, as in the paper, so that the local update of one ant's step is
  // seen by the others in the same iteration.
  void construct() {
    std::fill(visited_.begin(), visited_.end(), 0);
    std::fill(lengths_.begin(), lengths_.end(), 0.0);
    for (int k = 0; k < opt_.ants; ++k) {
      tours_[at(k, 0)] = 0;
      visited_[at(k, 0)] = 1;
    }
    const bool local_update = !mmas_ && opt_.xi > 0.0;
    for (int step = 1; step <= n_; ++step) {
      for (int k = 0; k < opt_.ants; ++k) {
        char* visited = &visited_[at(k, 0)];
        const int i = tours_[at(k, step - 1)];
        const int j = choose_next(i, visited);
        tours_[at(k, step)] = j;
        visited[j] = 1;
        lengths_[k] += cost_(i, j);
        if (local_update) set_edge(i, j, (1.0 - opt_.xi) * tau_[at(i, j)] + opt_.xi * tau0_);
      }
    }
  }

  // Fills iter_order_ with the iteration's best tour (after local search if enabled) and
  // returns its cost.
  double iteration_best() {
    int best = 0;
    for (int k = 1; k < opt_.ants; ++k) {
      if (lengths_[k] < lengths_[best]) best = k;
    }
    for (int s = 1; s <= n_; ++s) iter_order_[s - 1] = tours_[at(best, s)] - 1;
    if (opt_.local_search) {
      return plan::local_search(cost_, iter_order_, opt_.local_search_options, ls_workspace_).cost;
    }
    return plan::open_path_cost(cost_, iter_order_);
  }

  void load_path(const std::vector<int>& order) {
    path_[0] = 0;
    for (int s = 0; s < n_; ++s) path_[s + 1] = order[s] + 1;
  }

  void acs_global_update() {
    load_path(best_order_);
    const double deposit = 1.0 / positive_length(best_cost_);
    for (int s = 0; s < n_; ++s) {
      const int i = path_[s];
      const int j = path_[s + 1];
      set_edge(i, j, (1.0 - opt_.rho) * tau_[at(i, j)] + opt_.rho * deposit);
    }
  }

  void set_trail_limits(double best_length) {
    tau_max_ = 1.0 / (opt_.rho * best_length);
    const double root = std::pow(opt_.mmas_pbest, 1.0 / n_);
    const double avg = std::max(2.0, n_ / 2.0);
    tau_min_ = std::min(tau_max_, tau_max_ * (1.0 - root) / ((avg - 1.0) * root));
  }

  void mmas_update(int it) {
    const bool use_best = it % opt_.mmas_best_so_far_every == 0;
    const std::vector<int>& order = use_best ? best_order_ : iter_order_;
    const double length = positive_length(plan::open_path_cost(cost_, order));
    set_trail_limits(positive_length(best_cost_));
    for (double& t : tau_) t *= 1.0 - opt_.rho;
    load_path(order);
    for (int s = 0; s < n_; ++s) {
      const int i = path_[s];
      const int j = path_[s + 1];
      const double t = tau_[at(i, j)] + 1.0 / length;
      tau_[at(i, j)] = tau_[at(j, i)] = t;
    }
    for (std::size_t e = 0; e < tau_.size(); ++e) {
      tau_[e] = std::clamp(tau_[e], tau_min_, tau_max_);
      choice_[e] = weight(tau_[e], e);
    }
  }

  const plan::CostMatrix& cost_;
  const ColonyOptions& opt_;
  const bool mmas_;
  const int n_;  // points
  const int m_;  // nodes: start + points
  util::Rng rng_;
  double min_cost_ = 1.0;
  double tau0_ = 0.0;
  double tau_max_ = 0.0;
  double tau_min_ = 0.0;
  std::vector<double> tau_;       // m_ x m_, symmetric
  std::vector<double> choice_;    // tau^alpha * eta^beta
  std::vector<double> eta_beta_;  // eta^beta, fixed
  int stride_ = 1;
  std::vector<int> cand_;        // m_ x stride_: nearest points of each node
  std::vector<int> cand_count_;  // per node
  std::vector<int> tours_;       // ants x m_: nodes, tours_[k][0] = start
  std::vector<char> visited_;    // ants x m_
  std::vector<double> lengths_;  // per ant
  std::vector<double> weights_;  // roulette scratch, >= stride_
  std::vector<int> iter_order_;  // iteration best, point indices
  std::vector<int> best_order_;  // best so far, point indices
  std::vector<int> path_;        // nodes of the tour being deposited
  double best_cost_ = 0.0;
  plan::LocalSearchWorkspace ls_workspace_;
};

}  // namespace

std::string ColonyOptions::validate() const {
  if (variant != "acs" && variant != "mmas") {
    return "ColonyOptions.variant = \"" + variant + "\" is not one of: acs, mmas";
  }
  if (ants < 1) return out_of_range("ants", ants, ">= 1");
  if (iterations < 0) return out_of_range("iterations", iterations, ">= 0");
  if (!(alpha >= 0.0 && std::isfinite(alpha))) return out_of_range("alpha", alpha, "in [0, inf)");
  if (!(beta >= 0.0 && std::isfinite(beta))) return out_of_range("beta", beta, "in [0, inf)");
  if (!(rho > 0.0 && rho <= 1.0)) return out_of_range("rho", rho, "in (0, 1]");
  if (!(xi >= 0.0 && xi <= 1.0)) return out_of_range("xi", xi, "in [0, 1]");
  if (!(q0 >= 0.0 && q0 <= 1.0)) return out_of_range("q0", q0, "in [0, 1]");
  if (candidates < 1) return out_of_range("candidates", candidates, ">= 1");
  if (!(mmas_pbest > 0.0 && mmas_pbest < 1.0)) {
    return out_of_range("mmas_pbest", mmas_pbest, "in (0, 1)");
  }
  if (mmas_best_so_far_every < 1) {
    return out_of_range("mmas_best_so_far_every", mmas_best_so_far_every, ">= 1");
  }
  if (std::string err = local_search_options.validate(); !err.empty()) {
    return "ColonyOptions.local_search_options: " + err;
  }
  return {};
}

ColonyResult solve_colony(const plan::CostMatrix& cost, const ColonyOptions& options,
                          const std::function<bool()>& should_stop) {
  if (const std::string err = options.validate(); !err.empty()) throw std::invalid_argument(err);
  const int n = cost.num_points();
  if (n <= 1) {
    ColonyResult result;
    result.order = n == 1 ? std::vector<int>{0} : std::vector<int>{};
    result.cost = plan::open_path_cost(cost, result.order);
    result.progress.push_back({0, result.cost, 0.0});
    return result;
  }
  Colony colony(cost, options);
  return colony.run(should_stop);
}

}  // namespace tdctm::aco
