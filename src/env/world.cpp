#include "tdctm/env/world.hpp"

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
      world_hash(scenario::world_hash(p)) {}

World::World(const scenario::Params& p, city::City c)
    : params(p),
      city(std::move(c)),
      model(params, city),
      los_params(los_of(p)),
      los_model(los_params, city),
      hash(scenario::scenario_hash(p)),
      world_hash(scenario::world_hash(p)) {}

}  // namespace tdctm::env
