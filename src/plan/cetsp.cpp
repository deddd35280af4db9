#include "tdctm/plan/cetsp.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>

#include "tdctm/plan/tour.hpp"

namespace tdctm::plan {

using scenario::CetspDisk;
using scenario::CetspInstance;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// A kicked tour within this share of the best after its window's descent is descended whole.
constexpr double kPolish = 1e-3;
// The kicks: a double bridge inside a window of this many visits, or (this share of the
// rounds, in %) anywhere in the tour. Measured on the benchmark's 20 instances, seed 1: window
// 15 / 30 / 60 with no global kicks, and 30 with 20 % or 50 % global (docs/cetsp.md).
constexpr int kKickWindow = 30;
constexpr int kGlobalKickPercent = 20;
// The visits on either side of a changed window whose points are solved again with it.
constexpr int kPad = 10;

// (std::hypot guards against overflow at about 4 times the cost; these are metres.)
double dist(const Pt2& a, const Pt2& b) {
  return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y));
}

// The point of segment ab nearest to c.
Pt2 nearest_on_segment(const Pt2& c, const Pt2& a, const Pt2& b) {
  const double dx = b.x - a.x, dy = b.y - a.y, l2 = dx * dx + dy * dy;
  double s = l2 > 0 ? ((c.x - a.x) * dx + (c.y - a.y) * dy) / l2 : 0;
  s = std::clamp(s, 0.0, 1.0);
  return {a.x + s * dx, a.y + s * dy};
}

// The extent of the instance: the diagonal of the box holding the depot and every centre.
double extent(const CetspInstance& in) {
  double x0 = in.depot_x, x1 = in.depot_x, y0 = in.depot_y, y1 = in.depot_y;
  for (const auto& d : in.disks)
    x0 = std::min(x0, d.x), x1 = std::max(x1, d.x), y0 = std::min(y0, d.y), y1 = std::max(y1, d.y);
  return std::max(1.0, std::hypot(x1 - x0, y1 - y0));
}

// 2 x 2 symmetric blocks of the Newton system (a b; b c) and 2-vectors.
struct Sym2 {
  double a = 0, b = 0, c = 0;
};
struct V2 {
  double x = 0, y = 0;
};
V2 solve(const Sym2& m, const V2& v) {
  const double det = m.a * m.c - m.b * m.b;
  return {(m.c * v.x - m.b * v.y) / det, (m.a * v.y - m.b * v.x) / det};
}
// m^-1 e for symmetric e (the result is not symmetric in general: kept as a full 2 x 2).
struct M2 {
  double a, b, c, d;  // (a b; c d)
};
M2 solve(const Sym2& m, const Sym2& e) {
  const double det = m.a * m.c - m.b * m.b;
  return {(m.c * e.a - m.b * e.b) / det, (m.c * e.b - m.b * e.c) / det,
          (m.a * e.b - m.b * e.a) / det, (m.a * e.c - m.b * e.b) / det};
}

}  // namespace

double best_touch(const Pt2& a, const Pt2& b, const CetspDisk& d, Pt2* q) {
  const Pt2 c{d.x, d.y};
  const Pt2 f = nearest_on_segment(c, a, b);
  const double h = dist(f, c);
  if (h <= d.r) {
    if (q) *q = f;
    return dist(a, b);
  }
  // The segment misses the disk: the least |a q| + |q b| lies on the circle, on the half that
  // faces the segment, where it is unimodal (its sublevel sets are ellipses, convex), at the
  // angle where the derivative f' changes sign. Newton steps on f', kept inside a bracket
  // that bisection shrinks whenever a step would leave it.
  const double t0 = std::atan2(f.y - c.y, f.x - c.x);
  double lo = t0 - std::numbers::pi / 2, hi = t0 + std::numbers::pi / 2, t = t0;
  Pt2 p{};
  for (int it = 0; it < 60; ++it) {
    const double cs = std::cos(t), sn = std::sin(t);
    p = {c.x + d.r * cs, c.y + d.r * sn};
    const double ax = p.x - a.x, ay = p.y - a.y, bx = p.x - b.x, by = p.y - b.y;
    const double la = std::sqrt(ax * ax + ay * ay), lb = std::sqrt(bx * bx + by * by);
    if (la == 0 || lb == 0) break;  // q at a or b: the least detour
    const double ua = (-sn * ax + cs * ay) / la, ub = (-sn * bx + cs * by) / lb;  // u' . e
    const double g = d.r * (ua + ub);
    const double h = d.r * (-(cs * ax + sn * ay) / la - (cs * bx + sn * by) / lb +
                            d.r * (1 - ua * ua) / la + d.r * (1 - ub * ub) / lb);
    if (g > 0) hi = t; else lo = t;
    double next = h > 0 ? t - g / h : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - t) < 1e-13 || hi - lo < 1e-13) break;
    t = next;
  }
  if (q) *q = p;
  return dist(a, p) + dist(p, b);
}

