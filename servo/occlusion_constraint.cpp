#include "servo/occlusion_constraint.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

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

OcclusionConstraint::OcclusionConstraint(std::string name, OcclusionConfig config, int max_occluder_ids)
    : Constraint(std::move(name)),
      config_(config),
      max_ids_(max_occluder_ids),
      rows_(static_cast<size_t>(max_occluder_ids)),
      margins_(static_cast<size_t>(max_occluder_ids), std::numeric_limits<double>::infinity()) {
  occluders_.reserve(static_cast<size_t>(max_occluder_ids));
}

void OcclusionConstraint::setOccluders(const std::vector<OccluderRef>& occluders) {
  for (const OccluderRef& o : occluders)
    if (o.id < 0 || o.id >= max_ids_)
      throw std::out_of_range("occluder id " + std::to_string(o.id) + " outside [0, " +
                              std::to_string(max_ids_) + ")");
  occluders_ = occluders;
}

void OcclusionConstraint::setProtectedPoints(const std::vector<ProtectedPoint>& points) {
  // The same points (by name) as before keep their state, so that entries into `inside` count once.
  bool same = points.size() == points_.size();
  for (size_t i = 0; same && i < points.size(); ++i)
    same = std::strcmp(points[i].name, points_[i].name) == 0;
  points_ = points;
  if (!same) states_.assign(points_.size() * static_cast<size_t>(max_ids_), OcclusionState::clear);
}

int OcclusionConstraint::maxRows() const {
  int hull_points = 0;
  for (const OccluderRef& o : occluders_)
    hull_points += o.projection->hullSize();
  return static_cast<int>(points_.size()) * hull_points;
}

double OcclusionConstraint::apply(QpProblem& problem) const {
  double margin = std::numeric_limits<double>::infinity();
  pruned_ = 0;
  const int block_first = problem.rows();
  for (int id = 0; id < max_ids_; ++id) {
    rows_[id] = RowRange();
    margins_[id] = std::numeric_limits<double>::infinity();
  }
  for (const OccluderRef& o : occluders_) {
    const int first = problem.rows();
    double m = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < points_.size(); ++k)
      m = std::min(m, applyPair(problem, static_cast<int>(k), o));
    rows_[o.id] = {first - block_first, problem.rows() - first};
    margins_[o.id] = m;
    margin = std::min(margin, m);
  }
  return margin;
}

double OcclusionConstraint::applyPair(QpProblem& problem, int k, const OccluderRef& o) const {
  const OccluderProjection* occluder = o.projection;
  const ProtectedPoint& pp = points_[k];
  OcclusionState& state = states_[k * max_ids_ + o.id];
  const OcclusionState previous = state;
  state = OcclusionState::clear;
  double margin = std::numeric_limits<double>::infinity();
  const int n = occluder->hullSize();
  if ((pp.ignore & o.group) != 0) return margin;
  if (n < 2 || pp.depth <= occluder->minDepth()) return margin;  // in front of the whole occluder
  const Eigen::Vector2d& pt = pp.motion->value;

  double signed_distance = 0;
  if (n >= 3 && occluder->contains(pt, &signed_distance)) {
    // Inside the outline: hidden only if the solid lies between the camera and the point (ray cast). A
    // point in front of the solid cannot become hidden without passing through it: no rows.
    if (!occluder->hides(pp.cP)) return margin;
    // Exit barrier on the nearest edge's line.
    int nearest = 0;
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d a = occluder->hullPoint(i).motion.value,
                            b = occluder->hullPoint((i + 1) % n).motion.value;
      const double dist = distanceToSegment(pt, a, b);
      if (dist < best) {
        best = dist;
        nearest = i;
      }
    }
    const PointMotion& A = occluder->hullPoint(nearest).motion;
    const PointMotion& B = occluder->hullPoint((nearest + 1) % n).motion;
    const Eigen::Vector2d e = B.value - A.value;
    const double len = std::max(e.norm(), 1e-12);
    const Eigen::Vector2d outward(e.y() / len, -e.x() / len);  // right of a CCW edge is outside
    const double s = nearestOnSegment(pt, A.value, B.value);
    // h = n^T (p_t - p_s), the edge direction taken as fixed over the tick.
    const double h = outward.dot(pt - A.value);
    const double hd = outward.dot(pp.motion->rate - (A.rate + s * (B.rate - A.rate)));
    const Eigen::Matrix<double, 1, kDof> Jh = outward.transpose() * (pp.motion->J - (A.J + s * (B.J - A.J)));
    const double dh = outward.dot(pp.motion->drift - (A.drift + s * (B.drift - A.drift)));
    problem.appendBarrierRow(Jh, dh, hd, h, config_.exit_lambda);
    state = OcclusionState::inside;
    if (previous != OcclusionState::inside) ++inside_events_;
    return signed_distance;
  }

  SegmentCriterion crit;
  crit.t = pp.motion;
  crit.t_b = config_.t_b;
  crit.rho_p = config_.robust ? config_.rho_p : 0.0;
  crit.rho_v = config_.robust ? config_.rho_v : 0.0;
  for (int i = 0; i < n; ++i) {
    const OccluderProjection::Point& a = occluder->hullPoint(i);
    const OccluderProjection::Point& b = occluder->hullPoint((i + 1) % n);
    double lo, hi;
    if (!clipByDepth(a.cP, b.cP, pp.depth, lo, hi)) continue;
    // The margin is geometric: the distance to the clipped edge (not |d| at the criterion's minimiser).
    const double distance = distanceToSegment(pt, a.motion.value, b.motion.value, lo, hi);
    margin = std::min(margin, distance);
    crit.a = &a.motion;
    crit.b = &b.motion;
    if (config_.prune_margin > 0) {
      // |d'| is affine in s: its largest norm over [lo, hi] is at an end.
      const double rate = std::max(crit.dRate(lo).norm(), crit.dRate(hi).norm());
      if (distance - crit.rho_p - config_.t_b * (rate + crit.rho_v) > config_.prune_margin) {
        ++pruned_;
        continue;
      }
    }
    const double s = crit.minimiser(lo, hi);
    Eigen::Matrix<double, 1, kDof> E;
    double g;
    crit.row(s, config_.delta, E, g);
    problem.appendRow(E, g);
    state = OcclusionState::guarded;
  }
  return margin;
}

}  // namespace clearview
