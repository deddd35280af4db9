#include "tdctm/city/city.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>
#include <string>

#include "tdctm/scenario/load.hpp"
#include "tdctm/util/rng.hpp"

namespace tdctm::city {

namespace {
// RNG streams of the generators: one per purpose, so that changing K leaves the city alone.
constexpr std::uint64_t kStreamHeights = 1;
constexpr std::uint64_t kStreamGts = 2;

// The shortest text that reads back as v ("41.6", not 41.600000000000001).
std::string shown(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}
}  // namespace

bool segment_hits_box(const Vec3& a, const Vec3& b, const Building& box) {
  // Slab test on the closed box, t in [0, 1].
  double t0 = 0.0, t1 = 1.0;
  const double p[3] = {a.x, a.y, a.z};
  const double d[3] = {b.x - a.x, b.y - a.y, b.z - a.z};
  const double lo[3] = {box.x0, box.y0, 0.0};
  const double hi[3] = {box.x1, box.y1, box.h};
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0.0) {
      if (p[i] < lo[i] || p[i] > hi[i]) return false;
      continue;
    }
    double ta = (lo[i] - p[i]) / d[i];
    double tb = (hi[i] - p[i]) / d[i];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

City::City(const scenario::Params& p) : area_m_(p.city.area_m) {
  const auto& c = p.city;
  if (!c.file.empty()) {  // the user's map (validated by scenario::validate)
    for (const auto& b : c.buildings) {
      buildings_.push_back({b.x0, b.y0, b.x1, b.y1, b.h});
      raw_heights_.push_back(b.h);
    }
  } else {
    generate(c);
  }
  build_grid();
  if (!p.gts.file.empty()) {  // the user's GTs: outside every building, or refused
    for (const auto& g : p.gts.given) {
      if (on_footprint(g.x, g.y)) {
        size_t b = 0;
        while (b + 1 < buildings_.size() &&
               !(g.x >= buildings_[b].x0 && g.x <= buildings_[b].x1 && g.y >= buildings_[b].y0 &&
                 g.y <= buildings_[b].y1))
          ++b;
        const auto& f = buildings_[b];
        throw scenario::ScenarioError(
            "gts.file = \"" + p.gts.file + "\": " + g.where + ": GT at (" + shown(g.x) + ", " +
            shown(g.y) + ") stands on the footprint of building " + std::to_string(b) + " ([" +
            shown(f.x0) + ", " + shown(f.x1) + "] x [" + shown(f.y0) + ", " + shown(f.y1) + "]" +
            (c.file.empty() ? ", drawn from city.seed = " + std::to_string(c.seed)
                            : ", in city.file = \"" + c.file + "\"") +
            ")");
      }
      gts_.push_back({g.x, g.y});
    }
    return;
  }
  util::Rng rg(p.gts.seed, kStreamGts);
  for (int k = 0; k < p.gts.count; ++k) {
    Vec2 g;
    int tries = 0;
    do {
      if (++tries > 100000)
        throw scenario::ScenarioError(
            "city.built_fraction = " + std::to_string(c.built_fraction) +
            ": no ground-terminal position outside the buildings found in 100000 draws");
      g = {rg.uniform() * c.area_m, rg.uniform() * c.area_m};
    } while (on_footprint(g.x, g.y));
    gts_.push_back(g);
  }
}

void City::generate(const scenario::CityParams& c) {
  const int n = scenario::buildings_per_side(c);
  util::Rng rh(c.seed, kStreamHeights);
  auto height = [&] {
    const double u = rh.uniform();  // [0, 1): 1 - u in (0, 1]
    const double h = c.height_scale_m * std::sqrt(-2.0 * std::log(1.0 - u));
    raw_heights_.push_back(h);
    return std::clamp(h, c.height_min_m, c.height_max_m);
  };
  if (c.layout == scenario::Layout::kGrid) {
    const double pitch = c.area_m / n;
    const double side = pitch * std::sqrt(c.built_fraction);
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const double cx = (i + 0.5) * pitch, cy = (j + 0.5) * pitch;
        buildings_.push_back({cx - side / 2, cy - side / 2, cx + side / 2, cy + side / 2, 0});
        buildings_.back().h = height();
      }
  } else {
    // 3 x 3 clusters separated by roads, m x m buildings per cluster on a regular grid; the
    // footprint keeps the built-up fraction alpha over the whole area.
    const int m = std::max(1, static_cast<int>(std::lround(n / 3.0)));
    const double road = scenario::cluster_road_width_m(c);
    const double cluster = (c.area_m - 2 * road) / 3.0;
    const double pitch = cluster / m;
    const double side = std::sqrt(c.built_fraction * c.area_m * c.area_m / (9.0 * m * m));
    for (int cj = 0; cj < 3; ++cj)
      for (int ci = 0; ci < 3; ++ci)
        for (int j = 0; j < m; ++j)
          for (int i = 0; i < m; ++i) {
            const double cx = ci * (cluster + road) + (i + 0.5) * pitch;
            const double cy = cj * (cluster + road) + (j + 0.5) * pitch;
            buildings_.push_back({cx - side / 2, cy - side / 2, cx + side / 2, cy + side / 2, 0});
            buildings_.back().h = height();
          }
  }
}

