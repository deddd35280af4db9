// Versions of the libraries the solvers use, for the provenance of every result.
#include <ceres/version.h>
#include <nlopt.hpp>
#include <ompl/config.h>

#include <IpoptConfig.h>

#include "tdctm/harness/compare.hpp"

namespace tdctm::harness {

nlohmann::json solver_library_versions() {
  int a = 0, b = 0, c = 0;
  nlopt::version(a, b, c);
  nlohmann::json j;
  // Debian's OMPL leaves OMPL_VERSION empty; its numeric parts are set.
  j["ompl"] = std::to_string(OMPL_MAJOR_VERSION) + "." + std::to_string(OMPL_MINOR_VERSION) + "." +
              std::to_string(OMPL_PATCH_VERSION);
  j["ceres"] = CERES_VERSION_STRING;
  j["ipopt"] = IPOPT_VERSION;
  j["nlopt"] = std::to_string(a) + "." + std::to_string(b) + "." + std::to_string(c);
  return j;
}

}  // namespace tdctm::harness
