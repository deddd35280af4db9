// What the learner sees and how it acts (docs/model.md section 7, "profiles"): the state vector built from the
// environment, the map from the actor's output u in [-1, 1]^3 to an action (v, phi, theta), and
// the potential of the reward shaping. None of it changes the environment: the move, the
// service, the violation and the mission time are docs/model.md section 6's for every profile; only the
// learner's inputs, its action parameterisation and its training signal differ.
#pragma once
#include <string>
#include <vector>

#include "tdctm/env/env.hpp"
#include "tdctm/plan/gt_order.hpp"

namespace tdctm::ddpg {

enum class StateKind {
  kPaper,    // docs/model.md section 6: [b_1..b_K, c_1..c_K, x/D, y/D, z/z_max, zeta/(K kappa_cov)]
  kNearest,  // egocentric, fixed size: the M nearest unserved GTs and the UAV's own facts
};
enum class ActionKind {
  kPolar,      // docs/model.md section 7: v = (u0+1)/2 v_max, phi = (u1+1)/2 pi, theta = (u2+1) pi
  kCartesian,  // u read as a displacement (u0, u1, vertical_scale u2), length capped at one step
};

enum class RewardKind {
  kPaper,  // docs/model.md section 6: tanh(zeta_n / (2 K kappa_cov)), plus N_max - n when the last GT is served
  kTime,   // the mission's own cost: -delta_n / delta_ft (the step's duration in flight steps);
           // with gamma < 1 the return is a monotone function of the time left, so the optimum is
           // the fastest mission. Serving is rewarded only through the shaping (potential()).
};

enum class PotentialKind {
  kNearest,  // -(U + d_nearest / (sqrt(2) D)): GTs left, and the way to the nearest of them
  kTour,     // -(MST of the UAV and the unserved GTs, horizontally) / (v_max delta_ft): an
             // estimate of the flight steps left, which also prices GTs left behind
};

struct LearnerOptions {
  StateKind state = StateKind::kPaper;
  // kNearest: how many unserved GTs the state lists (nearest first). More sees further ahead
  // at the cost of a wider input; M does not depend on K, so one network fits any K.
  int nearest = 8;
  ActionKind action = ActionKind::kPolar;
  // kCartesian: the vertical component is u2 times this times one step (v_max delta_ft). Below
  // 1 the vertical reach per step is smaller than the horizontal, so the same noise on u moves
  // the UAV less across the thin flight band (50 m against a 1 km area).
  double vertical_scale = 0.5;
  // Weight of the potential-based shaping term w (gamma Phi(s') - Phi(s)) added to the reward
  // the learner is trained on (Ng, Harada & Russell 1999: it leaves the optimal policy of the
  // paper's reward unchanged); 0 = the paper's reward alone. See potential().
  double shaping = 0;
  RewardKind reward = RewardKind::kPaper;
  PotentialKind potential = PotentialKind::kNearest;
  // state=nearest: when > 0, one more feature, min(1, steps since the last service / stall):
  // how long the UAV has gone without waking a GT. A deterministic policy that circles near a
  // GT it cannot wake sees an almost periodic state (only n/N_max creeps); this feature lets it
  // tell a fresh approach from a stall and act differently. 0 = off (the state of the paper
  // and of the earlier profiles).
  int stall = 0;
  // state=nearest: one more feature per listed GT, 1 when the straight segment from the UAV to
  // it meets no building, else 0 (City::los on the known map; no fading, no channel). In the
  // paper's city a GT is in line of sight from few places (roofs up to 50 m, 144 per km^2), and
  // a GT out of sight does not wake however near the UAV is: without the flag the state of a
  // UAV 80 m beside a hidden GT equals that of one 80 m beside a visible GT about to wake, and
  // a policy trained over many layouts learns to stop at the usual waking distance (measured:
  // early general actors circle there for the rest of the mission). The buildings are
  // part of the world the UAV is sent into (every planner reads them), so the flag is an
  // observation of a known map, not an oracle of the realization. false = off.
  bool los = false;
  // action=cartesian: a displacement that would leave the flight box (the area, z_min..z_max)
  // is cut back to the box's face (the landing point clamped into it, plan::step_toward), so a
  // move along a face slides along it instead of being refused whole. docs/model.md section 6 refuses a move
  // that leaves the box and the UAV stays put; a deterministic actor pressed on a face then
  // sees a state that no longer changes and repeats the move to N_max (measured: early
  // general actors, up to 197 refused moves in one mission). The environment and the cost of
  // a step are unchanged; only the map from the actor's output to the action. false = off.
  bool stay_inside = false;
  // state=nearest and action=cartesian: the listed GTs' vectors and the action's horizontal
  // part are written in a frame turned so that the nearest unserved GT lies along +x (angle
  // alpha of its horizontal vector from the UAV; 0 when none is left), and the state gets
  // cos alpha and sin alpha (so it still determines the absolute vectors: no information is
  // lost). "Toward the nearest GT" is then one constant output, u = (1, 0, .), the same in every
  // layout, and what a policy learns over random layouts is how to depart from it. The
  // environment and the cost of a step are unchanged. false = off.
  bool rotate = false;
  // state=nearest: list the unserved GTs in the order of a short open path from the UAV over
  // them (horizontal distances: nearest neighbour from the UAV, then 2-opt reversals until none
  // shortens it; Learner::path_order) instead of nearest first; with rotate the frame turns
  // toward the path's first GT. The per-world actor's edge over the nearest-first frame is
  // knowing its layout's good order; this hands any layout a good order, recomputed from the
  // state at every step (so the state stays a function of the UAV's position and the GTs
  // served: nothing is remembered). The GT positions are the known world every planner reads.
  // false = off.
  bool path = false;
  // path: while at most this many GTs are unserved, the open path is the shortest one
  // (Held-Karp over the unserved GTs, exact; Learner::path_order) instead of nearest neighbour +
  // 2-opt. The shortest path's first GT stays first while the UAV flies toward it (every other
  // path from the new position is shorter by at most the step, its own by the whole step), so
  // the list no longer flips between 2-opt's local optima as the UAV moves (measured: issue
  // 17's actor at the paper's K = 10 turned back after three steps toward the optimal path's
  // first GT). The table (2^n n^2 operations) depends only on the unserved GTs, not on the
  // UAV, and holds every subset of its set, so it is built once per mission, when path_exact
  // GTs are left. 0 = off; at most kMaxPathExact.
  int path_exact = 0;
  static constexpr int kMaxPathExact = 14;
  // path: while at most this many GTs are unserved (and at least one), the path is a tour over
  // spots instead of GTs: the least 3D flight from the UAV through a sequence of spots that
  // together serve every unserved GT (each spot serves every unserved GT in whose approach
  // range, r(z) of approach_point, it lies and which it sees on the city map; the spots are
  // fixed per-world set of every unserved GT, plan::GtOrders::spots), exact by dynamic programming over
  // (GTs served, last spot). The GTs are listed in the order the tour first serves them (those
  // one spot serves together, consecutively, lower index first), and with approach each listed
  // GT's approach point is the spot that serves it (the UAV's own position when it is in the
  // GT's approach range and sees it). Where one spot covers two GTs the tour serves them in one
  // step, which an order of single GTs does not say (measured: an early general actor served
  // such pairs one by one at the paper's K = 10, and its path over GT positions ended at the
  // far pair where ompl starts). The table (2^n P^2 operations, P <= 50 n spots) depends only
  // on the unserved GTs, not on the UAV, so it is built when the set changes (from path_cover
  // GTs left: docs/general.md: 17 to 34 ms per mission at path_cover = 10, against a few
  // ms with path_exact alone). Takes precedence over path_exact. 0 = off; at
  // most kMaxPathCover.
  int path_cover = 0;
  static constexpr int kMaxPathCover = 12;
  // state=nearest: three more features per listed GT, the vector from the UAV to its approach
  // point (Learner::approach_point: the nearest of a few positions at the UAV's altitude or at
  // z_max, within the GT's line-of-sight wake range with kApproachMarginDb to spare, from which
  // the known city map gives line of sight to the GT; the UAV's own position when it is one),
  // as dx/D, dy/D (turned with rotate) and dz/(z_max - z_min); with rotate the frame turns
  // toward the first listed GT's approach point (toward the GT itself once the UAV is there).
  // In the paper's city a GT is seen from few places, and a policy trained over many layouts
  // cannot learn each GT's visible spots (the per-world actor does, by repetition): the los
  // flag says only whether the spot the UAV is at sees the GT, this says where to go. A
  // geometric query of the known map and the channel's mean path loss (no fading, no
  // realization), like the planners' service regions. false = off.
  bool approach = false;
  // approach and path: each listed GT's approach point is the candidate (of the same set, that
  // sees the GT) with the least way from the UAV through it to the next listed GT (3D to it,
  // horizontal on), not the nearest: the spot of its region on the way on, as ompl's landing
  // points are. The last listed keeps the nearest. false = off.
  bool lookahead = false;

