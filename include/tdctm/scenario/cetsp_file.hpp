// A planar close-enough TSP instance (the public CETSP benchmark, plan/cetsp.hpp solves it),
// in Mennell's text format:
//   - lines starting with "//" are comments; one of them names the depot, as
//     "//Depot is X, Y, Z" or "//Depot: X, Y, Z" (Z is read and ignored);
//   - every other non-blank line is a target "x y z radius demand" (whitespace-separated;
//     z and demand are read and ignored: the problem is planar and has no capacities).
// Anything else (no depot or a second one, a line of the wrong length, a non-number, NaN, a
// value above 1e9 in magnitude, a negative radius, no target) is refused with a ScenarioError naming the file and the line.
#pragma once
#include <string>
#include <vector>

namespace tdctm::scenario {

struct CetspDisk {
  double x = 0, y = 0, r = 0;
};

struct CetspInstance {
  std::string name;  // the file's stem
  double depot_x = 0, depot_y = 0;
  std::vector<CetspDisk> disks;
};

// Parses an instance's text; `source` names it in messages.
CetspInstance parse_cetsp(const std::string& text, const std::string& source);
// Reads the file at `path`. Throws ScenarioError, also for an unreadable file.
CetspInstance load_cetsp(const std::string& path);

}  // namespace tdctm::scenario