namespace {

// touch_points for the chain first -> disks seq[0..m) -> last: the points written to out,
// the chain's length returned. scale: the instance's extent.
double touch_chain(const CetspInstance& in, const int* seq, int m, const Pt2& first,
                   const Pt2& last, Pt2* out, double rel_gap, double scale) {
  constexpr double kGrowth = 20;  // measured: 5, 10, 20, 50 take 64, 56, 43, 69 Newton steps at 184 disks
  if (m == 0) return dist(first, last);
  std::vector<Pt2> pts(m);
  const double eps_min = 1e-7 * scale;
  double eps2 = 0;  // the smoothing, squared: 1 / t (the gap per edge), at least eps_min
  std::vector<Pt2> c(m);
  std::vector<double> r2(m);
  for (int i = 0; i < m; ++i) {
    const CetspDisk& d = in.disks[seq[i]];
    c[i] = {d.x, d.y};
    r2[i] = d.r * d.r;  // d.r > 1e-9 * scale (touch_split fixes the smaller ones)
    pts[i] = c[i];  // strictly inside
  }
  auto P = [&](const std::vector<Pt2>& p, int i) { return i < 0 ? first : i >= m ? last : p[i]; };
  // F_t = t * sum over edges of sqrt(|d|^2 + eps^2) - sum over points of log(r^2 - |p - c|^2).
  auto F = [&](const std::vector<Pt2>& p, double t) {
    double len = 0, bar = 0;
    for (int e = 0; e <= m; ++e) {
      const Pt2 u = P(p, e - 1), v = P(p, e);
      len += std::sqrt((v.x - u.x) * (v.x - u.x) + (v.y - u.y) * (v.y - u.y) + eps2);
    }
    for (int i = 0; i < m; ++i) {
      const double w = r2[i] - (p[i].x - c[i].x) * (p[i].x - c[i].x) -
                       (p[i].y - c[i].y) * (p[i].y - c[i].y);
      if (!(w > 0)) return kInf;
      bar -= std::log(w);
    }
    return t * len + bar;
  };
  auto length = [&](const std::vector<Pt2>& p) {
    double len = 0;
    for (int e = 0; e <= m; ++e) len += dist(P(p, e - 1), P(p, e));
    return len;
  };
  std::vector<Sym2> D(m), E(m);  // E[i] couples points i and i + 1
  std::vector<V2> g(m), dx(m);
  std::vector<Pt2> trial(m);
  double t = m / (0.1 * std::max(length(pts), 1e-9 * scale));
  for (int outer = 0; outer < 60; ++outer) {
    eps2 = std::pow(std::max(eps_min, 1 / t), 2);
    for (int it = 0; it < 80; ++it) {
      std::fill(D.begin(), D.end(), Sym2{});
      std::fill(E.begin(), E.end(), Sym2{});
      std::fill(g.begin(), g.end(), V2{});
      for (int e = 0; e <= m; ++e) {
        const int u = e - 1, v = e;  // point indices (-1 and m: the depot)
        const Pt2 pu = P(pts, u), pv = P(pts, v);
        const double ddx = pv.x - pu.x, ddy = pv.y - pu.y;
        const double s = std::sqrt(ddx * ddx + ddy * ddy + eps2);
        const V2 gv{t * ddx / s, t * ddy / s};
        const Sym2 A{t * (1 - ddx * ddx / (s * s)) / s, -t * ddx * ddy / (s * s * s),
                     t * (1 - ddy * ddy / (s * s)) / s};
        if (v < m) g[v].x += gv.x, g[v].y += gv.y, D[v].a += A.a, D[v].b += A.b, D[v].c += A.c;
        if (u >= 0) g[u].x -= gv.x, g[u].y -= gv.y, D[u].a += A.a, D[u].b += A.b, D[u].c += A.c;
        if (u >= 0 && v < m) E[u] = {-A.a, -A.b, -A.c};
      }
      for (int i = 0; i < m; ++i) {
        const double ux = pts[i].x - c[i].x, uy = pts[i].y - c[i].y;
        const double w = r2[i] - ux * ux - uy * uy;
        g[i].x += 2 * ux / w, g[i].y += 2 * uy / w;
        D[i].a += 2 / w + 4 * ux * ux / (w * w);
        D[i].b += 4 * ux * uy / (w * w);
        D[i].c += 2 / w + 4 * uy * uy / (w * w);
      }
      // Block Thomas: H dx = -g.
      std::vector<Sym2>& Dp = D;  // overwritten by the Schur complements
      std::vector<V2>& rhs = dx;
      for (int i = 0; i < m; ++i) rhs[i] = {-g[i].x, -g[i].y};
      for (int i = 1; i < m; ++i) {
        // L = E[i-1] Dp[i-1]^-1; Dp[i] -= L E[i-1]; rhs[i] -= L rhs[i-1].
        const M2 X = solve(Dp[i - 1], E[i - 1]);  // Dp^-1 E (E symmetric)
        const Sym2& Ei = E[i - 1];
        // E Dp^-1 E = E X
        Dp[i].a -= Ei.a * X.a + Ei.b * X.c;
        Dp[i].b -= Ei.a * X.b + Ei.b * X.d;
        Dp[i].c -= Ei.b * X.b + Ei.c * X.d;
        const V2 y = solve(Dp[i - 1], rhs[i - 1]);
        rhs[i].x -= Ei.a * y.x + Ei.b * y.y;
        rhs[i].y -= Ei.b * y.x + Ei.c * y.y;
      }
      dx[m - 1] = solve(Dp[m - 1], rhs[m - 1]);
      for (int i = m - 2; i >= 0; --i) {
        const Sym2& Ei = E[i];
        const V2 z{rhs[i].x - (Ei.a * dx[i + 1].x + Ei.b * dx[i + 1].y),
                   rhs[i].y - (Ei.b * dx[i + 1].x + Ei.c * dx[i + 1].y)};
        dx[i] = solve(Dp[i], z);
      }
      double slope = 0;  // g . dx = -lambda^2
      for (int i = 0; i < m; ++i) slope += g[i].x * dx[i].x + g[i].y * dx[i].y;
      if (!(slope < 0) || -slope / 2 < 1e-6 * m) break;
      // The largest step that keeps every point inside its disk, then backtracking.
      double amax = 1;
      for (int i = 0; i < m; ++i) {
        const double ux = pts[i].x - c[i].x, uy = pts[i].y - c[i].y;
        const double A = dx[i].x * dx[i].x + dx[i].y * dx[i].y;
        if (A <= 0) continue;
        const double B = ux * dx[i].x + uy * dx[i].y, C = ux * ux + uy * uy - r2[i];
        const double root = (-B + std::sqrt(std::max(0.0, B * B - A * C))) / A;
        amax = std::min(amax, 0.99 * root);
      }
      const double f0 = F(pts, t);
      double a = amax;
      bool moved = false;
      for (int ls = 0; ls < 60; ++ls, a *= 0.5) {
        for (int i = 0; i < m; ++i) trial[i] = {pts[i].x + a * dx[i].x, pts[i].y + a * dx[i].y};
        if (F(trial, t) <= f0 + 0.25 * a * slope) {
          pts.swap(trial);
          moved = true;
          break;
        }
      }
      if (!moved) break;
    }
    if (m / t < rel_gap * length(pts)) break;
    t *= kGrowth;
  }
  std::copy(pts.begin(), pts.end(), out);
  return length(pts);
}

// touch_chain with the points of disks of radius at most 1e-9 of the extent (a target to
// pass through) fixed at their centres: they split the chain into chains solved apart (a
// barrier on a disk that small would be ill-conditioned, and the check would miss its point).
double touch_split(const CetspInstance& in, const int* seq, int m, const Pt2& first,
                   const Pt2& last, Pt2* out, double rel_gap, double scale) {
  double len = 0;
  Pt2 from = first;
  int start = 0;
  for (int i = 0; i < m; ++i) {
    const CetspDisk& d = in.disks[seq[i]];
    if (d.r > 1e-9 * scale) continue;
    out[i] = {d.x, d.y};
    len += touch_chain(in, seq + start, i - start, from, out[i], out + start, rel_gap, scale);
    from = out[i];
    start = i + 1;
  }
  return len + touch_chain(in, seq + start, m - start, from, last, out + start, rel_gap, scale);
}

}  // namespace