nlohmann::json City::to_json() const {
  nlohmann::json j;
  j["area_m"] = area_m_;
  auto& b = j["buildings"] = nlohmann::json::array();
  for (const auto& x : buildings_) b.push_back({x.x0, x.y0, x.x1, x.y1, x.h});
  auto& g = j["gts"] = nlohmann::json::array();
  for (const auto& x : gts_) g.push_back({x.x, x.y});
  return j;
}

City::City(double area_m, std::vector<Building> buildings, std::vector<Vec2> gts)
    : area_m_(area_m), buildings_(std::move(buildings)), gts_(std::move(gts)) {
  for (const auto& b : buildings_) raw_heights_.push_back(b.h);
  build_grid();
}

void City::build_grid() {
  max_height_ = 0;
  for (const auto& b : buildings_) max_height_ = std::max(max_height_, b.h);
  // About one building per cell: the cost of a query is then the cells it crosses.
  const double nb = std::max<double>(1.0, static_cast<double>(buildings_.size()));
  cells_ = std::clamp(static_cast<int>(std::ceil(std::sqrt(nb))), 1, 1024);
  cell_m_ = area_m_ / cells_;
  const double eps = 1e-9 * area_m_;
  auto range = [&](double lo, double hi, int& a, int& b) {
    a = std::clamp(static_cast<int>(std::floor((lo - eps) / cell_m_)), 0, cells_ - 1);
    b = std::clamp(static_cast<int>(std::floor((hi + eps) / cell_m_)), 0, cells_ - 1);
  };
  std::vector<int> count(static_cast<size_t>(cells_) * cells_ + 1, 0);
  for (int pass = 0; pass < 2; ++pass) {
    for (int bi = 0; bi < static_cast<int>(buildings_.size()); ++bi) {
      const auto& b = buildings_[bi];
      int i0, i1, j0, j1;
      range(b.x0, b.x1, i0, i1);
      range(b.y0, b.y1, j0, j1);
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          const size_t c = static_cast<size_t>(j) * cells_ + i;
          if (pass == 0)
            ++count[c + 1];
          else
            cell_items_[cell_start_[c] + count[c]++] = bi;
        }
    }
    if (pass == 0) {
      cell_start_.assign(count.size(), 0);
      for (size_t c = 1; c < count.size(); ++c) cell_start_[c] = cell_start_[c - 1] + count[c];
      cell_items_.assign(cell_start_.back(), 0);
      std::fill(count.begin(), count.end(), 0);
    }
  }
}

