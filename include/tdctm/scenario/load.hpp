// Reading, overriding and validating scenarios. Every error is a ScenarioError whose message
// names the key, its value and what is allowed; the CLI prints it and exits with code 2.
#pragma once
#include <optional>
#include <stdexcept>
#include <string>

#include "tdctm/scenario/params.hpp"

namespace tdctm::scenario {

class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Overrides from the command line; unset fields keep the file's (or default) value.
struct Overrides {
  std::optional<std::string> preset;
  std::optional<int> K;
  std::optional<std::uint64_t> seed;       // mission.seed
  std::optional<std::uint64_t> city_seed;
  std::optional<std::uint64_t> gt_seed;
  std::optional<std::string> fading;       // "rician" | "los_only"
  std::optional<int> realizations;
};

// Defaults -> preset (file's `preset` key, or overrides.preset) -> file keys -> overrides.
// path empty: no file. Validates the result. Throws ScenarioError.
Params load_scenario(const std::string& path, const Overrides& o = {});
// The same from TOML text (source names it in messages).
Params parse_scenario(const std::string& toml_text, const std::string& source,
                      const Overrides& o = {});

// Throws ScenarioError for the first bad value.
void validate(const Params& p);

// Sets one parameter by its dotted name ("gts.count", "channel.antennas", "city.seed", ...)
// from text, as a sweep does. Throws ScenarioError for an unknown key or a bad value.
void set_by_name(Params& p, const std::string& dotted_key, const std::string& value);

}  // namespace tdctm::scenario
