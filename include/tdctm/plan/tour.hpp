// Open-path tours from a fixed start: the UAV leaves the start, visits every point once and
// does not come back. Pure routing algorithms on a symmetric cost matrix, with no simulator
// types: nearest neighbour, exact Held-Karp dynamic programming for small n, and 2-opt / Or-opt
// local search with O(1) move evaluation, combined by build_tour().
//
// Indexing: a CostMatrix for n points has n + 1 rows; index 0 is the start and point k
// (k = 0..n-1) is index k + 1. An `order` is a sequence of point indices 0..n-1 (a permutation
// of them for a full tour), never containing the start.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace tdctm::plan {

struct Point3 {
  double x, y, z;
};

// Dense, symmetric (n+1) x (n+1) costs, row-major. Symmetry is an invariant (2-opt reverses
// segments, which is only cost-neutral inside the segment when c(i, j) == c(j, i)); entries are
// finite and >= 0. The diagonal is never read by the algorithms.
class CostMatrix {
 public:
  // n points, all costs zero. Throws std::invalid_argument if num_points < 0.
  explicit CostMatrix(int num_points = 0);

  // Euclidean distances (same unit as the coordinates) between the start and the points.
  static CostMatrix from_points(const Point3& start, const std::vector<Point3>& points);
  // From m * m row-major values, m = n + 1 >= 1. Throws std::invalid_argument unless the size
  // is a perfect square and the off-diagonal entries are finite, >= 0 and symmetric to a
  // relative 1e-9 (the stored matrix is then made exactly symmetric by averaging).
  static CostMatrix from_dense(const std::vector<double>& values_row_major);

  // n points, all costs zero again, reusing the storage (for a matrix refilled per call).
  void reset(int num_points);

  int num_points() const { return size_ - 1; }  // n
  int size() const { return size_; }            // n + 1
  double operator()(int i, int j) const { return data_[static_cast<std::size_t>(i) * size_ + j]; }
  const double* row(int i) const { return data_.data() + static_cast<std::size_t>(i) * size_; }
  // Sets c(i, j) and c(j, i). Throws std::invalid_argument on an index out of [0, size) or a
  // cost that is negative or not finite.
  void set(int i, int j, double cost);

 private:
  int size_ = 1;
  std::vector<double> data_;
};

// Length of start -> order[0] -> order[1] -> ... -> order.back(), no return edge. `order` may
// be any sequence of point indices (a partial route too); 0 for an empty order. Throws
// std::invalid_argument on an index outside [0, n).
double open_path_cost(const CostMatrix& cost, const std::vector<int>& order);

// True if `order` is a permutation of 0..n-1.
bool is_permutation_of(const std::vector<int>& order, int n);

// Greedy tour: from the start, always go to the nearest unvisited point (ties: lowest index).
// O(n^2).
std::vector<int> nearest_neighbour_order(const CostMatrix& cost);

// Largest n accepted by exact_order(): Held-Karp needs 2^n * n doubles plus 2^n * n bytes
// (about 42 MB at n = 18) and 2^n * n^2 steps.
inline constexpr int kMaxExactPoints = 18;

// Shortest open paths over every subset of a set of points, from any start (Held-Karp by
// suffixes): h[S][j] is the shortest path that starts at point j and visits every point of S
// (j in S). It does not depend on the start, so one table answers the shortest path from any
// start over any subset of its points: a caller whose set only shrinks (the unserved GTs of a
// mission) builds it once. 2^n n^2 steps and 2^n n (8 + 1) bytes to build.
class SubsetPaths {
 public:
  // The table over the points of `cost` (the start's row is not read). Throws
  // std::invalid_argument if n > kMaxExactPoints.
  void build(const CostMatrix& cost);
  int num_points() const { return n_; }
  // The shortest open path from a start over the points of `subset` (bit k = point k, at
  // least one), from_start[k] the cost from the start to point k (read for k in subset):
  // the points in order. Ties: the lower point index at each place.
  void path(std::uint64_t subset, const double* from_start, std::vector<int>& order) const;

 private:
  int n_ = 0;
  std::vector<double> h_;           // h_[S * n + j]
  std::vector<signed char> next_;   // the point after j on that path, -1 at its end
};

// An optimal open path over every point (SubsetPaths over the full set). Throws
// std::invalid_argument if n > kMaxExactPoints. Ties: the lower point index at each place.
std::vector<int> exact_order(const CostMatrix& cost);

