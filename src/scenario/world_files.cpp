#include "tdctm/scenario/world_files.hpp"

#include <algorithm>
#include <charconv>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "tdctm/scenario/load.hpp"

namespace tdctm::scenario {

namespace {

using nlohmann::json;

[[noreturn]] void fail(const std::string& source, const std::string& where, const std::string& what) {
  throw ScenarioError(source + (where.empty() ? "" : ": " + where) + ": " + what);
}

// The shortest text that reads back as v ("41.6", not 41.600000000000001).
std::string num(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  const auto b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream is(line);
  while (std::getline(is, cell, ',')) out.push_back(trim(cell));
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

bool is_json(const std::string& text) {
  const auto a = text.find_first_not_of(" \t\r\n");
  return a != std::string::npos && text[a] == '{';
}

// A finite number from a whole CSV cell.
double number(const std::string& cell, const std::string& source, const std::string& where,
              const std::string& column) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(cell.c_str(), &end);
  if (cell.empty() || *end != '\0' || errno == ERANGE)
    fail(source, where, "column " + column + ": \"" + cell + "\" is not a number");
  if (!std::isfinite(v))
    fail(source, where, "column " + column + ": \"" + cell + "\": NaN and infinity are not allowed");
  return v;
}

// A CSV table with a header: the rows as cells by column name, each with its line number.
struct CsvRow {
  int line;
  std::vector<double> values;  // in the order of `wanted`; NaN where an optional cell is empty
};

std::vector<CsvRow> read_csv(const std::string& text, const std::string& source,
                             const std::vector<std::string>& required,
                             const std::vector<std::string>& optional) {
  std::vector<std::string> wanted = required;
  wanted.insert(wanted.end(), optional.begin(), optional.end());
  std::string allowed;
  for (const auto& w : wanted) allowed += (allowed.empty() ? "" : ", ") + w;
  std::istringstream is(text);
  std::string line;
  int n = 0;
  std::vector<int> column_of;  // wanted index -> CSV column, -1 absent
  size_t columns = 0;
  std::vector<CsvRow> rows;
  while (std::getline(is, line)) {
    ++n;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const std::string where = "line " + std::to_string(n);
    auto cells = split_csv(t);
    if (column_of.empty()) {
      column_of.assign(wanted.size(), -1);
      for (size_t c = 0; c < cells.size(); ++c) {
        const auto it = std::find(wanted.begin(), wanted.end(), cells[c]);
        char* end = nullptr;
        if (it == wanted.end() && !cells[c].empty() && (std::strtod(cells[c].c_str(), &end), *end == '\0'))
          fail(source, where, "the first line must be a header naming the columns (" + allowed +
                                  "); this one holds numbers");
        if (it == wanted.end())
          fail(source, where, "unknown column \"" + cells[c] + "\" in the header; allowed: " + allowed);
        if (column_of[it - wanted.begin()] >= 0)
          fail(source, where, "column \"" + cells[c] + "\" appears twice in the header");
        column_of[it - wanted.begin()] = static_cast<int>(c);
      }
      for (size_t w = 0; w < required.size(); ++w)
        if (column_of[w] < 0)
          fail(source, where, "the header has no column \"" + required[w] +
                                  "\"; the first line must name the columns (" + allowed + ")");
      columns = cells.size();
      continue;
    }
    if (cells.size() != columns)
      fail(source, where, std::to_string(cells.size()) + " values; the header names " +
                              std::to_string(columns) + " columns");
    CsvRow r{n, std::vector<double>(wanted.size(), std::nan(""))};
    for (size_t w = 0; w < wanted.size(); ++w) {
      if (column_of[w] < 0) continue;
      const auto& cell = cells[column_of[w]];
      if (w >= required.size() && cell.empty()) continue;  // an optional value left out
      r.values[w] = number(cell, source, where, wanted[w]);
    }
    rows.push_back(std::move(r));
  }
  if (column_of.empty()) fail(source, "", "empty; the first line must name the columns (" + allowed + ")");
  return rows;
}

json parse_json(const std::string& text, const std::string& source) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    fail(source, "", std::string("not valid JSON: ") + e.what());
  }
}

double json_number(const json& v, const std::string& source, const std::string& where) {
  if (!v.is_number()) fail(source, where, v.dump() + " is not a number");
  const double x = v.get<double>();
  if (!std::isfinite(x)) fail(source, where, "NaN and infinity are not allowed");
  return x;
}

std::vector<double> json_numbers(const json& v, size_t n, const std::string& source,
                                 const std::string& where, const char* shape) {
  if (!v.is_array() || v.size() != n)
    fail(source, where, "must be an array " + std::string(shape) + ", not " + v.dump());
  std::vector<double> out;
  for (size_t i = 0; i < n; ++i) out.push_back(json_number(v[i], source, where));
  return out;
}

void check_gt_size(const GtSpec& g, const std::string& source) {
  if (!(g.file_size_bits > 0))
    fail(source, g.where, "file_size_bits = " + num(g.file_size_bits) + ": allowed: > 0 (bits)");
}