  static constexpr int kMaxNearest = 64;
  bool is_valid(std::string* error) const;
  // Whether the observation queries the city map (line of sight, approach points, spots).
  bool reads_city_map() const { return los || approach || path_cover > 0; }
};

const char* to_string(StateKind s);
const char* to_string(ActionKind a);
const char* to_string(RewardKind r);
const char* to_string(PotentialKind p);

// Features per listed GT in the kNearest state: dx/D, dy/D, horizontal distance/D, present
// (and, with los, the line-of-sight flag; with approach, the vector to its approach point).
inline constexpr int kNearestFeatures = 4;
// Margin over rho_th (dB) of LearnerOptions::approach's positions (plan/gt_order.hpp).
using plan::kApproachMarginDb;
static_assert(LearnerOptions::kMaxPathExact == plan::GtOrderOptions::kMaxExact);
static_assert(LearnerOptions::kMaxPathCover == plan::GtOrderOptions::kMaxCover);

class Learner {
 public:
  // Throws std::invalid_argument if !o.is_valid().
  Learner(const scenario::Params& p, const LearnerOptions& o);

  // Length of the state vector for K GTs: 2K + 4 (kPaper), 4M + 5 (kNearest; one more per GT
  // with los, three more with approach), plus 1 with stall > 0, plus 2 with rotate.
  int state_dim(int k) const;
  // Floats per listed GT of the kNearest state.
  int nearest_features() const {
    return kNearestFeatures + (o_.los ? 1 : 0) + (o_.approach ? 3 : 0);
  }
  // Writes the state of e into out (state_dim(K) floats). Allocates nothing once its buffers
  // have grown. A Learner keeps workspaces (the orders' tables, Prim's buffers): one per
  // mission or training environment and thread; copy it for another thread (a copy starts
  // with empty tables, and no answer depends on them).
  //   kNearest: for i = 0..M-1 the i-th nearest unserved GT by horizontal distance (ties:
  //   lower index), as (x_k - x)/D, (y_k - y)/D, d_k/D, 1 (with los: then 1 if the UAV sees
  //   it, else 0), or zeros when fewer than i + 1 GTs are unserved; then x/D, y/D,
  //   (z - z_min)/(z_max - z_min), n/N_max and the share of GTs still unserved; with stall > 0, min(1, (n - last service step) / stall).
  //   A UAV that knows where its GTs are (the paper's UAV does: it plans for them) knows all
  //   of it; no map, planner or channel query enters.
  void observe(const env::Env& e, float* out) const;
  // The action of the actor's output u (3 floats in [-1, 1]).
  env::Action action(const float* u) const;
  // The same from the UAV's state in e: with rotate, turned from the nearest-GT frame into the
  // world's; with stay_inside, cut back into the flight box.
  env::Action action(const env::Env& e, const float* u) const;
  // With rotate: the angle alpha of the nearest unserved GT's horizontal vector from the UAV
  // (ties: lower index; with path, the path's first GT; 0 when every GT is served). 0 without
  // rotate.
  double frame_angle(const env::Env& e) const;
  // plan::approach_point (the planning piece): the approach point of GT k from the UAV's
  // position q in e: with R the line-of-sight range
  // at which GT k's broadcast SNR in the los_only mode is rho_th with kApproachMarginDb to
  // spare, and r(z) = 0.95 sqrt(R^2 - (z - z_k)^2) its horizontal radius at altitude z, q itself
  // when q is within r(q.z) of the GT and sees it; else, of the candidates at z = q.z and at
  // z = z_max (the point above the GT, 16 points at r / 2 and 32 at r around it, and the point
  // at r toward q) inside the area, the nearest to q (3D distance; ties: the order listed)
  // that sees the GT on the city map; (x_k, y_k, z_max) when none does. Deterministic, no
  // allocation; about one line-of-sight query when the nearest candidate sees the GT.
  // With next (LearnerOptions::lookahead), the candidate that sees the GT with the least
  // |q c| + horizontal |c next| instead of the nearest (q itself still when it qualifies).
  Vec3 approach_point(const env::Env& e, int k, const Vec3* next = nullptr) const;
  // The unserved GTs of e in the order of the open path of LearnerOptions::path from the UAV:
  // nearest neighbour (ties: lower index), then 2-opt (first improving reversal, scanning
  // segments in order, at most 100 passes). Writes the first min(m, unserved) GT indices to
  // out and returns their count. Deterministic; plan::GtOrders::order with this learner's
  // options (no allocation once its tables have grown).
  // With path_exact >= the unserved count (> 1): the shortest open path from the UAV over them
  // instead (ties: the lower GT index first at each place). Legs are horizontal distances
  // between the UAV and the GTs.
  // With path_cover >= the unserved count: the GTs in the order of the spot tour (see
  // LearnerOptions::path_cover), and, when spot_of is given, spot_of[i] = the spot that serves
  // out[i]. *covered (when given) says whether the spot tour made the order.
  int path_order(const env::Env& e, int* out, int m, Vec3* spot_of = nullptr,
                 bool* covered = nullptr) const;
  // The target of the network-free rule beside a path-assisted actor (solver path-rule): the
  // first GT this learner's observation lists, and the point its state says to go to, found
  // exactly as observe() finds them (path order, approach point or spot, lookahead). The
  // approach point while it is a metre or more away, else the point above the GT at the UAV's
  // altitude (the UAV is in its range and sees it, so closing in is what is left). The UAV's
  // own position when every GT is served.
  Vec3 rule_target(const env::Env& e) const;
  // The fixed spots of GT k in e's world that path_cover tours (at z_max
  // and mid-altitude, the point above the GT and 8 at r / 2 and 16 at r around it, r the
  // approach radius, inside the area and seeing the GT on the city map; the point above at
  // z_max when none does).
  std::vector<Vec3> spots(const env::Env& e, int k) const;
  // Phi(s) = -(U + d / (sqrt(2) D)): U the GTs still unserved, d the horizontal distance to
  // the nearest of them, sqrt(2) D the largest such distance; Phi = 0 once every GT is served.
  // Serving a GT raises Phi by 1 - (d' - d) / (sqrt(2) D) >= 0 even when the next nearest GT
  // is farther, so the shaping never punishes a service; flying one step (L = v_max delta_ft)
  // toward the nearest raises it by up to L / (sqrt(2) D). Kept in GT units (|Phi| <= K + 1) on
  // purpose: with gamma < 1 the shaping adds (1 - gamma) |Phi| per step to every state's value,
  // and a potential in steps (|Phi| ~ 28 K here) drowned the time cost in that offset (measured:
  // GTs served per episode fell to 2, docs/experiments/notes.txt).
  //   kTour: Phi(s) = -M(s) / L, M the length of a minimum spanning tree over the UAV's
  //   horizontal position and the unserved GTs (Prim, O(K^2) per step, no allocation beyond
  //   the buffers made at construction), L = v_max delta_ft. M is at least half the shortest
  //   tour that visits them all, so -Phi tracks the flight steps left; a GT left far behind
  //   keeps M long until it is served.
  double potential(const env::Env& e) const;
  // The reward the learner trains on for step `s`: the base reward of options().reward plus
  // w (gamma Phi(s') - Phi(s)), with Phi(s') = 0 after the terminal step (mission complete), as
  // the shaping theorem requires.
  double train_reward(const env::StepInfo& s, double phi, double phi_next, double gamma) const {
    const double base =
        o_.reward == RewardKind::kPaper ? s.reward : -s.duration_s / p_->uav.flight_time_s;
    return shaped(base, phi, phi_next, s.success, gamma);
  }
  double shaped(double reward, double phi, double phi_next, bool terminal, double gamma) const {
    if (o_.shaping == 0) return reward;
    return reward + o_.shaping * ((terminal ? 0.0 : gamma * phi_next) - phi);
  }
  const LearnerOptions& options() const { return o_; }

 private:
  mutable std::vector<double> mst_d_;  // Prim's distances
  mutable std::vector<int> mst_i_;
  // The planning pieces of path, path_exact, path_cover and spots (plan/gt_order.hpp), with
  // their tables.
  mutable plan::GtOrders orders_;
  // x/D, y/D, (z - z_min)/(z_max - z_min), n/N_max, share unserved: 5 floats (6 with stall),
  // then cos alpha, sin alpha with rotate.
  void write_own(const env::Env& e, float* o, double alpha) const;
  // The unserved GT nearest to the UAV horizontally (ties: lower index), or -1.
  int nearest_unserved(const env::Env& e) const;
  // The frame angle from q: toward the GT at g, or toward `approach` (when given) while that
  // is a metre or more away horizontally.
  static double heading_to(const Vec3& q, const Vec3& g, const Vec3* approach);
  // The same for GT k from the UAV in e, with its approach point (on the way to next) when
  // LearnerOptions::approach is on.
  double frame_toward(const env::Env& e, int k, const Vec3* next = nullptr) const;
  const scenario::Params* p_;
  LearnerOptions o_;
};

}  // namespace tdctm::ddpg