double touch_points(const CetspInstance& in, const std::vector<int>& seq, std::vector<Pt2>& pts,
                    double rel_gap) {
  const Pt2 depot{in.depot_x, in.depot_y};
  pts.assign(seq.size(), Pt2{});
  if (seq.empty()) return 0;
  return touch_split(in, seq.data(), static_cast<int>(seq.size()), depot, depot, pts.data(),
                     rel_gap, extent(in));
}

double worst_miss(const CetspInstance& in, const std::vector<Pt2>& pts) {
  const Pt2 depot{in.depot_x, in.depot_y};
  const int m = static_cast<int>(pts.size());
  double worst = -kInf;
  for (const auto& d : in.disks) {
    const Pt2 c{d.x, d.y};
    double best = kInf;
    for (int e = 0; e <= m && best > d.r; ++e) {
      const Pt2 a = e == 0 ? depot : pts[e - 1], b = e == m ? depot : pts[e];
      best = std::min(best, dist(c, nearest_on_segment(c, a, b)));
    }
    worst = std::max(worst, (best - d.r) / std::max(d.r, 1.0));
  }
  return worst;
}

namespace {

// The search's state: the visiting order (disk indices) and the touching points.
struct Tour {
  std::vector<int> seq;
  std::vector<Pt2> pts;
  double length = kInf;
};

class Search {
 public:
  Search(const CetspInstance& in, const CetspOptions& o)
      : in_(in), o_(o), n_(static_cast<int>(in.disks.size())), depot_{in.depot_x, in.depot_y},
        scale_(extent(in)), rng_(o.seed) {}

