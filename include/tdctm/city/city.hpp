// The city of docs/model.md sections 2 and 3: buildings (closed boxes), ground terminals, and a fast
// line-of-sight query on a uniform 2D grid. Immutable once built; shared by all threads.
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#include "tdctm/scenario/params.hpp"
#include "tdctm/util/geometry.hpp"

namespace tdctm::city {

// The closed box [x0, x1] x [y0, y1] x [0, h].
struct Building {
  double x0, y0, x1, y1, h;
};

// True iff the closed segment [a, b] meets the closed box (interior or boundary).
bool segment_hits_box(const Vec3& a, const Vec3& b, const Building& box);

// A planner's own rule of which GT links it believes clear, on top of the buildings (a model
// world's: docs/model.md section 10, the line-of-sight probability of a city without a map and
// the links a UAV found blocked). A truth's city never has one.
class SightRule {
 public:
  virtual ~SightRule() = default;
  // Whether GT k is believed to see q (the buildings are tested separately).
  virtual bool sees(int k, const Vec3& q) const = 0;
};

class City {
 public:
  // Buildings from the city seed, GTs from the GT seed (docs/model.md section 2 and 3), or either from the
  // user's files (city.file, gts.file). Throws scenario::ScenarioError when GTs cannot be
  // placed outside the buildings, or a given GT stands on a footprint.
  explicit City(const scenario::Params& p);
  // A city from given buildings and GTs (tests, files). area_m is D.
  City(double area_m, std::vector<Building> buildings, std::vector<Vec2> gts);

  double area_m() const { return area_m_; }
  const std::vector<Building>& buildings() const { return buildings_; }
  const std::vector<Vec2>& gts() const { return gts_; }
  int gt_count() const { return static_cast<int>(gts_.size()); }
  Vec3 gt(int k) const { return {gts_[k].x, gts_[k].y, 0.0}; }
  double max_height_m() const { return max_height_; }
  // {"area_m", "buildings": [[x0, y0, x1, y1, height], ...], "gts": [[x, y], ...]}: what
  // `tdctm city --json` prints and a compare folder keeps beside its paths.
  nlohmann::json to_json() const;
  // Heights as drawn, before the clip (for checks of the generator).
  const std::vector<double>& raw_heights() const { return raw_heights_; }

  // Line of sight between a and b: no building box meets the closed segment. Costs about
  // the grid cells the segment's low part (below the tallest roof) crosses.
  bool los(const Vec3& a, const Vec3& b) const;
  // Line of sight between GT k and q: los(gt(k), q), and the sight rule's when one is set. Every
  // GT link of the channel and the planners goes through this.
  bool sees(int k, const Vec3& q) const {
    return los(gt(k), q) && (!sight_ || sight_->sees(k, q));
  }
  // A copy of this city that also applies rule to its GT links (null: none).
  City with_sight(std::shared_ptr<const SightRule> rule) const {
    City c = *this;
    c.sight_ = std::move(rule);
    return c;
  }
  const SightRule* sight() const { return sight_.get(); }
  // The same by testing every building: the oracle of the tests.
  bool los_brute(const Vec3& a, const Vec3& b) const;
  // The buildings (indices into buildings()) that meet the closed segment [a, b], each once,
  // ascending; out is cleared first. Empty exactly when los(a, b).
  void blockers(const Vec3& a, const Vec3& b, std::vector<int>& out) const;
  // Inside or on the boundary of a building.
  bool inside_building(const Vec3& q) const;
  // Inside or on the boundary of a building's footprint.
  bool on_footprint(double x, double y) const;

 private:
  void generate(const scenario::CityParams& c);  // the buildings of docs/model.md section 2, from the city seed
  void build_grid();
  template <class F>
  bool for_cells_along(const Vec3& a, const Vec3& b, F&& visit) const;

  double area_m_ = 0;
  double max_height_ = 0;
  std::vector<Building> buildings_;
  std::vector<double> raw_heights_;
  std::vector<Vec2> gts_;
  // Uniform grid: cell (i, j) lists the buildings whose footprint (slightly enlarged, so that
  // boundaries shared by two cells count in both) overlaps it. CSR layout.
  int cells_ = 1;
  double cell_m_ = 1;
  std::vector<int> cell_start_;
  std::vector<int> cell_items_;
  std::shared_ptr<const SightRule> sight_;
};

}  // namespace tdctm::city
