#include "tdctm/env/world.hpp"

#include "tdctm/scenario/world_files.hpp"

namespace tdctm::env {

namespace {
scenario::Params los_of(scenario::Params p) {
  p.channel.fading = scenario::Fading::kLosOnly;
  return p;
}
}  // namespace

World::World(const scenario::Params& p)
    : params(p),
      city(params),
      model(params, city),
      los_params(los_of(p)),
      los_model(los_params, city),
      hash(scenario::scenario_hash(p)),
      world_hash(scenario::world_hash(p)),
      file_bits(scenario::gt_file_bits(p, city.gt_count())) {}

World::World(const scenario::Params& p, city::City c)
    : params(p),
      city(std::move(c)),
      model(params, city),
      los_params(los_of(p)),
      los_model(los_params, city),
      hash(scenario::scenario_hash(p)),
      world_hash(scenario::world_hash(p)),
      file_bits(scenario::gt_file_bits(p, city.gt_count())) {}

}  // namespace tdctm::env
