#include "tdctm/env/actions.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace tdctm::env {

std::vector<Action> parse_actions(const std::string& text, const std::string& source) {
  std::vector<Action> out;
  std::istringstream in(text);
  std::string line;
  int no = 0;
  while (std::getline(in, line)) {
    ++no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    if (no == 1 && line.find_first_of("0123456789") == std::string::npos) continue;  // header
    const std::string where = source + ":" + std::to_string(no);
    if (line.find('\0') != std::string::npos)
      throw ActionsError(where + ": contains a NUL byte; each line is v,phi,theta");
    std::stringstream ss(line);
    std::string item;
    double v[3];
    int n = 0;
    while (std::getline(ss, item, ',')) {
      const auto b = item.find_first_not_of(" \t"), e = item.find_last_not_of(" \t");
      item = b == std::string::npos ? "" : item.substr(b, e - b + 1);
      errno = 0;
      char* end = nullptr;
      const double x = std::strtod(item.c_str(), &end);
      if (item.empty() || *end != '\0' || errno == ERANGE)
        throw ActionsError(where + ": \"" + item.substr(0, 40) +
                           "\" is not a number; each line is v,phi,theta");
      if (!std::isfinite(x))
        throw ActionsError(where + ": \"" + item + "\": NaN and infinity are not allowed");
      if (n < 3) v[n] = x;
      ++n;
    }
    if (n != 3)
      throw ActionsError(where + ": " + std::to_string(n) +
                         " values; each line is v,phi,theta (m/s, radians, radians)");
    out.push_back({v[0], v[1], v[2]});
  }
  return out;
}

std::vector<Action> read_actions(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ActionsError("--actions " + path + ": cannot open the file for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ActionsError("--actions " + path + ": read error");
  return parse_actions(ss.str(), path);
}

}  // namespace tdctm::env
