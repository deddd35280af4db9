// A planner's belief of which GT links are clear (docs/model.md section 10), as a
// city::SightRule on the planner's own model world, so that its coverage regions, hover plans
// and los_only predictions all follow it:
//   - with no map (map = "none"), a link is believed clear when its line-of-sight probability
//     (city/los_probability.hpp) is at least p_min;
//   - told GT positions with an error (a slack of slack_m), a link is believed clear when the
//     map also gives sight from the four ground points slack_m from the GT's position along
//     the axes;
//   - a GT the UAV found asleep where it should have woken is searched for (plan::search_point):
//     its link is then believed clear only at the search point the UAV is sent to next.
// One rule per mission under way (set_search changes it between decisions, single-threaded).
#pragma once
#include <optional>
#include <vector>

#include "tdctm/city/city.hpp"
#include "tdctm/city/los_probability.hpp"

namespace tdctm::plan {

class BelievedSight final : public city::SightRule {
 public:
  // gts: the believed GT positions; prob empty: the map is known (no probability test);
  // map: the believed buildings, for the slack test (slack_m 0: none).
  BelievedSight(std::vector<Vec2> gts, std::optional<city::LosProbability> prob, double p_min,
                std::optional<city::City> map = std::nullopt, double slack_m = 0);
  bool sees(int k, const Vec3& q) const override;
  // GT k is searched for at `point` (null: not searched, the probability rule again).
  void set_search(int k, const std::optional<Vec3>& point);
  bool searched(int k) const { return search_[k].has_value(); }
  const std::optional<Vec3>& search_point(int k) const { return search_[k]; }
  const std::optional<city::LosProbability>& probability() const { return prob_; }
  double p_min() const { return p_min_; }
  const std::optional<city::City>& map() const { return map_; }
  double slack_m() const { return slack_m_; }

 private:
  std::vector<Vec2> gts_;
  std::optional<city::LosProbability> prob_;
  double p_min_ = 0;
  std::optional<city::City> map_;
  double slack_m_ = 0;
  std::vector<std::optional<Vec3>> search_;
};

}  // namespace tdctm::plan
