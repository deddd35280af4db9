#include "tdctm/plan/sight.hpp"

#include <cmath>

namespace tdctm::plan {

BelievedSight::BelievedSight(std::vector<Vec2> gts, std::optional<city::LosProbability> prob,
                             double p_min, std::optional<city::City> map, double slack_m)
    : gts_(std::move(gts)),
      prob_(std::move(prob)),
      p_min_(p_min),
      map_(std::move(map)),
      slack_m_(slack_m),
      search_(gts_.size()) {}

bool BelievedSight::sees(int k, const Vec3& q) const {
  if (const auto& s = search_[k]) return dist2(q, *s) < 1.0;
  if (map_ && slack_m_ > 0) {
    const Vec2& g = gts_[k];
    for (const Vec2 d : {Vec2{slack_m_, 0}, Vec2{-slack_m_, 0}, Vec2{0, slack_m_}, Vec2{0, -slack_m_}})
      if (const Vec3 at{g.x + d.x, g.y + d.y, 0.0};
          !map_->on_footprint(at.x, at.y) && !map_->los(at, q))
        return false;  // (a GT cannot stand on a footprint)
  }
  if (!prob_) return true;
  const double r = std::hypot(q.x - gts_[k].x, q.y - gts_[k].y);
  return (*prob_)(r, q.z) >= p_min_;
}

void BelievedSight::set_search(int k, const std::optional<Vec3>& point) { search_[k] = point; }

}  // namespace tdctm::plan
