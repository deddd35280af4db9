// A lower bound on the mission time of one realization: no policy, however it moves, finishes
// that realization's mission sooner in the environment as simulated (docs/model.md section 4 to 6, the scenario's
// own fading mode and the realization's own fading draws).
//
// What it uses, and why each part holds (the proof; tests/test_bound.cpp checks each step):
//
// 1. Wake disks. GT k wakes at step n only if rho1 = (P/sigma^2) c / d^2 |g_{k,n}[0]|^2 >=
//    rho_th, with c the larger of the LoS and NLoS gains at 1 m and d >= z_min (the UAV flies at
//    z >= z_min, GTs stand at z = 0). g_{k,n}[0] = sqrt(G/(G+1)) + sqrt(1/(G+1)) g~_{k,n}[0]
//    (a_k[0] = 1 whatever the angle) is a pure function of (fading seed, n, k), so
//    U_k = max over n = 1..N_max of |g_{k,n}[0]|^2 is known before any policy runs (1 in
//    los_only). Every position that wakes GT k at any step lies horizontally within
//    r_k = sqrt((P/sigma^2) c U_k / rho_th - z_min^2) of the GT (no r_k: the GT can never
//    wake, and the bound is +infinity). With the step's own draw, r_{k,n}.
// 2. Steps. A step moves the UAV at most s = v_max delta_ft (a cancelled move: 0), and every
//    GT is woken at the end of some step n_k >= 1, at a point of its disk. Ordering the GTs by
//    n_k, the path p_0 (start), p_1, ..., p_S passes the points p_{n_k} in that order, so
//    S s >= its length >= sum of the gaps between consecutive disks in that order, where
//    gap(i, j) = max(0, |w_i - w_j| - r_i - r_j) and gap(start, j) = max(0, |p_0 - w_j| - r_j)
//    (horizontal distances: a 3D step is at least as long as its horizontal part). So S >=
//    L / s, with L the least such sum over all orders: a shortest Hamiltonian path from the
//    start in the gap graph, lower-bounded by its exact value (Held-Karp, up to
//    kExactGts GTs) or else by the Held-Karp 1-tree (Lagrangian) bound. Also S >= n_k for
//    the earliest step at which GT k can wake at all: |p_0 - w_k| - r_{k,n} <= n s. And S >= 1.
// 3. Hover. A woken GT is served in the step it wakes, in a zero-forcing group of at most N_t
//    GTs; each GT is in exactly one group, so there are at least m = ceil(K / N_t) groups. A
//    group's streams share rho2 = K_g / trace((H H^H)^-1) <= max over its members of
//    (H H^H)_kk = (P/sigma^2) |h_k|^2 (for a positive definite matrix, (A^-1)_kk >= 1/A_kk, so
//    the trace is at least sum_k 1/A_kk: rho2 is at most the harmonic mean of the A_kk), and a
//    lone GT's maximum-ratio rho2 is (P/sigma^2) |h_k|^2 itself. |h_k|^2 <= c / z_min^2 V_k,
//    V_k = max over n of (sqrt(G/(G+1)) sqrt(N_t) + sqrt(1/(G+1)) |g~_{k,n}|)^2 (triangle
//    inequality; N_t in los_only). So a group lasts at least min over its members of
//    tau_k = D_k / (W log2(1 + (P/sigma^2) c V_k / z_min^2)), and the hover time of a mission
//    is at least the sum of the m smallest tau_k. (With files of different sizes a group lasts
//    max_j D_j / R_g >= D_k* / R_k*^max for k* its member of largest (H H^H)_kk, so still at
//    least the smallest tau of its members.)
// 4. Mission time = sum over steps of (delta_ft + hover) >= S_min delta_ft + H_min.
// 5. Shadows and one wake point per GT (tighter than the gaps of 2, which let the
//    path enter a disk at one point and leave it from another). If the NLoS gain cannot wake GT
//    k at any draw (snr_c_NLoS U_k / rho_th < z_min^2), every wake position of GT k also has
//    LoS to it. The shadow of one closed box B seen from the GT, {q : [w_k, q] meets B}, is
//    convex: for q1 = w + t1 (b1 - w), q2 = w + t2 (b2 - w) with t1, t2 >= 1 and b1, b2 in B,
//    l q1 + (1 - l) q2 = w + T (b' - w) with T = l t1 + (1 - l) t2 >= 1 and
//    b' = (l t1 b1 + (1 - l) t2 b2) / T in B. So a box whose 8 corners one building shadows is
//    NLoS everywhere. The flight band above each column of a kColumnM grid is cut into slabs of
//    kColumnM height; a column with every slab so shadowed (each by one building), or farther
//    than r_k, holds no wake position of GT k: the others ("open") cover GT k's wake positions
//    horizontally. The open columns are grouped into blocks of kBlockColumns x kBlockColumns;
//    with p_k the point where GT k is woken, in a block a_k of GT k, the path is at least
//    |p_0 - p_{k1}| + |p_{k1} - p_{k2}| + ... in the order of the wake steps, and each term at
//    least the distance between the bounding boxes of the blocks (of their open columns). So
//    L >= the shortest path from the start that visits one block of each GT: a generalized
//    travelling-salesman path, solved exactly by dynamic programming over (GTs visited, last
//    block), for the K GTs if K <= kRegionGts, else for kRegionGts of them chosen farthest-first
//    from the start (a path through all wake points passes through those of any subset).
//    L is the larger of this and the gap bound of 2.
//
// What it ignores (why it is still loose): detours around buildings, that a GT woken at its
// region's edge needs a long hover, and that the best draws of different GTs fall on
// different steps.
#pragma once
#include <memory>
#include <vector>

