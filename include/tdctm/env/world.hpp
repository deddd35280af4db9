// A scenario made concrete: parameters, city and channel model, built once and shared
// read-only by every solver and thread (the "model" of the model / workspace split).
#pragma once
#include <string>
#include <vector>

#include "tdctm/channel/channel.hpp"
#include "tdctm/city/city.hpp"
#include "tdctm/scenario/params.hpp"

namespace tdctm::env {

struct World {
  explicit World(const scenario::Params& p);
  // A world with a given city (tests, imported maps); p.gts.count should match its GTs.
  World(const scenario::Params& p, city::City c);
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  scenario::Params params;
  city::City city;
  channel::ChannelModel model;  // the scoring model (the scenario's fading mode)
  scenario::Params los_params;  // the same with fading = los_only: the planners' model
  channel::ChannelModel los_model;
  std::string hash;             // scenario_hash(params)
  std::string world_hash;       // scenario::world_hash(params)
  std::vector<double> file_bits;  // D_k of each GT (gts.file's own sizes, else gts.file_size_bits)
  // False in a believed world of map = "none" (docs/model.md section 10): its city holds no
  // building, and a planner knows the city generator's values (params.city) only.
  bool map_known = true;
  // The stated accuracy of the GT positions (belief.gt_sigma_m: a standard deviation per
  // horizontal axis, m); 0 in the truth.
  double gt_sigma_m = 0;
};

}  // namespace tdctm::env