enum class Improvement {
  kFirst,  // apply the first improving move found while scanning (cheaper per move)
  kBest,   // scan the whole neighbourhood, apply the best move (fewer, larger moves)
};

struct LocalSearchOptions {
  // Segment reversal. O(n^2) candidate moves per sweep, each evaluated in O(1).
  bool two_opt = true;
  // Move a segment of 1..or_opt_max_segment consecutive points elsewhere, in either
  // orientation. Catches the moves 2-opt cannot make without breaking good edges.
  bool or_opt = true;
  // Longest segment Or-opt moves; the classic choice is 3. Cost per sweep grows linearly.
  int or_opt_max_segment = 3;
  Improvement improvement = Improvement::kFirst;
  // Cap on applied improving moves per call: bounds the work (each move costs O(n) to apply,
  // a sweep O(n^2)) when a start is very poor. Reaching it leaves a valid, improved tour.
  int max_moves = 100000;
  // Least gain of an accepted move (same unit as the costs); 0 = 1e-10 (1 + |cost|), relative
  // to the order's cost. Rounding noise never makes the search cycle either way.
  double min_gain = 0;
  // Cap on sweeps over the neighbourhood (0 = none): with kFirst, each sweep applies every
  // improving move it meets in scanning order.
  int max_sweeps = 0;

  std::string validate() const;  // empty = ok, else names the option, its value and range
};

struct LocalSearchResult {
  double cost = 0.0;       // cost of the returned order (recomputed exactly at the end)
  int moves = 0;           // improving moves applied
  bool converged = false;  // true: a local optimum (no improving move left); false: cap hit
};

// Reusable buffers so that repeated local searches (e.g. once per ACO iteration) do not allocate.
struct LocalSearchWorkspace {
  std::vector<int> seq;    // matrix indices: seq[0] = start, seq[1..n] = order + 1
  std::vector<char> seen;  // permutation check of the input order
};

// Improves `order` (a permutation of 0..n-1, modified in place) by 2-opt and/or Or-opt until
// no improving move is left or max_moves moves were applied. Never returns a worse order.
// Throws std::invalid_argument on invalid options or if `order` is not a permutation.
LocalSearchResult local_search(const CostMatrix& cost, std::vector<int>& order,
                               const LocalSearchOptions& options, LocalSearchWorkspace& workspace);
LocalSearchResult local_search(const CostMatrix& cost, std::vector<int>& order,
                               const LocalSearchOptions& options = {});

enum class Perturbation {
  kDoubleBridge,   // swap two random consecutive segments (Or-3opt kick), then descend again
  kRandomRestart,  // start again from a random permutation, then descend
};

struct TourOptions {
  // Use exact Held-Karp when n <= exact_max_points (in [0, kMaxExactPoints]). n = 12 takes
  // ~3 ms and 0.4 MB here; each +1 a bit more than doubles both (n = 18: ~0.3 s, 42 MB).
  int exact_max_points = 12;
  // Local search of the heuristic path (nearest neighbour, then these moves).
  LocalSearchOptions local_search;
  // Iterated local search rounds after the first descent: each kicks the best order so far
  // (or restarts), descends, and keeps the result if it is better. 0 = plain descent. More
  // rounds find better tours on large n at roughly (1 + rounds) times the cost.
  int perturbations = 0;
  Perturbation perturbation = Perturbation::kDoubleBridge;
  // Seed of the perturbations (the result is a deterministic function of inputs and seed).
  std::uint64_t seed = 1;
  // Optional starting order (a permutation of 0..n-1, or empty). When given, the result is
  // never worse than it: it is also improved by local search and competes with the rest.
  std::vector<int> initial_order;

  std::string validate() const;  // empty = ok, else names the option, its value and range
};

enum class TourMethod {
  kTrivial,    // n <= 1
  kExact,      // Held-Karp
  kHeuristic,  // nearest neighbour (and initial order) + local search (+ perturbations)
};

struct TourResult {
  std::vector<int> order;
  double cost = 0.0;
  TourMethod method = TourMethod::kTrivial;
  int local_search_moves = 0;  // improving moves over all descents
  int improving_rounds = 0;    // perturbation rounds that improved the best order
};

// Best open path found under `options`. Throws std::invalid_argument if options.validate()
// fails or initial_order is neither empty nor a permutation of 0..n-1.
TourResult solve_tour(const CostMatrix& cost, const TourOptions& options = {});
// solve_tour(...).order.
std::vector<int> build_tour(const CostMatrix& cost, const TourOptions& options = {});

}  // namespace tdctm::plan
