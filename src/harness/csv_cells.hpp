// The cells of compare's CSV files (outputs.cpp, seeds.cpp): one quoting rule, one number format.
#pragma once
#include <cmath>
#include <cstdio>
#include <string>

namespace tdctm::harness::cells {

// A text cell, quoted (with doubled quotes) when it holds a comma, a quote or a line break.
inline std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) {
    if (c == '"') q += '"';
    q += c;
  }
  return q + "\"";
}

// Doubles in CSV: 17 significant digits round-trip; NaN and infinities as an empty field
// (pandas: NaN).
inline std::string num(double v) {
  if (!std::isfinite(v)) return "";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace tdctm::harness::cells
