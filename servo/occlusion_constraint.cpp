#include "servo/occlusion_constraint.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace clearview {

const char* toString(OcclusionState s) {
  switch (s) {
    case OcclusionState::clear:
      return "clear";
    case OcclusionState::guarded:
      return "guarded";
    case OcclusionState::inside:
      return "inside";
  }
  return "unknown";
}

OcclusionConstraint::OcclusionConstraint(std::string name, const OccluderProjection* occluder,
                                         OcclusionConfig config)
    : Constraint(std::move(name)), occluder_(occluder), config_(config) {}

void OcclusionConstraint::setProtectedPoints(const std::vector<ProtectedPoint>& points) {
  // The same points (by name) as before keep their state, so that entries into `inside` count once.
  bool same = points.size() == points_.size();
  for (size_t i = 0; same && i < points.size(); ++i)
    same = std::strcmp(points[i].name, points_[i].name) == 0;
  points_ = points;
  if (!same) states_.assign(points_.size(), OcclusionState::clear);
}

int OcclusionConstraint::maxRows() const {
  return static_cast<int>(points_.size()) * kMaxProjectedOccluderPoints;
}

double OcclusionConstraint::apply(QpProblem& problem) const {
  double margin = std::numeric_limits<double>::infinity();
  const int n = occluder_->hullSize();
  for (size_t k = 0; k < points_.size(); ++k) {
    const ProtectedPoint& pp = points_[k];
    const OcclusionState previous = states_[k];
    states_[k] = OcclusionState::clear;
    if (n < 2 || pp.depth <= occluder_->minDepth()) continue;  // in front of the whole occluder
    const Eigen::Vector2d& pt = pp.motion->value;

    double signed_distance = 0;
    if (n >= 3 && occluder_->contains(pt, &signed_distance)) {
      // Inside the outline: hidden only if the solid lies between the camera and the point (ray cast). A
      // point in front of the solid cannot become hidden without passing through it: no rows.
      if (!occluder_->hides(pp.cP)) continue;
      // Exit barrier on the nearest edge's line.
      int nearest = 0;
      double best = std::numeric_limits<double>::infinity();
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector2d a = occluder_->hullPoint(i).motion.value,
                              b = occluder_->hullPoint((i + 1) % n).motion.value;
        const double dist = distanceToSegment(pt, a, b);
        if (dist < best) {
          best = dist;
          nearest = i;
        }
      }
      const PointMotion& A = occluder_->hullPoint(nearest).motion;
      const PointMotion& B = occluder_->hullPoint((nearest + 1) % n).motion;
      const Eigen::Vector2d e = B.value - A.value;
      const double len = std::max(e.norm(), 1e-12);
      const Eigen::Vector2d outward(e.y() / len, -e.x() / len);  // right of a CCW edge is outside
      const double s = nearestOnSegment(pt, A.value, B.value);
      // h = n^T (p_t - p_s), the edge direction taken as fixed over the tick.
      const double h = outward.dot(pt - A.value);
      const double hd = outward.dot(pp.motion->rate - (A.rate + s * (B.rate - A.rate)));
      const Eigen::Matrix<double, 1, kDof> Jh =
          outward.transpose() * (pp.motion->J - (A.J + s * (B.J - A.J)));
      const double dh = outward.dot(pp.motion->drift - (A.drift + s * (B.drift - A.drift)));
      problem.appendBarrierRow(Jh, dh, hd, h, config_.exit_lambda);
      states_[k] = OcclusionState::inside;
      if (previous != OcclusionState::inside) ++inside_events_;
      margin = std::min(margin, signed_distance);
      continue;
    }

    SegmentCriterion crit;
    crit.t = pp.motion;
    crit.t_b = config_.t_b;
    crit.rho_p = config_.robust ? config_.rho_p : 0.0;
    crit.rho_v = config_.robust ? config_.rho_v : 0.0;
    for (int i = 0; i < n; ++i) {
      const OccluderProjection::Point& a = occluder_->hullPoint(i);
      const OccluderProjection::Point& b = occluder_->hullPoint((i + 1) % n);
      double lo, hi;
      if (!clipByDepth(a.cP, b.cP, pp.depth, lo, hi)) continue;
      crit.a = &a.motion;
      crit.b = &b.motion;
      const double s = crit.minimiser(lo, hi);
      Eigen::Matrix<double, 1, kDof> E;
      double g;
      crit.row(s, config_.delta, E, g);
      problem.appendRow(E, g);
      states_[k] = OcclusionState::guarded;
      // The margin is geometric: the distance to the clipped edge (not |d| at the criterion's minimiser).
      margin = std::min(margin, distanceToSegment(pt, a.motion.value, b.motion.value, lo, hi));
    }
  }
  return margin;
}

}  // namespace clearview