  CetspResult run(const std::function<void(int, double)>& progress);

 private:
  Pt2 at(const Tour& t, int i) const {
    return i < 0 || i >= static_cast<int>(t.pts.size()) ? depot_ : t.pts[i];
  }
  bool touched(const Tour& t, int k) const;
  // Whether the segment ab passes within disk d's radius (to a relative 1e-9).
  bool meets(const CetspDisk& d, const Pt2& a, const Pt2& b) const {
    const double r = d.r * (1 + 1e-9) + 1e-12 * scale_;
    if (std::min(a.x, b.x) > d.x + r || std::max(a.x, b.x) < d.x - r ||
        std::min(a.y, b.y) > d.y + r || std::max(a.y, b.y) < d.y - r)
      return false;
    const Pt2 c{d.x, d.y};
    return dist(c, nearest_on_segment(c, a, b)) <= r;
  }
  void settle(Tour& t, int lo = 0, int hi = -1, double rel_gap = 1e-7);
  int cheapest_edge(const Tour& t, int k, int skip, double& best, Pt2& q) const;
  void two_opt(Tour& t, int lo, int hi);
  void reinsert(Tour& t, int lo, int hi);
  void drop(Tour& t, int lo, int hi);
  void descend(Tour& t, int lo, int hi);
  void descend(Tour& t) { descend(t, 0, static_cast<int>(t.seq.size())); }
  std::vector<std::pair<int, int>> kick(Tour& t);
  // cost_ for an open path from pt(0) over pt(1..w) to pt(w + 1), a fixed end: the end's costs
  // carry a penalty larger than any edge, so plan/tour.hpp's searches keep it last.
  template <class Point>
  void path_costs(int w, const Point& pt) {
    const double big = 2 * scale_ + 1;
    cost_.reset(w + 1);
    for (int i = 0; i <= w + 1; ++i)
      for (int j = i + 1; j <= w + 1; ++j)
        cost_.set(i, j, dist(pt(i), pt(j)) + (j == w + 1 ? big : 0));
  }
  Tour initial();
  bool out_of_time() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count() >
           o_.time_limit_s;
  }

