// The user's own world: GTs and buildings read from files instead of drawn from
// seeds. Formats (detected by content: a file whose first non-blank character is '{' is JSON):
//   GTs (gts.file):        CSV with a header naming x, y and optionally file_size_bits (any
//                          order; '#' starts a comment line), or the JSON of `tdctm city --json`
//                          ("gts": [[x, y], ...], optional "gt_file_size_bits": [...]).
//   buildings (city.file): CSV with the header x0, y0, x1, y1, height; the JSON of
//                          `tdctm city --json` ("buildings": [[x0, y0, x1, y1, h], ...]); or a
//                          GeoJSON FeatureCollection of Polygon features whose single ring is an
//                          axis-aligned rectangle, with a numeric "height" property. Coordinates
//                          are metres in the scenario's frame ([0, D]^2), not longitude/latitude.
// Anything else (a non-rectangular polygon, a missing height, a hole, a non-number) is refused
// with a ScenarioError naming the file, the line or feature, and what is allowed; nothing is
// silently changed. Checks that need the whole scenario (inside the area, overlapping
// footprints, a GT inside a building) are validate()'s and the city's.
#pragma once
#include <string>
#include <vector>

#include "tdctm/scenario/params.hpp"

namespace tdctm::scenario {

// Parse a file's text; `source` names it in messages. Throw ScenarioError.
std::vector<GtSpec> parse_gts_file(const std::string& text, const std::string& source);
std::vector<BuildingSpec> parse_buildings_file(const std::string& text, const std::string& source);

// Read the file at `path` (a relative path is taken from base_dir, "" = the working directory)
// into p: gts.file / gts.given (and gts.count = their number), or city.file / city.buildings.
// Throw ScenarioError (also for an unreadable file).
void load_gts_file(Params& p, const std::string& path, const std::string& base_dir);
void load_city_file(Params& p, const std::string& path, const std::string& base_dir);

// The file size D_k of GTs 0..count-1: its own from gts.file where given, else
// gts.file_size_bits.
std::vector<double> gt_file_bits(const Params& p, int count);

}  // namespace tdctm::scenario
