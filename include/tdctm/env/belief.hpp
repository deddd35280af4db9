// What the solvers are told (docs/model.md section 10): the parameters of the believed world,
// built from the truth's parameters and city with the errors of [belief]. The harness builds
// it beside the truth; a solver prepares, plans and reads its map in it, and every run is
// flown and scored in the truth.
#pragma once
#include <memory>

#include "tdctm/city/city.hpp"
#include "tdctm/env/world.hpp"
#include "tdctm/scenario/params.hpp"

namespace tdctm::env {

// The truth's parameters when the belief is the truth. Otherwise the truth's channel, UAV,
// mission and city generator values, with the believed buildings (city.file "belief";
// none with map = "none") and the believed GT positions (gts.file "belief"), and no belief of
// their own. Each kind of error has its own random stream of belief.seed, and building i's
// draws do not depend on the other errors' sizes: the buildings dropped at drop = 0.1 are
// also dropped at 0.25 (common random numbers across a sweep).
//   drop: building i is missing when its uniform draw is below drop.
//   height_sigma: its height times exp(height_sigma N(0, 1)).
//   shift_sigma_m: its footprint moved by shift_sigma_m N(0, 1) per axis, kept inside the
//     area; a shift that would cover a true GT is not made.
//   add: round(add x the true count) phantoms, squares of the true buildings' mean side,
//     uniform inside the area, heights drawn like the generator's (Rayleigh of
//     city.height_scale_m in [city.height_min_m, city.height_max_m]); none covers a true GT.
//   gt_sigma_m: each GT moved by gt_sigma_m N(0, 1) per axis, kept inside the area and out of
//     the believed buildings (redrawn; the true position after 100 draws).
scenario::Params believed_params(const scenario::Params& truth, const city::City& true_city);
// The world of believed_params beside the truth's, or null when the belief is the truth (the
// solvers are then given the truth's world itself).
std::unique_ptr<World> believed_world(const World& truth);

}  // namespace tdctm::env
