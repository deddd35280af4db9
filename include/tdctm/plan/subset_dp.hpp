// The least tour over points that together serve a set of targets: dynamic programming over
// (S, p), S the set of targets already served (bit i = target i, at most 25 targets) and p
// the point the tour stands at. One table, two users: the spot tour of the path-assisted
// observation (GtOrders: spots over the unserved GTs, flight in metres) and the hover
// planner's exact search (HoverPlanner: pool candidates over a segment's GTs, flight and hover
// in seconds).
//
//   to_go(S, p) = end(p)                                                 for S = full,
//   to_go(S, p) = min over q with cover(q) not in S of
//                 step(p, q) + (visit(q, cover(q) \ S) + to_go(S | cover(q), q)),
//
// defined where cover(p) lies in S (the tour left p with its targets served). S | cover(q) is
// larger than S as a number, so the table is filled from the full set down. It does not
// depend on where the tour starts: a walk from any position reads it (next()), so one table
// serves every start until the set changes. Costs are float (the tables reach 2^25 entries).
#pragma once
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace tdctm::plan {

class SubsetTour {
 public:
  static constexpr int kMaxTargets = 25;
  static constexpr float kInf = std::numeric_limits<float>::infinity();

  // Fills the table for n targets (1 to kMaxTargets) over the points of `cover` (each one's
  // targets, a bit mask over n). step: P x P, step[p * P + q] the cost from point p to point q;
  // visit(q, fresh): the cost of serving the targets `fresh` at q; end(p): the cost of finishing
  // at p. Returns false (and leaves the table empty) when some target has no point serving it.
  template <class Visit, class End>
  bool fill(int n, const std::vector<std::uint32_t>& cover, const std::vector<float>& step,
            Visit&& visit, End&& end) {
    n_ = n;
    cover_ = cover;
    P_ = static_cast<int>(cover.size());
    h_.clear();
    std::uint32_t any = 0;
    for (std::uint32_t c : cover) any |= c;
    full_ = (1u << n) - 1;  // n <= kMaxTargets
    if (any != full_) return false;
    const size_t P = static_cast<size_t>(P_);
    h_.assign(static_cast<size_t>(full_ + 1) * P, kInf);
    for (int p = 0; p < P_; ++p) h_[static_cast<size_t>(full_) * P + p] = end(p);
    for (std::uint32_t S = full_; S-- > 0;) {
      // The points that serve a target not in S, and the rest of the tour from each.
      next_.clear();
      tail_.clear();
      for (int q = 0; q < P_; ++q)
        if (const std::uint32_t fresh = cover_[q] & ~S) {
          next_.push_back(q);
          tail_.push_back(visit(q, fresh) + h_[static_cast<size_t>(S | cover_[q]) * P + q]);
        }
      float* hs = &h_[static_cast<size_t>(S) * P];
      for (int p = 0; p < P_; ++p) {
        if (cover_[p] & ~S) continue;  // read only where S holds cover(p)
        const float* dp = &step[static_cast<size_t>(p) * P];
        float best = kInf;
        for (size_t j = 0; j < next_.size(); ++j) best = std::min(best, dp[next_[j]] + tail_[j]);
        hs[p] = best;
      }
    }
    return true;
  }

  bool empty() const { return h_.empty(); }
  int points() const { return P_; }
  std::uint32_t full() const { return full_; }
  std::uint32_t cover(int p) const { return cover_[p]; }
  float to_go(std::uint32_t S, int p) const { return h_[static_cast<size_t>(S) * P_ + p]; }

  // The tour's next point from a position whose cost to point q is from(q), the targets of S
  // served: the q with cover(q) not in S of least from(q) + (visit(q, fresh) + to_go(S |
  // cover(q), q)), the lowest q on ties; -1 when S is full or no such q has a finite cost.
  template <class From, class Visit>
  int next(std::uint32_t S, From&& from, Visit&& visit, float* cost = nullptr) const {
    int pick = -1;
    float best = kInf;
    for (int q = 0; q < P_; ++q) {
      const std::uint32_t fresh = cover_[q] & ~S;
      if (!fresh) continue;
      const float v = from(q) + (visit(q, fresh) + to_go(S | cover_[q], q));
      if (v < best) best = v, pick = q;
    }
    if (cost) *cost = best;
    return pick;
  }

 private:
  int n_ = 0, P_ = 0;
  std::uint32_t full_ = 0;
  std::vector<std::uint32_t> cover_;
  std::vector<float> h_;  // h_[S * P + p]
  std::vector<int> next_;
  std::vector<float> tail_;
};

}  // namespace tdctm::plan