  const CetspInstance& in_;
  const CetspOptions& o_;
  int n_;
  Pt2 depot_;
  double scale_;
  std::mt19937_64 rng_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  CostMatrix cost_;
  LocalSearchWorkspace ls_;
  mutable std::vector<int> witness_ = std::vector<int>(static_cast<size_t>(n_), 0);
};

// Whether some edge of the tour passes within disk k's radius. The edge that did last time
// (witness_[k]) and its neighbours are tried first: a change of the tour moves few edges.
bool Search::touched(const Tour& t, int k) const {
  const CetspDisk& d = in_.disks[k];
  const int m = static_cast<int>(t.pts.size());
  auto hits = [&](int e) { return meets(d, at(t, e - 1), at(t, e)); };
  const int w = std::min(witness_[k], m);
  for (int e = std::max(0, w - 2); e <= std::min(m, w + 2); ++e)
    if (hits(e)) return witness_[k] = e, true;
  for (int e = 0; e <= m; ++e)
    if (hits(e)) return witness_[k] = e, true;
  return false;
}

// The edge of t where disk k's best touching point costs least, if less than best (then
// lowered to that cost, with q the point); -1 when none does. skip >= 0: the visit at skip,
// whose two edges are left out.
int Search::cheapest_edge(const Tour& t, int k, int skip, double& best, Pt2& q) const {
  const CetspDisk& d = in_.disks[k];
  const Pt2 c{d.x, d.y};
  const int m = static_cast<int>(t.seq.size());
  int slot = -1;
  Pt2 p;
  for (int e = 0; e <= m; ++e) {
    if (skip >= 0 && (e == skip || e == skip + 1)) continue;
    const Pt2 x = at(t, e - 1), y = at(t, e);
    // A bound first: a point h from an edge of length l lengthens it by at least
    // 2 h^2 / (l + h) (the ellipse of that detour reaches no farther from the edge).
    const double h = dist(c, nearest_on_segment(c, x, y)) - d.r;
    if (h > 0 && 2 * h * h / (dist(x, y) + h) > best) continue;
    const double cst = best_touch(x, y, d, &p) - dist(x, y);
    if (cst < best) best = cst, slot = e, q = p;
  }
  return slot;
}

// The touching points of the order, then every disk the tour misses inserted where it costs
// least (with its best point, the others fixed), until the tour touches every disk. With a
// window [lo, hi), only the points of the window and kPad visits on either side are solved
// again, the rest fixed (t.pts must then hold the tour's points outside the window): the
// chain's optimum moves little beyond a change.
void Search::settle(Tour& t, int lo, int hi, double rel_gap) {
  for (int pass = 0;; ++pass) {
    const int m = static_cast<int>(t.seq.size());
    if (hi < 0 || hi - lo >= m || static_cast<int>(t.pts.size()) != m) {
      t.length = touch_points(in_, t.seq, t.pts, rel_gap);
    } else {
      const int a = std::max(0, lo - kPad), b = std::min(m, hi + kPad);
      touch_split(in_, t.seq.data() + a, b - a, at(t, a - 1), at(t, b), t.pts.data() + a,
                  rel_gap, scale_);
      t.length = 0;
      for (int e = 0; e <= m; ++e) t.length += dist(at(t, e - 1), at(t, e));
    }
    std::vector<int> missed;
    for (int k = 0; k < n_; ++k)
      if (!touched(t, k)) missed.push_back(k);
    if (missed.empty()) return;
    if (pass > n_) throw std::logic_error("cetsp: the tour does not settle");
    for (int k : missed) {
      if (touched(t, k)) continue;  // an earlier insertion reached it
      double best = kInf;
      Pt2 qb;
      const int slot = cheapest_edge(t, k, -1, best, qb);
      t.seq.insert(t.seq.begin() + slot, k);
      t.pts.insert(t.pts.begin() + slot, qb);
      if (hi >= 0) {
        if (slot < lo) ++lo;
        if (slot <= hi) ++hi;
      }
    }
  }
}

