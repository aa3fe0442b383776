#pragma once
/// \file occlusion_constraint.h
/// The image-space occlusion avoidance constraint of the paper (Section III), nominal and robust.

#include "servo/constraint.h"
#include "servo/occlusion_geometry.h"

#include <array>
#include <string>
#include <vector>

namespace clearview {

struct OcclusionConfig {
  double t_b = 0.3;     ///< braking time of criterion (7), s
  double delta = 8.0;   ///< Grönwall convergence rate of eq. (16), 1/s
  bool robust = true;   ///< eq. (17) with the bounds below, otherwise the nominal eq. (16)
  double rho_p = 2.0;   ///< bound on the relative position uncertainty |Delta_p|, px
  double rho_v = 20.0;  ///< bound on the relative velocity uncertainty |Delta_pdot|, px/s
  /// Rate of the exit barrier used while a point is inside the occluder's polygon, 1/s.
  double exit_lambda = 10.0;
  /// How the cut outline's crossings move (OccluderCut): exactly (true), or held at their image
  /// parameter on their segments (false, the default; docs/occlusion-constraint.md says why).
  bool exact_cut_motion = false;
  /// Edge pruning: an edge gets no row while the lower bound of F_r along it exceeds what one tick can
  /// consume by this margin (px; see OcclusionConstraint and docs/occlusion-constraint.md). <= 0: no pruning.
  double prune_margin = 20.0;
  /// Robust form only: two more rows per guarded edge of an outline the near plane does not cut, at the
  /// criterion's minimiser -/+ this much of the edge (its parameter s; 0, the default: the minimiser's row
  /// alone). See "Rows beside the minimiser" in docs/occlusion-constraint.md for what it gave and cost.
  double side_row_spacing = 0.0;
};

/// Kinds of occluder, as bits: a protected point may ignore some (ProtectedPoint::ignore).
enum OccluderGroup : unsigned {
  kObjectOccluder = 1u,   ///< a scene object (measured)
  kTcpLinkOccluder = 2u,  ///< a tool-arm link that carries the TCP (the gripper): it cannot hide the TCP
  kArmLinkOccluder = 4u,  ///< another tool-arm link (from kinematics)
};

/// One occluder the constraint guards against: its projection, a stable id (the FSM's and the log's
/// index: objects first, then links) and its group.
struct OccluderRef {
  const OccluderProjection* projection = nullptr;
  int id = 0;
  unsigned group = kObjectOccluder;
};

/// A point no occluder may hide: its image motion and its depth (m, camera frame).
struct ProtectedPoint {
  const PointMotion* motion = nullptr;
  double depth = 0.0;
  Eigen::Vector3d cP = Eigen::Vector3d::Zero();  ///< the point in the camera frame, m (for the ray cast)
  const char* name = "";  ///< identifies the point from tick to tick (a string literal: no allocation)
  unsigned ignore = 0;    ///< OccluderGroup bits this point is not protected against
  /// `depth` with its kinematics (the cut of an occluder at the point's depth moves with it); null: the
  /// depth held still.
  const ScalarMotion* depth_motion = nullptr;
};

/// How the constraint treated a protected point at the last apply().
enum class OcclusionState {
  clear,    ///< nothing of the occluder is closer than the point, or the point is in front of the solid: no
            ///< rows
  guarded,  ///< outside the polygon: one row per depth-clipped hull edge
  inside,   ///< inside the polygon and behind (part of) the occluder: exit row (see OcclusionConstraint)
};

const char* toString(OcclusionState state);

/// For every occluder, every protected point and every hull edge (p_a, p_b) of the occluder's projection,
/// clipped by the depth rule to the part closer to the camera than the point, the row
/// \f$ \dot F + \delta F \ge 0 \f$ at the minimiser \f$ \bar s \f$ of criterion (7) (nominal) or of its
/// robust lower bound (17) (see SegmentCriterion, docs/occlusion-constraint.md). E_t is non-zero only for
/// points carried by the tool arm (eq. 14).
///
/// A point already inside the polygon (noise, or an occlusion that happened before the constraint was on)
/// would make these rows work "on the wrong side" (the paper's warning): they would keep it inside. It is
/// detected and handled explicitly: its edge rows are replaced by one exit barrier on the nearest edge,
/// \f$ \ddot h + 2\lambda\dot h + \lambda^2 h \ge 0 \f$ with h the signed distance to the edge's line
/// (negative inside), which drives the point out at rate lambda; the state is reported as `inside` and
/// counted in insideEvents() (each entry into the state counts once), for the log.
///
/// The nominal form has zero margin: Grönwall's lemma only guarantees \f$ F(t) \ge F(0)e^{-\delta t} \f$, so
/// a point pushed against an edge converges onto it and the discrete-time step can carry it across (the
/// paper's Section III-B warning, reproduced in the tests even without noise). The robust form does not.
///
/// Rows are only written for edges near the point: an edge is pruned while, at every s of its clipped
/// part, \f$ (|d| - \rho_p) - t_b(|\dot d| + \rho_v) \f$ exceeds `prune_margin` (then F_r > 0 along it,
/// and it stays > 0 over the next tick as long as the relative image speed and acceleration stay below
/// prune_margin / dt and prune_margin / (dt (t_b + dt/2)): 5000 px/s and 16000 px/s^2 at 20 px, 250 Hz, t_b
/// 0.3 s; the row then enters with F_r > 0, which Grönwall's bound keeps). Row counts grow with what is
/// near the points, not with the number of occluders.
///
/// The block is laid out occluder by occluder (in the order of setOccluders()): rowsOfOccluder(id) and
/// marginOf(id) tell the FSM which occluder is the one at risk.
class OcclusionConstraint final : public Constraint {
 public:
  /// `max_occluder_ids`: ids run over [0, max_occluder_ids) (storage sized here); `max_points`: the most
  /// protected points in a tick (setProtectedPoints refuses more); `max_hull_points`: the most points of
  /// all the occluders' hulls together in a tick (rowCapacity() is their product).
  OcclusionConstraint(std::string name, OcclusionConfig config, int max_occluder_ids, int max_points,
                      int max_hull_points);

