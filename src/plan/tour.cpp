#include "tdctm/plan/tour.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "tdctm/util/rng.hpp"

namespace tdctm::plan {

namespace {

template <typename T>
std::string out_of_range(const char* name, const T& value, const char* range) {
  std::ostringstream os;
  os << name << " = " << value << " is out of range: must be " << range;
  return os.str();
}

// Accepted moves must gain at least this much, so that rounding noise cannot make the search
// cycle and every accepted move is a real improvement.
double min_gain(double cost) { return 1e-10 * (1.0 + std::abs(cost)); }

// --- Moves on seq[0..n] (matrix indices; seq[0] is the start and never moves). ---

// Reverse seq[i..j], 1 <= i < j <= n. The edge after seq[j] exists only if j < n.
inline double two_opt_delta(const CostMatrix& c, const int* s, int n, int i, int j) {
  const int a = s[i - 1];
  const int b = s[i];
  const int e = s[j];
  double d = c(a, e) - c(a, b);
  if (j < n) {
    const int f = s[j + 1];
    d += c(b, f) - c(e, f);
  }
  return d;
}

// Move seq[i..i+len-1] (1 <= i, i+len-1 <= n) between seq[p] and seq[p+1] (after seq[p] at the
// end when p == n), reversed or not; p in [0, i-2] or [i+len, n].
inline double or_opt_delta(const CostMatrix& c, const int* s, int n, int i, int len, int p,
                           bool reversed) {
  const int a = s[i - 1];
  const int first = s[i];
  const int last = s[i + len - 1];
  double d = -c(a, first);
  if (i + len <= n) {
    const int b = s[i + len];
    d += c(a, b) - c(last, b);
  }
  const int u = s[p];
  const int head = reversed ? last : first;
  const int tail = reversed ? first : last;
  d += c(u, head);
  if (p < n) {
    const int v = s[p + 1];
    d += c(tail, v) - c(u, v);
  }
  return d;
}

inline void apply_or_opt(int* s, int i, int len, int p, bool reversed) {
  int begin;
  if (p < i) {
    std::rotate(s + p + 1, s + i, s + i + len);
    begin = p + 1;
  } else {
    std::rotate(s + i, s + i + len, s + p + 1);
    begin = p + 1 - len;
  }
  if (reversed) std::reverse(s + begin, s + begin + len);
}

// One first-improvement sweep of 2-opt; returns the moves applied (at most max_moves).
int sweep_two_opt_first(const CostMatrix& c, int* s, int n, double& cost, double gain,
                        int max_moves) {
  int applied = 0;
  for (int i = 1; i < n; ++i) {
    for (int j = i + 1; j <= n; ++j) {
      const double d = two_opt_delta(c, s, n, i, j);
      if (d < -gain) {
        std::reverse(s + i, s + j + 1);
        cost += d;
        if (++applied >= max_moves) return applied;
      }
    }
  }
  return applied;
}

// One first-improvement sweep of Or-opt; returns the moves applied (at most max_moves).
int sweep_or_opt_first(const CostMatrix& c, int* s, int n, int max_len, double& cost, double gain,
                       int max_moves) {
  int applied = 0;
  for (int len = 1; len <= std::min(max_len, n); ++len) {
    for (int i = 1; i + len - 1 <= n; ++i) {
      bool moved = false;
      for (int p = 0; p <= n && !moved; ++p) {
        if (p >= i - 1 && p <= i + len - 1) continue;
        for (int r = 0; r < (len > 1 ? 2 : 1); ++r) {
          const double d = or_opt_delta(c, s, n, i, len, p, r == 1);
          if (d < -gain) {
            apply_or_opt(s, i, len, p, r == 1);
            cost += d;
            if (++applied >= max_moves) return applied;
            moved = true;  // the segment at i changed: go on with the next i
            break;
          }
        }
      }
    }
  }
  return applied;
}

struct BestMove {
  double delta = 0.0;
  bool two_opt = true;
  int i = 0, j = 0, len = 0;  // 2-opt: reverse [i, j]; Or-opt: segment i, len -> after j
  bool reversed = false;
};

BestMove find_best_move(const CostMatrix& c, const int* s, int n, const LocalSearchOptions& o) {
  BestMove best;
  if (o.two_opt) {
    for (int i = 1; i < n; ++i) {
      for (int j = i + 1; j <= n; ++j) {
        const double d = two_opt_delta(c, s, n, i, j);
        if (d < best.delta) best = {d, true, i, j, 0, false};
      }
    }
  }
  if (o.or_opt) {
    for (int len = 1; len <= std::min(o.or_opt_max_segment, n); ++len) {
      for (int i = 1; i + len - 1 <= n; ++i) {
        for (int p = 0; p <= n; ++p) {
          if (p >= i - 1 && p <= i + len - 1) continue;
          for (int r = 0; r < (len > 1 ? 2 : 1); ++r) {
            const double d = or_opt_delta(c, s, n, i, len, p, r == 1);
            if (d < best.delta) best = {d, false, i, p, len, r == 1};
          }
        }
      }
    }
  }
  return best;
}

bool is_permutation_with(const std::vector<int>& order, int n, std::vector<char>& seen) {
  if (n < 0 || order.size() != static_cast<std::size_t>(n)) return false;
  seen.assign(static_cast<std::size_t>(n), 0);
  for (const int k : order) {
    if (k < 0 || k >= n || seen[k]) return false;
    seen[k] = 1;
  }
  return true;
}

void check_permutation(const std::vector<int>& order, int n, const char* what,
                       std::vector<char>& seen) {
  if (!is_permutation_with(order, n, seen)) {
    std::ostringstream os;
    os << what << " must be a permutation of 0.." << n - 1 << " (got " << order.size()
       << " entries)";
    throw std::invalid_argument(os.str());
  }
}

}  // namespace

// --- CostMatrix ---

CostMatrix::CostMatrix(int num_points) {
  if (num_points < 0) throw std::invalid_argument(out_of_range("num_points", num_points, ">= 0"));
  size_ = num_points + 1;
  data_.assign(static_cast<std::size_t>(size_) * size_, 0.0);
}

CostMatrix CostMatrix::from_points(const Point3& start, const std::vector<Point3>& points) {
  CostMatrix m(static_cast<int>(points.size()));
  auto at = [&](int i) -> const Point3& { return i == 0 ? start : points[i - 1]; };
  for (int i = 0; i < m.size_; ++i) {
    for (int j = i + 1; j < m.size_; ++j) {
      const Point3& a = at(i);
      const Point3& b = at(j);
      const double d = std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) +
                                 (a.z - b.z) * (a.z - b.z));
      if (!std::isfinite(d)) throw std::invalid_argument("from_points: coordinates must be finite");
      m.data_[static_cast<std::size_t>(i) * m.size_ + j] = d;
      m.data_[static_cast<std::size_t>(j) * m.size_ + i] = d;
    }
  }
  return m;
}