#include "tdctm/env/env.hpp"
#include "tdctm/env/world.hpp"

namespace tdctm::harness {

// Exact shortest Hamiltonian path (Held-Karp) up to this many GTs; the 1-tree bound beyond.
inline constexpr int kExactGts = 16;
// Section 5: GTs of the exact region path, the column size (m) and the block size (columns).
// Measured (docs/bound.md; mean bound over compare's 25 realizations at K = 10 / 25 / 40):
// 3-column blocks 50.0 / 59.7 / 77.2 s, about 30 ms per realization; 5-column blocks about
// 45 / 52 / 70 s; 2-column blocks about 53 / 64 / 80 s for ten times the time.
inline constexpr int kRegionGts = 10;
inline constexpr double kColumnM = 10.0;
inline constexpr int kBlockColumns = 3;

struct MissionBound {
  double time_s = 0;     // lower bound on the mission time (+inf: some GT can never wake)
  int steps = 0;         // lower bound on the steps
  double path_m = 0;     // lower bound L on the horizontal path (the larger of the two below)
  double gap_path_m = 0;     // the gap graph's (section 2)
  double region_path_m = 0;  // the shadowed regions' (section 5; 0 if not computed)
  int region_gts = 0;        // GTs of the region path
  double hover_s = 0;    // lower bound on the total hover time
  int earliest_step = 0; // the largest earliest wake step over the GTs
  std::vector<double> radius_m;  // r_k, horizontal wake radius per GT (NaN: never wakes)
};

// Section 5's shadow map of one world: per GT, which columns of the kColumnM grid may hold a
// position with LoS to it (the others are NLoS at every height of the flight band). The same
// for every realization of the world, so compare builds it once per scenario; thread-safe.
class WakeShadows {
 public:
  explicit WakeShadows(const env::World& world);
  ~WakeShadows();
  // Columns within `radius_m` (horizontally, nearest point) of GT k: a square window of the
  // global column grid, open[(j - j0) * n + (i - i0)] != 0 when column (i, j) may hold LoS.
  struct Window {
    int i0 = 0, j0 = 0, n = 0;
    double radius_m = 0;
    std::vector<char> open;
  };
  std::shared_ptr<const Window> window(int k, double radius_m) const;
  int columns() const { return cols_; }  // per side

 private:
  const env::World* w_;
  int cols_ = 0;
  struct Cache;
  std::unique_ptr<Cache> cache_;
};

// shadows: the world's shadow map, reused (nullptr: built for this call).
MissionBound mission_lower_bound(const env::World& world, const env::Realization& r,
                                 const WakeShadows* shadows = nullptr);

// The bound on a Hamiltonian path's length in a gap graph (exposed for tests): gaps[0][j + 1]
// from the start to GT j, gaps[i + 1][j + 1] between GTs; symmetric, >= 0. Exact (Held-Karp)
// for up to kExactGts GTs, else the 1-tree bound with subgradient steps (never above exact).
double path_lower_bound(const std::vector<std::vector<double>>& gaps);
// The 1-tree Lagrangian bound alone (tests compare it with the exact value).
double one_tree_bound(const std::vector<std::vector<double>>& gaps, int iterations = 200);
// The exact shortest Hamiltonian path from node 0 (n - 1 <= kExactGts).
double exact_path(const std::vector<std::vector<double>>& gaps);

}  // namespace tdctm::harness