  /// The occluders of this tick (copied; no allocation once the list has reached its usual length).
  void setOccluders(const std::vector<OccluderRef>& occluders);
  /// The points to protect this tick. Copied into storage that keeps its capacity: no allocation once the
  /// list has reached its usual length.
  void setProtectedPoints(const std::vector<ProtectedPoint>& points);
  /// Also grows the row storage the config needs (set-up only: side rows triple the rows per edge).
  void setConfig(const OcclusionConfig& config);
  const OcclusionConfig& config() const { return config_; }

  /// One row per (point, occluder, hull point), three with side rows, or one exit row: bounded by the
  /// hulls' sizes.
  int maxRows() const override;
  int rowCapacity() const override { return rowsPerEdge() * max_points_ * max_hull_points_; }
  /// Appends the rows; returns the smallest signed image distance (px) from a protected point to the
  /// depth-clipped boundary of any occluder (negative when inside), +inf when nothing is guarded.
  double apply(QpProblem& problem) override;

  /// "tool behind occluder3, edge 1 of 4" (the edge of the guarded outline, counted from 0), "goal0 inside
  /// occluder: exit row": the objects named by their scenario sections ([occluder], [occluder2], ...), ids
  /// from kMaxOccluders on "tool-arm link box N".
  std::string describeRow(int row) const override;

  /// How point `point` stood against occluder `id` at the last apply().
  OcclusionState state(int point, int id = 0) const { return states_[point * max_ids_ + id]; }
  /// The rows of occluder `id` within the block, and its margin (px, +inf when it guarded nothing).
  RowRange rowsOfOccluder(int id) const { return rows_[id]; }
  double marginOf(int id) const { return margins_[id]; }
  /// Edges left out by pruning at the last apply() (for the benchmark and the tests).
  int prunedEdges() const { return pruned_; }
  /// Entries of any point into the inside state since construction.
  long insideEvents() const { return inside_events_; }

 private:
  /// The rows of one (point, occluder) pair; returns its margin.
  double applyPair(QpProblem& problem, int point, const OccluderRef& occluder);
  /// The exit barrier of a point inside the guarded outline (outline_, n vertices): on the line of the
  /// outline's edge nearest to it.
  void appendExitRow(QpProblem& problem, const ProtectedPoint& point, int n) const;

  /// What one row of the block guards (describeRow()): the point, the occluder, the outline's edge (-1: the
  /// exit row) and the outline's size.
  struct RowTag {
    int point = 0, id = 0, edge = -1, edges = 0;
  };
  /// Rows per guarded edge: the minimiser's, and the two beside it (OcclusionConfig::side_row_spacing).
  int rowsPerEdge() const { return config_.side_row_spacing > 0 ? 3 : 1; }

  OcclusionConfig config_;
  int max_ids_;
  int max_points_, max_hull_points_;
  std::vector<OccluderRef> occluders_;
  std::vector<ProtectedPoint> points_;
  std::vector<OcclusionState> states_;  ///< point * max_ids_ + id
  std::vector<RowRange> rows_;
  std::vector<double> margins_;
  std::vector<RowTag> row_tags_;  ///< one per row of the block
  int pruned_ = 0;
  OccluderCut cut_;  ///< scratch of applyPair
  std::array<const PointMotion*, kMaxProjectedOccluderPoints + 1> outline_{};
  long inside_events_ = 0;
};

}  // namespace clearview