CostMatrix CostMatrix::from_dense(const std::vector<double>& values) {
  const auto m = static_cast<int>(std::llround(std::sqrt(static_cast<double>(values.size()))));
  if (m < 1 || static_cast<std::size_t>(m) * m != values.size()) {
    std::ostringstream os;
    os << "from_dense: " << values.size() << " values is not (n+1)^2 for any n >= 0";
    throw std::invalid_argument(os.str());
  }
  CostMatrix out(m - 1);
  for (int i = 0; i < m; ++i) {
    for (int j = i + 1; j < m; ++j) {
      const double a = values[static_cast<std::size_t>(i) * m + j];
      const double b = values[static_cast<std::size_t>(j) * m + i];
      if (!std::isfinite(a) || !std::isfinite(b) || a < 0.0 || b < 0.0 ||
          std::abs(a - b) > 1e-9 * std::max(1.0, std::max(a, b))) {
        std::ostringstream os;
        os << "from_dense: c(" << i << "," << j << ") = " << a << " and c(" << j << "," << i
           << ") = " << b << ": costs must be finite, >= 0 and symmetric";
        throw std::invalid_argument(os.str());
      }
      out.set(i, j, 0.5 * (a + b));
    }
  }
  return out;
}

void CostMatrix::reset(int num_points) {
  if (num_points < 0) throw std::invalid_argument(out_of_range("num_points", num_points, ">= 0"));
  size_ = num_points + 1;
  data_.assign(static_cast<std::size_t>(size_) * size_, 0.0);
}

void CostMatrix::set(int i, int j, double cost) {
  if (i < 0 || i >= size_ || j < 0 || j >= size_) {
    std::ostringstream os;
    os << "CostMatrix::set: index (" << i << "," << j << ") outside [0," << size_ << ")";
    throw std::invalid_argument(os.str());
  }
  if (!std::isfinite(cost) || cost < 0.0) {
    throw std::invalid_argument(out_of_range("CostMatrix::set cost", cost, "finite and >= 0"));
  }
  data_[static_cast<std::size_t>(i) * size_ + j] = cost;
  data_[static_cast<std::size_t>(j) * size_ + i] = cost;
}

// --- Basic functions ---

double open_path_cost(const CostMatrix& cost, const std::vector<int>& order) {
  const int n = cost.num_points();
  double total = 0.0;
  int prev = 0;
  for (const int k : order) {
    if (k < 0 || k >= n) {
      std::ostringstream os;
      os << "open_path_cost: point index " << k << " outside [0," << n << ")";
      throw std::invalid_argument(os.str());
    }
    total += cost(prev, k + 1);
    prev = k + 1;
  }
  return total;
}