// 2-opt and Or-opt over the touching points of positions [lo, hi) as they stand, the points
// before and after fixed (plan/tour.hpp's local search on an open path from the point before
// to a copy of the point after: the copy's costs carry a penalty larger than any edge, so it
// stays last), then settle.
void Search::two_opt(Tour& t, int lo, int hi) {
  const int w = hi - lo;
  if (w < 3) return;
  path_costs(w, [&](int i) { return i == 0 ? at(t, lo - 1) : i <= w ? t.pts[lo + i - 1] : at(t, hi); });
  std::vector<int> order(w + 1);
  for (int i = 0; i <= w; ++i) order[i] = i;
  LocalSearchOptions o;
  o.or_opt = true;
  if (local_search(cost_, order, o, ls_).moves == 0) return;
  if (order.back() != w) return;  // not reached: the copy's penalty keeps it last
  Tour u = t;
  for (int i = 0; i < w; ++i) u.seq[lo + i] = t.seq[lo + order[i]], u.pts[lo + i] = t.pts[lo + order[i]];
  settle(u, lo, hi);
  if (u.length < t.length) t = std::move(u);
}

// Each visit of positions [lo, hi) in turn taken out and put back where it costs least (its
// best point between the two points of an edge, the others fixed), then settle; kept when
// shorter.
void Search::reinsert(Tour& t, int lo, int hi) {
  Tour u = t;
  bool any = false;
  const std::vector<int> disks(t.seq.begin() + lo, t.seq.begin() + hi);
  for (int k : disks) {
    const int i = static_cast<int>(std::find(u.seq.begin(), u.seq.end(), k) - u.seq.begin());
    const Pt2 a = at(u, i - 1), p = u.pts[i], b = at(u, i + 1);
    double best = dist(a, p) + dist(p, b) - dist(a, b) - 1e-9 * scale_;  // the visit's own cost
    Pt2 qb;
    int slot = cheapest_edge(u, k, i, best, qb);
    if (slot < 0) continue;
    u.seq.erase(u.seq.begin() + i);
    u.pts.erase(u.pts.begin() + i);
    if (slot > i) --slot;
    u.seq.insert(u.seq.begin() + slot, k);
    u.pts.insert(u.pts.begin() + slot, qb);
    any = true;
  }
  if (!any) return;
  settle(u, lo, std::min(hi, static_cast<int>(u.seq.size())));
  if (u.length < t.length) t = std::move(u);
}

// The visits of positions [lo, hi) whose disk the rest of the tour touches anyway (the
// shortcut past the visit or another edge): left out, then settle; kept when shorter.
void Search::drop(Tour& t, int lo, int hi) {
  Tour u = t;
  bool any = false;
  const std::vector<int> disks(t.seq.begin() + lo, t.seq.begin() + hi);
  for (int k : disks) {
    const int i = static_cast<int>(std::find(u.seq.begin(), u.seq.end(), k) - u.seq.begin());
    const CetspDisk& d = in_.disks[k];
    const int m = static_cast<int>(u.seq.size());
    bool hit = meets(d, at(u, i - 1), at(u, i + 1));
    for (int e = 0; e <= m && !hit; ++e)
      if (e != i && e != i + 1) hit = meets(d, at(u, e - 1), at(u, e));
    if (!hit) continue;
    u.seq.erase(u.seq.begin() + i);
    u.pts.erase(u.pts.begin() + i);
    any = true;
  }
  if (!any) return;
  settle(u, lo, std::max(lo, hi - static_cast<int>(t.seq.size() - u.seq.size())));
  if (u.length < t.length) t = std::move(u);
}

// drop, two_opt and reinsert over positions [lo, hi) (the window follows the changes in the
// number of visits) until a sweep gains nothing.
void Search::descend(Tour& t, int lo, int hi) {
  for (int sweep = 0; sweep < 50; ++sweep) {
    const double before = t.length;
    int m0 = static_cast<int>(t.seq.size());
    auto clip = [&] {
      const int m = static_cast<int>(t.seq.size());
      hi = std::clamp(hi + m - m0, std::min(lo, m), m);
      lo = std::min(lo, hi);
      m0 = m;
    };
    drop(t, lo, hi);
    clip();
    two_opt(t, lo, hi);
    reinsert(t, lo, std::min(hi, static_cast<int>(t.seq.size())));
    clip();
    if (!(t.length < before * (1 - 1e-9))) break;
  }
}