void check_building(const BuildingSpec& b, const std::string& source) {
  if (!(b.x0 < b.x1) || !(b.y0 < b.y1))
    fail(source, b.where, "a building needs x0 < x1 and y0 < y1 (a footprint of positive area)");
  if (!(b.h > 0)) fail(source, b.where, "height = " + num(b.h) + ": allowed: > 0 (m)");
}

// One GeoJSON feature: an axis-aligned rectangle with a height.
BuildingSpec geojson_building(const json& f, const std::string& source, const std::string& where) {
  if (!f.is_object() || f.value("type", "") != "Feature")
    fail(source, where, "not a GeoJSON Feature object");
  const auto g = f.find("geometry");
  if (g == f.end() || !g->is_object())
    fail(source, where, "no geometry");
  const std::string type = g->value("type", "");
  if (type != "Polygon")
    fail(source, where, "geometry type \"" + type + "\"; allowed: \"Polygon\" (an axis-aligned rectangle)");
  const auto c = g->find("coordinates");
  if (c == g->end() || !c->is_array() || c->empty())
    fail(source, where, "a Polygon needs coordinates");
  if (c->size() != 1)
    fail(source, where, "a polygon with holes (" + std::to_string(c->size()) +
                            " rings); allowed: one ring, an axis-aligned rectangle");
  const json& ring = (*c)[0];
  if (!ring.is_array() || ring.size() != 5)
    fail(source, where, "the ring has " + std::to_string(ring.is_array() ? ring.size() : 0) +
                            " positions; an axis-aligned rectangle has 5 (4 corners and the first again)");
  std::vector<std::vector<double>> pts;
  for (const auto& q : ring) pts.push_back(json_numbers(q, 2, source, where, "[x, y]"));
  if (pts[0] != pts[4]) fail(source, where, "the ring is not closed (the last position must equal the first)");
  for (int i = 0; i < 4; ++i) {
    const auto &a = pts[i], &b = pts[i + 1];
    const bool dx = a[0] != b[0], dy = a[1] != b[1];
    if (dx == dy)
      fail(source, where, "not an axis-aligned rectangle (edge " + std::to_string(i + 1) +
                              " is not parallel to an axis, or has zero length)");
  }
  BuildingSpec b;
  b.where = where;
  b.x0 = std::min({pts[0][0], pts[1][0], pts[2][0], pts[3][0]});
  b.x1 = std::max({pts[0][0], pts[1][0], pts[2][0], pts[3][0]});
  b.y0 = std::min({pts[0][1], pts[1][1], pts[2][1], pts[3][1]});
  b.y1 = std::max({pts[0][1], pts[1][1], pts[2][1], pts[3][1]});
  // Four axis-parallel edges of non-zero length alternate x and y moves only on a rectangle
  // (an edge pair in the same direction would leave the ring open or fold it back).
  for (const auto& q : pts)
    if ((q[0] != b.x0 && q[0] != b.x1) || (q[1] != b.y0 && q[1] != b.y1))
      fail(source, where, "not an axis-aligned rectangle (a corner off its bounding box)");
  for (int i = 0; i < 3; ++i)
    if ((pts[i][0] != pts[i + 1][0]) == (pts[i + 1][0] != pts[i + 2][0]))
      fail(source, where, "not an axis-aligned rectangle (two consecutive edges in one direction)");
  const auto props = f.find("properties");
  if (props == f.end() || !props->is_object() || !props->contains("height"))
    fail(source, where, "no \"height\" property (metres); every footprint needs one");
  b.h = json_number((*props)["height"], source, where + ": height");
  return b;
}

std::string resolve(const std::string& path, const std::string& base_dir) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  if (p.is_absolute() || base_dir.empty()) return path;
  return (fs::path(base_dir) / p).string();
}

std::string slurp(const std::string& key, const std::string& path, const std::string& shown) {
  // A regular file of sane size only: not a device (/dev/zero never ends) or a folder.
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw ScenarioError(key + " = \"" + shown + "\": " +
                        (std::filesystem::exists(path, ec) ? "not a regular file"
                                                           : "cannot open the file for reading (no such file)"));
  constexpr std::uintmax_t kMaxBytes = std::uintmax_t{1} << 30;
  if (std::filesystem::file_size(path, ec) > kMaxBytes)
    throw ScenarioError(key + " = \"" + shown + "\": larger than 1 GiB");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(key + " = \"" + shown + "\": cannot open the file for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ScenarioError(key + " = \"" + shown + "\": cannot read the file");
  return ss.str();
}

// A UTF-8 byte-order mark (spreadsheets write one) is not part of the first column's name.
std::string without_bom(const std::string& text) {
  return text.rfind("\xEF\xBB\xBF", 0) == 0 ? text.substr(3) : text;
}

