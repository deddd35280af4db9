#include "tdctm/scenario/cetsp_file.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "tdctm/scenario/load.hpp"

namespace tdctm::scenario {

namespace {

// Coordinates and radii beyond this (in the instance's unit) are refused: the tour's lengths
// would overflow or lose every digit.
constexpr double kMaxMagnitude = 1e9;

[[noreturn]] void fail(const std::string& source, int line, const std::string& what) {
  throw ScenarioError(source + (line > 0 ? ": line " + std::to_string(line) : "") + ": " + what);
}

// A finite number from a whole token.
double number(const std::string& tok, const std::string& source, int line, const std::string& what) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(tok.c_str(), &end);
  if (tok.empty() || *end != '\0' || errno == ERANGE)
    fail(source, line, what + ": \"" + tok + "\" is not a number");
  if (!std::isfinite(v)) fail(source, line, what + ": \"" + tok + "\": NaN and infinity are not allowed");
  if (std::abs(v) > kMaxMagnitude)
    fail(source, line, what + " " + tok + " is too large (allowed: at most 1e9 in magnitude)");
  return v;
}

}  // namespace

CetspInstance parse_cetsp(const std::string& text, const std::string& source) {
  CetspInstance in;
  in.name = std::filesystem::path(source).stem().string();
  std::istringstream is(text);
  std::string raw;
  int n = 0, depot_line = 0;
  while (std::getline(is, raw)) {
    ++n;
    if (!raw.empty() && raw.back() == '\r') raw.pop_back();
    const auto a = raw.find_first_not_of(" \t");
    if (a == std::string::npos) continue;
    const std::string line = raw.substr(a);
    if (line.rfind("//", 0) == 0) {
      std::string c = line.substr(2);
      const auto b = c.find_first_not_of(" \t");
      c = b == std::string::npos ? "" : c.substr(b);
      if (c.rfind("Depot", 0) != 0) continue;
      if (depot_line)
        fail(source, n, "a second depot (the first is on line " + std::to_string(depot_line) + ")");
      std::string rest = c.substr(5);
      const auto s = rest.find_first_not_of(" \t");
      rest = s == std::string::npos ? "" : rest.substr(s);
      if (rest.rfind("is", 0) == 0) rest = rest.substr(2);
      else if (rest.rfind(':', 0) == 0) rest = rest.substr(1);
      else fail(source, n, "the depot line must read \"//Depot is X, Y, Z\" or \"//Depot: X, Y, Z\"");
      std::vector<std::string> tok;
      std::istringstream cs(rest);
      for (std::string t; std::getline(cs, t, ',');) {
        const auto p = t.find_first_not_of(" \t"), q = t.find_last_not_of(" \t");
        tok.push_back(p == std::string::npos ? "" : t.substr(p, q - p + 1));
      }
      if (tok.size() != 2 && tok.size() != 3)
        fail(source, n, "the depot needs \"X, Y, Z\" (or \"X, Y\"), got \"" + rest + "\"");
      in.depot_x = number(tok[0], source, n, "depot x");
      in.depot_y = number(tok[1], source, n, "depot y");
      if (tok.size() == 3) number(tok[2], source, n, "depot z");
      depot_line = n;
      continue;
    }
    std::istringstream ls(line);
    std::vector<std::string> tok;
    for (std::string t; ls >> t;) tok.push_back(t);
    if (tok.size() != 5)
      fail(source, n, "a target is \"x y z radius demand\" (5 numbers), got " +
                          std::to_string(tok.size()) + " fields");
    CetspDisk d;
    d.x = number(tok[0], source, n, "x");
    d.y = number(tok[1], source, n, "y");
    number(tok[2], source, n, "z");
    d.r = number(tok[3], source, n, "radius");
    number(tok[4], source, n, "demand");
    if (d.r < 0) fail(source, n, "radius " + tok[3] + " is negative (allowed: >= 0)");
    in.disks.push_back(d);
  }
  if (!depot_line) fail(source, 0, "no depot: one comment line must read \"//Depot is X, Y, Z\"");
  if (in.disks.empty()) fail(source, 0, "no target: each target is a line \"x y z radius demand\"");
  return in;
}

CetspInstance load_cetsp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw ScenarioError(path + ": cannot be read");
  std::ostringstream ss;
  ss << f.rdbuf();
  return parse_cetsp(ss.str(), path);
}

}  // namespace tdctm::scenario
