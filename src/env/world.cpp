#include "tdctm/env/world.hpp"

#include "tdctm/scenario/world_files.hpp"

namespace tdctm::env {

namespace {
scenario::Params los_of(scenario::Params p) {
  p.channel.fading = scenario::Fading::kLosOnly;
  return p;
}

std::vector<double> bits_of(const scenario::Params& p, int gts) {
  auto b = scenario::gt_file_bits(p);
  b.resize(static_cast<size_t>(gts), p.gts.file_size_bits);
  return b;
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
      file_bits(bits_of(p, city.gt_count())) {}

World::World(const scenario::Params& p, city::City c)
    : params(p),
      city(std::move(c)),
      model(params, city),
      los_params(los_of(p)),
      los_model(los_params, city),
      hash(scenario::scenario_hash(p)),
      world_hash(scenario::world_hash(p)),
      file_bits(bits_of(p, city.gt_count())) {}

}  // namespace tdctm::env