// Visits (until visit returns true) every grid cell that the part of segment [a, b] at or
// below the tallest roof crosses: row by row, each row's x range widened by a hair so that
// cells touched only at a boundary are visited too.
template <class F>
bool City::for_cells_along(const Vec3& a, const Vec3& b, F&& visit) const {
  double t0 = 0.0, t1 = 1.0;
  const double dz = b.z - a.z;
  if (dz == 0.0) {
    if (a.z > max_height_) return false;
  } else {
    const double th = (max_height_ - a.z) / dz;  // where z = max height
    if (dz > 0) t1 = std::min(t1, th);
    else t0 = std::max(t0, th);
    if (t0 > t1) return false;
  }
  const double ax = a.x + t0 * (b.x - a.x), ay = a.y + t0 * (b.y - a.y);
  const double bx = a.x + t1 * (b.x - a.x), by = a.y + t1 * (b.y - a.y);
  const double eps = 1e-9 * area_m_;
  const double ylo = std::min(ay, by), yhi = std::max(ay, by);
  const double inv = 1.0 / cell_m_;
  auto cell_of = [&](double v) {
    return std::clamp(static_cast<int>(std::floor(v * inv)), 0, cells_ - 1);
  };
  const int j0 = cell_of(ylo - eps), j1 = cell_of(yhi + eps);
  const double dy = by - ay, dx = bx - ax;
  for (int j = j0; j <= j1; ++j) {
    double xlo, xhi;
    if (std::abs(dy) <= eps) {
      xlo = std::min(ax, bx);
      xhi = std::max(ax, bx);
    } else {
      const double y_lo = std::max(ylo, j * cell_m_ - eps);
      const double y_hi = std::min(yhi, (j + 1) * cell_m_ + eps);
      const double xa = ax + (y_lo - ay) / dy * dx, xb = ax + (y_hi - ay) / dy * dx;
      xlo = std::min(xa, xb);
      xhi = std::max(xa, xb);
    }
    const int i0 = cell_of(xlo - eps), i1 = cell_of(xhi + eps);
    for (int i = i0; i <= i1; ++i)
      if (visit(static_cast<size_t>(j) * cells_ + i)) return true;
  }
  return false;
}

bool City::los(const Vec3& a, const Vec3& b) const {
  const bool blocked = for_cells_along(a, b, [&](size_t c) {
    for (int k = cell_start_[c]; k < cell_start_[c + 1]; ++k)
      if (segment_hits_box(a, b, buildings_[cell_items_[k]])) return true;
    return false;
  });
  return !blocked;
}

void City::blockers(const Vec3& a, const Vec3& b, std::vector<int>& out) const {
  out.clear();
  for_cells_along(a, b, [&](size_t c) {
    for (int k = cell_start_[c]; k < cell_start_[c + 1]; ++k)
      if (segment_hits_box(a, b, buildings_[cell_items_[k]])) out.push_back(cell_items_[k]);
    return false;
  });
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
}

bool City::los_brute(const Vec3& a, const Vec3& b) const {
  for (const auto& box : buildings_)
    if (segment_hits_box(a, b, box)) return false;
  return true;
}

bool City::on_footprint(double x, double y) const {
  const int i = std::clamp(static_cast<int>(std::floor(x / cell_m_)), 0, cells_ - 1);
  const int j = std::clamp(static_cast<int>(std::floor(y / cell_m_)), 0, cells_ - 1);
  const size_t c = static_cast<size_t>(j) * cells_ + i;
  for (int k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
    const auto& b = buildings_[cell_items_[k]];
    if (x >= b.x0 && x <= b.x1 && y >= b.y0 && y <= b.y1) return true;
  }
  return false;
}

bool City::inside_building(const Vec3& q) const {
  if (q.z > max_height_ || q.z < 0) return false;
  const int i = std::clamp(static_cast<int>(std::floor(q.x / cell_m_)), 0, cells_ - 1);
  const int j = std::clamp(static_cast<int>(std::floor(q.y / cell_m_)), 0, cells_ - 1);
  const size_t c = static_cast<size_t>(j) * cells_ + i;
  for (int k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
    const auto& b = buildings_[cell_items_[k]];
    if (q.x >= b.x0 && q.x <= b.x1 && q.y >= b.y0 && q.y <= b.y1 && q.z <= b.h) return true;
  }
  return false;
}

}  // namespace tdctm::city