// JSON of the wrong shape (a "type" that is a number, ...) is a bad file, not an internal error.
template <class F>
auto json_guard(const std::string& source, F&& f) {
  try {
    return f();
  } catch (const json::exception& e) {
    fail(source, "", std::string("unexpected JSON content: ") + e.what());
  }
}

}  // namespace

std::vector<GtSpec> parse_gts_file(const std::string& text_in, const std::string& source) {
  std::vector<GtSpec> out;
  const std::string text = without_bom(text_in);
  if (is_json(text)) json_guard(source, [&] {
    const json j = parse_json(text, source);
    const auto g = j.find("gts");
    if (g == j.end() || !g->is_array())
      fail(source, "", "a JSON GT file needs \"gts\": [[x, y], ...] (the shape of `tdctm city --json`)");
    const json* bits = nullptr;
    if (const auto b = j.find("gt_file_size_bits"); b != j.end()) {
      if (!b->is_array() || b->size() != g->size())
        fail(source, "gt_file_size_bits", "must be an array with one number per GT (" +
                                              std::to_string(g->size()) + ")");
      bits = &*b;
    }
    for (size_t i = 0; i < g->size(); ++i) {
      GtSpec s;
      s.where = "gts[" + std::to_string(i) + "]";
      const auto v = json_numbers((*g)[i], 2, source, s.where, "[x, y]");
      s.x = v[0], s.y = v[1];
      if (bits) {
        s.file_size_bits = json_number((*bits)[i], source, "gt_file_size_bits[" + std::to_string(i) + "]");
        check_gt_size(s, source);
      }
      out.push_back(s);
    }
    return 0;
  });
  else {
    for (const auto& r : read_csv(text, source, {"x", "y"}, {"file_size_bits"})) {
      GtSpec s;
      s.where = "line " + std::to_string(r.line);
      s.x = r.values[0], s.y = r.values[1];
      if (!std::isnan(r.values[2])) {
        s.file_size_bits = r.values[2];
        check_gt_size(s, source);
      }
      out.push_back(s);
    }
  }
  if (out.empty()) fail(source, "", "lists no GT; at least one is needed");
  return out;
}

std::vector<BuildingSpec> parse_buildings_file(const std::string& text_in, const std::string& source) {
  std::vector<BuildingSpec> out;
  const std::string text = without_bom(text_in);
  if (is_json(text)) json_guard(source, [&] {
    const json j = parse_json(text, source);
    if (j.value("type", "") == "FeatureCollection") {
      const auto f = j.find("features");
      if (f == j.end() || !f->is_array()) fail(source, "", "a FeatureCollection needs \"features\": [...]");
      for (size_t i = 0; i < f->size(); ++i)
        out.push_back(geojson_building((*f)[i], source, "features[" + std::to_string(i) + "]"));
    } else {
      const auto b = j.find("buildings");
      if (b == j.end() || !b->is_array())
        fail(source, "", "a JSON city file is a GeoJSON FeatureCollection or has \"buildings\": "
                         "[[x0, y0, x1, y1, height], ...] (the shape of `tdctm city --json`)");
      for (size_t i = 0; i < b->size(); ++i) {
        BuildingSpec s;
        s.where = "buildings[" + std::to_string(i) + "]";
        const auto v = json_numbers((*b)[i], 5, source, s.where, "[x0, y0, x1, y1, height]");
        s.x0 = v[0], s.y0 = v[1], s.x1 = v[2], s.y1 = v[3], s.h = v[4];
        out.push_back(s);
      }
    }
    return 0;
  });
  else {
    for (const auto& r : read_csv(text, source, {"x0", "y0", "x1", "y1", "height"}, {})) {
      BuildingSpec s;
      s.where = "line " + std::to_string(r.line);
      s.x0 = r.values[0], s.y0 = r.values[1], s.x1 = r.values[2], s.y1 = r.values[3], s.h = r.values[4];
      out.push_back(s);
    }
  }
  for (const auto& b : out) check_building(b, source);
  return out;
}

void load_gts_file(Params& p, const std::string& path, const std::string& base_dir) {
  const std::string shown = "gts.file = \"" + path + "\"";
  p.gts.given = parse_gts_file(slurp("gts.file", resolve(path, base_dir), path), shown);
  p.gts.file = path;
  p.gts.count = static_cast<int>(p.gts.given.size());
}

void load_city_file(Params& p, const std::string& path, const std::string& base_dir) {
  const std::string shown = "city.file = \"" + path + "\"";
  p.city.buildings = parse_buildings_file(slurp("city.file", resolve(path, base_dir), path), shown);
  p.city.file = path;
}

std::vector<double> gt_file_bits(const Params& p, int count) {
  std::vector<double> bits(static_cast<size_t>(std::max(0, count)), p.gts.file_size_bits);
  for (size_t k = 0; k < p.gts.given.size() && k < bits.size(); ++k)
    if (p.gts.given[k].file_size_bits > 0) bits[k] = p.gts.given[k].file_size_bits;
  return bits;
}

}  // namespace tdctm::scenario