bool is_permutation_of(const std::vector<int>& order, int n) {
  std::vector<char> seen;
  return is_permutation_with(order, n, seen);
}

std::vector<int> nearest_neighbour_order(const CostMatrix& cost) {
  const int n = cost.num_points();
  std::vector<int> order;
  order.reserve(n);
  std::vector<char> used(static_cast<std::size_t>(n) + 1, 0);
  int cur = 0;
  for (int step = 0; step < n; ++step) {
    int best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    const double* row = cost.row(cur);
    for (int j = 1; j <= n; ++j) {
      if (!used[j] && (best < 0 || row[j] < best_d)) {
        best = j;
        best_d = row[j];
      }
    }
    used[best] = 1;
    order.push_back(best - 1);
    cur = best;
  }
  return order;
}

void SubsetPaths::build(const CostMatrix& cost) {
  const int n = cost.num_points();
  if (n > kMaxExactPoints) {
    std::ostringstream os;
    os << "SubsetPaths: n = " << n << " exceeds kMaxExactPoints = " << kMaxExactPoints;
    throw std::invalid_argument(os.str());
  }
  n_ = n;
  const std::size_t full = (std::size_t{1} << n) - 1;
  h_.assign((full + 1) * static_cast<std::size_t>(n), 0.0);
  next_.assign((full + 1) * static_cast<std::size_t>(n), -1);
  // h[S][j] = min over k in S \ {j} of c(j, k) + h[S \ {j}][k]; S \ {j} < S, so it is done.
  for (std::size_t S = 1; S <= full; ++S)
    for (int j = 0; j < n; ++j) {
      if (!(S >> j & 1)) continue;
      const std::size_t rest = S & ~(std::size_t{1} << j);
      if (rest == 0) continue;  // h = 0, no next
      double best = std::numeric_limits<double>::infinity();
      int pick = -1;
      for (int k = 0; k < n; ++k) {
        if (!(rest >> k & 1)) continue;
        const double v = cost(j + 1, k + 1) + h_[rest * n + k];
        if (v < best) best = v, pick = k;
      }
      h_[S * n + j] = best;
      next_[S * n + j] = static_cast<signed char>(pick);
    }
}

void SubsetPaths::path(std::uint64_t subset, const double* from_start, std::vector<int>& order) const {
  order.clear();
  std::size_t S = subset;
  int first = -1;
  double best = 0;
  for (int j = 0; j < n_; ++j) {
    if (!(S >> j & 1)) continue;
    const double v = from_start[j] + h_[S * n_ + j];
    if (first < 0 || v < best) first = j, best = v;
  }
  for (int at = first; at >= 0;) {
    order.push_back(at);
    const int k = next_[S * n_ + at];
    S &= ~(std::size_t{1} << at);
    at = k;
  }
}

std::vector<int> exact_order(const CostMatrix& cost) {
  const int n = cost.num_points();
  if (n == 0) return {};
  SubsetPaths t;
  t.build(cost);
  std::vector<int> order;
  t.path((std::uint64_t{1} << n) - 1, cost.row(0) + 1, order);
  return order;
}

// --- Local search ---

std::string LocalSearchOptions::validate() const {
  if (or_opt_max_segment < 1) {
    return out_of_range("LocalSearchOptions.or_opt_max_segment", or_opt_max_segment, ">= 1");
  }
  if (max_moves < 0) return out_of_range("LocalSearchOptions.max_moves", max_moves, ">= 0");
  if (!(min_gain >= 0) || !std::isfinite(min_gain))
    return out_of_range("LocalSearchOptions.min_gain", min_gain, "finite and >= 0");
  if (max_sweeps < 0) return out_of_range("LocalSearchOptions.max_sweeps", max_sweeps, ">= 0");
  return {};
}

