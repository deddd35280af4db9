// Action files: one `v,phi,theta` line per step (m/s, radians, radians); blank lines, `#`
// comments and a header line without digits are skipped.
#pragma once
#include <stdexcept>
#include <string>
#include <vector>

#include "tdctm/env/env.hpp"

namespace tdctm::env {

class ActionsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Parses the text of an action file; source names it in messages ("FILE:LINE: what").
// Throws ActionsError for a malformed line, a NaN or an infinity.
std::vector<Action> parse_actions(const std::string& text, const std::string& source);
// Reads and parses a file. Throws ActionsError (also when the file cannot be read).
std::vector<Action> read_actions(const std::string& path);

}  // namespace tdctm::env
