// Service regions: the UAV positions from which a GT wakes in the planners' los_only model.
//
// Region of GT k = { q in [0, D]^2 x [z_min, z_max] : rho1_k(q) >= rho_th * 10^(margin_db/10),
// with rho1 of the los_only mode (LoS by City::los, path loss of docs/model.md section 4), and q farther than
// clearance_m from every building }. With margin 0 and clearance 0 this is exactly what
// `tdctm inspect` prints as "wakes".
//
// Membership ("does q serve k", "which GTs does q serve") is computed exactly (a distance test
// and one LoS query per GT in range, about a microsecond). The region is also sampled on a grid
// of nodes (cell_m apart horizontally, layer_m vertically, both ends of each axis included);
// every node's membership is the exact one. The grid answers the geometric questions: the
// nearest point of a region (the nearest member node: exact among the nodes, and within half a
// cell diagonal of the true nearest point for regions at least a cell thick; slivers thinner than
// a cell can be missed), and the candidate hover points of the planners. Built once per world,
// shared read-only by all threads.
#pragma once
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tdctm/env/world.hpp"
#include "tdctm/plan/obstacles.hpp"

namespace tdctm::plan {

struct CoverageOptions {
  // SNR margin over rho_th (dB) that a service position must have in the los_only model.
  // Why: the environment scores in the rician mode, where |g_0|^2 (G = 15 dB) has mean 1 and
  // a standard deviation of about 1 dB. Measured with the real Env (test
  // Coverage.RicianWakeRateAtTheRegionEdge: UAV parked on the region's edge, 4000 fading draws
  // per margin, default scenario): a GT wakes there with probability 0.48 at 0 dB margin, 0.79
  // at 1 dB, 0.95 at 2 dB and 0.99 at 3 dB. A planner that flies on into the region when a GT
  // stays asleep gets a new draw at every step with more margin, so 1 dB (a wake range of
  // 187 m instead of 210 m, -11 %) already makes plans survive; larger margins lengthen every
  // leg (the ompl solver's measurements are by its snr_margin_db option).
  double margin_db = 1.0;
  // Horizontal node spacing (m). 5 m: about 0.45 M nodes over 1 km^2 x 11 layers, built in
  // about a second; the nearest-point error is at most half a cell diagonal (4.3 m at 5/5 m).
  double cell_m = 5.0;
  // Vertical spacing of the node layers (m); z_min and z_max are always layers.
  double layer_m = 5.0;
  // Positions closer than this to a building (box inflated by it) are no service positions:
  // planners keep this distance from walls and roofs.
  double clearance_m = 0.0;
  // Ground distance (m) a GT may be from its given position (a belief's stated accuracy,
  // docs/model.md section 10): a service position must wake it with the margin from that much
  // farther away too. 0 = the positions are exact.
  double gt_slack_m = 0.0;
  // Threads for the build (0 = every core). The result does not depend on it.
  int threads = 0;

  std::string validate() const;  // empty = ok, else names the option, its value and range
};

class Coverage {
 public:
  // Throws std::invalid_argument on invalid options.
  Coverage(const env::World& world, const CoverageOptions& options = {});

  const CoverageOptions& options() const { return o_; }
  int gt_count() const { return static_cast<int>(regions_.size()); }
  // rho_th * 10^(margin/10), linear.
  double threshold() const { return th_; }
  // LoS distance (m) at which rho1 falls to threshold().
  double wake_range_m() const { return range_los_; }
  // The inflated buildings of the clearance test.
  const Obstacles& clearance() const { return clear_; }

  // Exact: q in the flight box, clear of buildings, and GT k wakes with the margin.
  bool serves(int k, const Vec3& q) const;
  // Exact: every GT q serves, in increasing index (out is cleared first).
  void served_by(const Vec3& q, std::vector<int>& out) const;
  // Exact, with margin 0 and no clearance: the GT wakes in the los_only mode (what the
  // environment does in that mode; used to predict a los_only rollout).
  bool wakes(int k, const Vec3& q) const;

  // The node grid: nodes (i, j, l) at (i dx, j dy, z_min + l dz).
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  int layers() const { return nl_; }
  double dx() const { return dx_; }
  double dy() const { return dy_; }
  double dz() const { return dz_; }
  Vec3 node(int i, int j, int l) const { return {i * dx_, j * dy_, z_min_ + l * dz_}; }
  bool node_serves(int k, int i, int j, int l) const;
  // Half the diagonal of a grid cell: the nearest-point error bound.
  double node_error_m() const { return err_; }
  // Member nodes of region k (0: the grid sees no way to serve GT k).
  int region_nodes(int k) const { return regions_[k].members; }
  bool coverable(int k) const { return regions_[k].members > 0; }
  // The horizontal node window that holds region k: i in [i0, i0 + wi), j in [j0, j0 + wj).
  struct Window {
    int i0 = 0, j0 = 0, wi = 0, wj = 0;
  };
  Window window(int k) const;

  struct Nearest {
    bool found = false;  // false: region k has no node
    Vec3 point;          // p itself when it serves k, else the nearest member node
    double distance_m = 0;
  };
  // The point of region k nearest to p (see the header comment for the error).
  Nearest nearest(int k, const Vec3& p) const;
  // max(0, nearest distance - node_error_m()); 0 when p serves k; +inf for an empty region.
  // The heuristic distance of the planners' goal regions.
  double distance_lower_bound(int k, const Vec3& p) const;

  double build_s() const { return build_s_; }
  nlohmann::json stats() const;

 private:
  struct Region {
    Window w;
    std::vector<std::uint8_t> bits;  // (l, j - j0, i - i0), row-major
    int members = 0;
    std::vector<Vec3> boundary;  // member nodes with a non-member neighbour
  };
  void build_region(int k);
  bool member(const Region& r, int i, int j, int l) const;

  const env::World* w_;
  CoverageOptions o_;
  Obstacles clear_;
  double th_ = 1, range_los_ = 0, range_any_ = 0;
  double D_ = 0, z_min_ = 0, z_max_ = 0;
  int nx_ = 1, ny_ = 1, nl_ = 1;
  double dx_ = 1, dy_ = 1, dz_ = 0, err_ = 0;
  std::vector<Region> regions_;
  double build_s_ = 0;
};

}  // namespace tdctm::plan