// A double bridge inside a window of the order, or anywhere in it: segments B and C of
// A B C D swapped. Returns the windows to descend.
std::vector<std::pair<int, int>> Search::kick(Tour& t) {
  const int m = static_cast<int>(t.seq.size());
  if (m < 8) {
    std::shuffle(t.seq.begin(), t.seq.end(), rng_);
    settle(t);
    return {{0, static_cast<int>(t.seq.size())}};
  }
  const bool global = static_cast<int>(rng_() % 100) < kGlobalKickPercent;
  const int w = global ? m : std::min(m, kKickWindow);
  const int s = static_cast<int>(rng_() % static_cast<std::uint64_t>(m - w + 1));
  std::array<int, 3> cut{};
  for (int& c : cut) c = 1 + static_cast<int>(rng_() % static_cast<std::uint64_t>(w - 1));
  std::sort(cut.begin(), cut.end());
  if (cut[0] == cut[1] || cut[1] == cut[2]) return kick(t);
  auto bridge = [&](auto& v) {
    std::remove_reference_t<decltype(v)> out(v.begin(), v.begin() + s);
    const auto base = v.begin() + s;
    out.insert(out.end(), base, base + cut[0]);
    out.insert(out.end(), base + cut[1], base + cut[2]);
    out.insert(out.end(), base + cut[0], base + cut[1]);
    out.insert(out.end(), base + cut[2], v.end());
    v = std::move(out);
  };
  bridge(t.seq);
  bridge(t.pts);
  // Measured and not kept: descending only the three joins of a global kick (kPad visits on
  // either side of each) instead of the whole tour (docs/cetsp.md).
  if (global) {
    settle(t);
    return {{0, static_cast<int>(t.seq.size())}};
  }
  settle(t, s, s + w);
  const int m1 = static_cast<int>(t.seq.size());
  return {{std::min(m1, std::max(0, s - 10)), std::min(m1, s + w + 10)}};
}

// The TSP over the centres (nearest neighbour, 2-opt and Or-opt, as a tour from the depot to
// its copy), settled.
Tour Search::initial() {
  path_costs(n_, [&](int i) {
    return i == 0 || i == n_ + 1 ? depot_ : Pt2{in_.disks[i - 1].x, in_.disks[i - 1].y};
  });
  TourOptions to;
  to.exact_max_points = 0;
  std::vector<int> order(n_ + 1);
  for (int i = 0; i <= n_; ++i) order[i] = i;
  to.initial_order = order;  // the copy last
  to.seed = o_.seed;
  const TourResult r = solve_tour(cost_, to);
  Tour t;
  for (int i : r.order)
    if (i < n_) t.seq.push_back(i);
  settle(t);
  return t;
}

CetspResult Search::run(const std::function<void(int, double)>& progress) {
  CetspResult res;
  Tour best = initial();
  descend(best);
  int since = 0, round = 0;
  for (; round < o_.rounds && (o_.patience == 0 || since < o_.patience); ++round) {
    if (out_of_time()) {
      res.timed_out = true;
      break;
    }
    Tour t = best;
    for (const auto& [lo, hi] : kick(t))
      descend(t, std::min(lo, static_cast<int>(t.seq.size())),
              std::min(hi, static_cast<int>(t.seq.size())));
    // A candidate close to the best gets the whole tour's descent too.
    if (t.length < best.length * (1 + kPolish)) descend(t);
    if (t.length < best.length * (1 - 1e-9)) {
      // Every point solved again (the windows fixed the rest): never longer, unless a disk
      // the new points miss must be visited.
      Tour u = t;
      settle(u);
      if (u.length < t.length) t = std::move(u);
      best = std::move(t);
      ++res.improving_rounds;
      since = 0;
      if (progress) progress(round + 1, best.length);
    } else {
      ++since;
    }
  }
  res.rounds = round;
  // The final points to a tight gap; every disk checked again.
  settle(best, 0, -1, 1e-10);
  res.length = best.length;
  res.visits = best.seq;
  res.points.push_back(depot_);
  res.points.insert(res.points.end(), best.pts.begin(), best.pts.end());
  res.points.push_back(depot_);
  res.worst_miss = worst_miss(in_, best.pts);
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  return res;
}

}  // namespace

CetspResult solve_cetsp(const CetspInstance& in, const CetspOptions& options,
                        const std::function<void(int, double)>& progress) {
  if (in.disks.empty()) throw std::invalid_argument("cetsp: an instance needs at least one disk");
  Search s(in, options);
  return s.run(progress);
}

}  // namespace tdctm::plan