LocalSearchResult local_search(const CostMatrix& cost, std::vector<int>& order,
                               const LocalSearchOptions& options, LocalSearchWorkspace& ws) {
  if (const std::string err = options.validate(); !err.empty()) throw std::invalid_argument(err);
  const int n = cost.num_points();
  check_permutation(order, n, "local_search: order", ws.seen);

  ws.seq.resize(static_cast<std::size_t>(n) + 1);
  int* s = ws.seq.data();
  s[0] = 0;
  for (int k = 0; k < n; ++k) s[k + 1] = order[k] + 1;

  LocalSearchResult result;
  double current = open_path_cost(cost, order);
  const double gain = options.min_gain > 0 ? options.min_gain : min_gain(current);
  for (int sweep = 0; result.moves < options.max_moves; ++sweep) {
    if (options.max_sweeps > 0 && sweep == options.max_sweeps) break;
    int applied = 0;
    if (options.improvement == Improvement::kFirst) {
      if (options.two_opt) {
        applied += sweep_two_opt_first(cost, s, n, current, gain, options.max_moves - result.moves);
      }
      if (options.or_opt && result.moves + applied < options.max_moves) {
        applied += sweep_or_opt_first(cost, s, n, options.or_opt_max_segment, current, gain,
                                      options.max_moves - result.moves - applied);
      }
    } else {
      const BestMove m = find_best_move(cost, s, n, options);
      if (m.delta < -gain) {
        if (m.two_opt) {
          std::reverse(s + m.i, s + m.j + 1);
        } else {
          apply_or_opt(s, m.i, m.len, m.j, m.reversed);
        }
        current += m.delta;
        applied = 1;
      }
    }
    result.moves += applied;
    if (applied == 0) {
      result.converged = true;
      break;
    }
  }
  for (int k = 0; k < n; ++k) order[k] = s[k + 1] - 1;
  result.cost = open_path_cost(cost, order);
  return result;
}

LocalSearchResult local_search(const CostMatrix& cost, std::vector<int>& order,
                               const LocalSearchOptions& options) {
  LocalSearchWorkspace ws;
  return local_search(cost, order, options, ws);
}

// --- build_tour ---

std::string TourOptions::validate() const {
  if (exact_max_points < 0 || exact_max_points > kMaxExactPoints) {
    return out_of_range("TourOptions.exact_max_points", exact_max_points,
                        "in [0, kMaxExactPoints = 18]");
  }
  if (perturbations < 0) return out_of_range("TourOptions.perturbations", perturbations, ">= 0");
  if (std::string err = local_search.validate(); !err.empty()) return "TourOptions." + err;
  return {};
}

TourResult solve_tour(const CostMatrix& cost, const TourOptions& options) {
  if (const std::string err = options.validate(); !err.empty()) throw std::invalid_argument(err);
  const int n = cost.num_points();
  const bool has_initial = !options.initial_order.empty();
  if (has_initial) {
    std::vector<char> seen;
    check_permutation(options.initial_order, n, "TourOptions.initial_order", seen);
  }

  TourResult result;
  if (n <= 1) {
    result.method = TourMethod::kTrivial;
    result.order = n == 1 ? std::vector<int>{0} : std::vector<int>{};
  } else if (n <= options.exact_max_points) {
    result.method = TourMethod::kExact;
    result.order = exact_order(cost);
  } else {
    result.method = TourMethod::kHeuristic;
    LocalSearchWorkspace ws;
    result.order = nearest_neighbour_order(cost);
    LocalSearchResult ls = local_search(cost, result.order, options.local_search, ws);
    result.local_search_moves += ls.moves;
    double best = ls.cost;
    std::vector<int> cand;
    cand.reserve(n);
    if (has_initial) {
      cand = options.initial_order;
      ls = local_search(cost, cand, options.local_search, ws);
      result.local_search_moves += ls.moves;
      if (ls.cost < best) {
        best = ls.cost;
        std::swap(result.order, cand);
      }
    }
    util::Rng rng(options.seed, 0x70757273ULL);  // "tour" stream
    for (int round = 0; round < options.perturbations; ++round) {
      cand = result.order;
      if (options.perturbation == Perturbation::kRandomRestart) {
        for (int k = n - 1; k > 0; --k) {
          std::swap(cand[k], cand[rng.below(static_cast<std::uint64_t>(k) + 1)]);
        }
      } else {
        // Double bridge on the open path: cuts 0 <= a < b < c <= n, A B C D -> A C B D.
        int cut[3];
        do {
          for (int& x : cut) x = static_cast<int>(rng.below(static_cast<std::uint64_t>(n) + 1));
          std::sort(cut, cut + 3);
        } while (cut[0] == cut[1] || cut[1] == cut[2]);
        std::rotate(cand.begin() + cut[0], cand.begin() + cut[1], cand.begin() + cut[2]);
      }
      ls = local_search(cost, cand, options.local_search, ws);
      result.local_search_moves += ls.moves;
      if (ls.cost < best - min_gain(best)) {
        best = ls.cost;
        std::swap(result.order, cand);
        ++result.improving_rounds;
      }
    }
  }
  result.cost = open_path_cost(cost, result.order);
  if (has_initial) {
    const double initial_cost = open_path_cost(cost, options.initial_order);
    if (initial_cost < result.cost) {
      result.order = options.initial_order;
      result.cost = initial_cost;
    }
  }
  return result;
}

std::vector<int> build_tour(const CostMatrix& cost, const TourOptions& options) {
  return solve_tour(cost, options).order;
}

}  // namespace tdctm::plan
