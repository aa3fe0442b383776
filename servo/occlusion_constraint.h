#pragma once
/// \file occlusion_constraint.h
/// The image-space occlusion avoidance constraint of the paper (Section III), nominal and robust.

#include "servo/constraint.h"
#include "servo/occlusion_geometry.h"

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
};

/// A point the occluder must not hide: its image motion and its depth (m, camera frame).
struct ProtectedPoint {
  const PointMotion* motion = nullptr;
  double depth = 0.0;
  Eigen::Vector3d cP = Eigen::Vector3d::Zero();  ///< the point in the camera frame, m (for the ray cast)
  const char* name = "";  ///< identifies the point from tick to tick (a string literal: no allocation)
};

/// How the constraint treated a protected point at the last apply().
enum class OcclusionState {
  clear,    ///< nothing of the occluder is closer than the point, or the point is in front of the solid: no
            ///< rows
  guarded,  ///< outside the polygon: one row per depth-clipped hull edge
  inside,   ///< inside the polygon and behind (part of) the occluder: exit row (see OcclusionConstraint)
};

const char* toString(OcclusionState state);

/// For every protected point and every hull edge (p_a, p_b) of the occluder's projection, clipped by the
/// depth rule to the part closer to the camera than the point, the row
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
class OcclusionConstraint final : public Constraint {
 public:
  OcclusionConstraint(std::string name, const OccluderProjection* occluder, OcclusionConfig config);

  /// The points to protect this tick. Copied into storage that keeps its capacity: no allocation once the
  /// list has reached its usual length.
  void setProtectedPoints(const std::vector<ProtectedPoint>& points);
  void setConfig(const OcclusionConfig& config) { config_ = config; }
  const OcclusionConfig& config() const { return config_; }

  int maxRows() const override;
  /// Appends the rows; returns the smallest signed image distance (px) from a protected point to the
  /// depth-clipped occluder boundary (negative when inside), +inf when nothing is guarded.
  double apply(QpProblem& problem) const override;

  OcclusionState state(int point) const { return states_[point]; }
  /// Entries of any point into the inside state since construction.
  long insideEvents() const { return inside_events_; }

 private:
  const OccluderProjection* occluder_;
  OcclusionConfig config_;
  std::vector<ProtectedPoint> points_;
  mutable std::vector<OcclusionState> states_;
  mutable long inside_events_ = 0;
};

}  // namespace clearview
