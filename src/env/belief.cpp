#include "tdctm/env/belief.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "tdctm/util/rng.hpp"

namespace tdctm::env {

namespace {
// Random streams of a belief's errors (util::Rng(belief.seed, stream)).
constexpr std::uint64_t kStreamDrop = 0xbe11ef01, kStreamHeight = 0xbe11ef02,
                        kStreamShift = 0xbe11ef03, kStreamAdd = 0xbe11ef04, kStreamGt = 0xbe11ef05;

bool covers(const scenario::BuildingSpec& b, double x, double y) {
  return x >= b.x0 && x <= b.x1 && y >= b.y0 && y <= b.y1;
}
}  // namespace

scenario::Params believed_params(const scenario::Params& truth, const city::City& c) {
  const auto& b = truth.belief;
  if (b.is_truth()) return truth;
  scenario::Params p = truth;
  p.belief = {};  // the believed world is what the solvers are told; it has no belief itself
  const double D = c.area_m();
  auto covers_true_gt = [&](const scenario::BuildingSpec& s) {
    return std::any_of(c.gts().begin(), c.gts().end(), [&](const Vec2& g) { return covers(s, g.x, g.y); });
  };
  std::vector<scenario::BuildingSpec> out;
  const auto map = b.effective_map();
  if (map == scenario::BeliefMap::kTruth) {
    for (const auto& x : c.buildings()) out.push_back({x.x0, x.y0, x.x1, x.y1, x.h, ""});
  } else if (map == scenario::BeliefMap::kPerturbed) {
    util::Rng r_drop(b.seed, kStreamDrop), r_height(b.seed, kStreamHeight), r_shift(b.seed, kStreamShift);
    for (const auto& x : c.buildings()) {
      const double u = r_drop.uniform();
      const double factor = std::exp(b.height_sigma * r_height.normal());
      const double dx = b.shift_sigma_m * r_shift.normal(), dy = b.shift_sigma_m * r_shift.normal();
      if (u < b.drop) continue;
      const double w = x.x1 - x.x0, d = x.y1 - x.y0;
      const double x0 = std::clamp(x.x0 + dx, 0.0, std::max(0.0, D - w));
      const double y0 = std::clamp(x.y0 + dy, 0.0, std::max(0.0, D - d));
      scenario::BuildingSpec s{x0, y0, x0 + w, y0 + d, x.h * factor, ""};
      if (covers_true_gt(s)) s = {x.x0, x.y0, x.x1, x.y1, x.h * factor, ""};
      out.push_back(s);
    }
    const int n_true = static_cast<int>(c.buildings().size());
    const int n_add = static_cast<int>(std::lround(b.add * n_true));
    if (n_add > 0) {
      double side = 0;
      for (const auto& x : c.buildings()) side += 0.5 * ((x.x1 - x.x0) + (x.y1 - x.y0));
      side = n_true > 0 ? side / n_true
                        : D / scenario::buildings_per_side(truth.city) * std::sqrt(truth.city.built_fraction);
      side = std::min(side, D);
      util::Rng r_add(b.seed, kStreamAdd);
      const auto& g = truth.city;
      for (int j = 0; j < n_add; ++j)
        for (int tries = 0; tries < 100; ++tries) {
          const double x0 = r_add.uniform(0, D - side), y0 = r_add.uniform(0, D - side);
          const double h = std::clamp(g.height_scale_m * std::sqrt(-2.0 * std::log(1.0 - r_add.uniform())),
                                      g.height_min_m, g.height_max_m);
          const scenario::BuildingSpec s{x0, y0, x0 + side, y0 + side, h, ""};
          if (covers_true_gt(s)) continue;
          out.push_back(s);
          break;
        }
    }
  }
  for (size_t i = 0; i < out.size(); ++i) out[i].where = "believed building " + std::to_string(i);
  // The believed GTs: the true ones, moved by gt_sigma_m, out of the believed buildings.
  std::vector<scenario::GtSpec> gts;
  util::Rng r_gt(b.seed, kStreamGt);
  auto in_building = [&](double x, double y) {
    return std::any_of(out.begin(), out.end(), [&](const auto& s) { return covers(s, x, y); });
  };
  for (int k = 0; k < c.gt_count(); ++k) {
    const Vec3 g = c.gt(k);
    double x = g.x, y = g.y;
    if (b.gt_sigma_m > 0)
      for (int tries = 0; tries < 100; ++tries) {
        const double cx = std::clamp(g.x + b.gt_sigma_m * r_gt.normal(), 0.0, D);
        const double cy = std::clamp(g.y + b.gt_sigma_m * r_gt.normal(), 0.0, D);
        if (in_building(cx, cy)) continue;
        x = cx, y = cy;
        break;
      }
    const double bits = static_cast<size_t>(k) < truth.gts.given.size() ? truth.gts.given[k].file_size_bits : 0.0;
    gts.push_back({x, y, bits, "believed GT " + std::to_string(k)});
  }
  p.city.file = "belief";
  p.city.buildings = std::move(out);
  p.gts.file = "belief";
  p.gts.given = std::move(gts);
  p.gts.count = c.gt_count();
  return p;
}

std::unique_ptr<World> believed_world(const World& truth) {
  if (truth.params.belief.is_truth()) return nullptr;
  auto w = std::make_unique<World>(believed_params(truth.params, truth.city));
  w->map_known = truth.params.belief.effective_map() != scenario::BeliefMap::kNone;
  w->gt_sigma_m = truth.params.belief.gt_sigma_m;
  return w;
}

}  // namespace tdctm::env
