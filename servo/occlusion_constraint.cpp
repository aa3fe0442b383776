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

OcclusionConstraint::OcclusionConstraint(std::string name, OcclusionConfig config, int max_occluder_ids,
                                         int max_points, int max_hull_points)
    : Constraint(std::move(name)),
      config_(config),
      max_ids_(max_occluder_ids),
      max_points_(max_points),
      max_hull_points_(max_hull_points),
      rows_(static_cast<size_t>(max_occluder_ids)),
      margins_(static_cast<size_t>(max_occluder_ids), std::numeric_limits<double>::infinity()) {
  occluders_.reserve(static_cast<size_t>(max_occluder_ids));
  row_tags_.reserve(static_cast<size_t>(rowCapacity()));  // a tag per row: apply() does not allocate
}

void OcclusionConstraint::setConfig(const OcclusionConfig& config) {
  config_ = config;
  row_tags_.reserve(static_cast<size_t>(rowCapacity()));
}

void OcclusionConstraint::setOccluders(const std::vector<OccluderRef>& occluders) {
  for (const OccluderRef& o : occluders)
    if (o.id < 0 || o.id >= max_ids_)
      throw std::out_of_range("occluder id " + std::to_string(o.id) + " outside [0, " +
                              std::to_string(max_ids_) + ")");
  occluders_ = occluders;
}

void OcclusionConstraint::setProtectedPoints(const std::vector<ProtectedPoint>& points) {
  if (static_cast<int>(points.size()) > max_points_)
    throw std::logic_error(name() + ": " + std::to_string(points.size()) + " protected points, more than " +
                           std::to_string(max_points_));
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
  return rowsPerEdge() * static_cast<int>(points_.size()) * hull_points;
}

std::string OcclusionConstraint::describeRow(int row) const {
  if (row < 0 || row >= static_cast<int>(row_tags_.size())) return Constraint::describeRow(row);
  const RowTag& tag = row_tags_[static_cast<size_t>(row)];
  // The scene's objects by their scenario sections ([occluder], [occluder2], ...), then the tool arm's boxes.
  const std::string occluder = tag.id < kMaxOccluders
                                   ? occluderSection(tag.id)
                                   : "tool-arm link box " + std::to_string(tag.id - kMaxOccluders);
  const std::string text = std::string(points_[static_cast<size_t>(tag.point)].name) +
                           (tag.edge < 0 ? " inside " : " behind ") + occluder;
  if (tag.edge < 0) return text + ": exit row";
  return text + ", edge " + std::to_string(tag.edge) + " of " + std::to_string(tag.edges);
}

double OcclusionConstraint::apply(QpProblem& problem) {
  double margin = std::numeric_limits<double>::infinity();
  pruned_ = 0;
  row_tags_.clear();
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

void OcclusionConstraint::appendExitRow(QpProblem& problem, const ProtectedPoint& pp, int n) const {
  const Eigen::Vector2d& pt = pp.motion->value;
  // Exit barrier on the nearest edge's line.
  int nearest = 0;
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    const double dist = distanceToSegment(pt, outline_[i]->value, outline_[(i + 1) % n]->value);
    if (dist < best) {
      best = dist;
      nearest = i;
    }
  }
  const PointMotion& A = *outline_[nearest];
  const PointMotion& B = *outline_[(nearest + 1) % n];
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
}

double OcclusionConstraint::applyPair(QpProblem& problem, int k, const OccluderRef& o) {
  const OccluderProjection* occluder = o.projection;
  const ProtectedPoint& pp = points_[k];
  OcclusionState& state = states_[k * max_ids_ + o.id];
  const OcclusionState previous = state;
  state = OcclusionState::clear;
  double margin = std::numeric_limits<double>::infinity();
  if ((pp.ignore & o.group) != 0) return margin;
  if (occluder->hullSize() < 2 || pp.depth <= occluder->minDepth()) return margin;  // in front of it all
  const Eigen::Vector2d& pt = pp.motion->value;

  // The outline to guard: the whole occluder's when the point is behind all of it, else the outline of its
  // part closer than the point (OccluderCut). `exact`: inside that outline means hidden. Only when the cut
  // cannot be built (part of the occluder behind the near plane) does the paper's depth rule clip the
  // whole outline's edges, with a ray cast for "hidden".
  bool exact = pp.depth >= occluder->maxDepth();
  bool clip = false;
  int n = 0;
  ScalarMotion still;
  if (!pp.depth_motion) still.value(0) = pp.depth;
  if (!exact && cut_.build(*occluder, pp.depth_motion ? *pp.depth_motion : still, config_.exact_cut_motion)) {
    n = cut_.hullSize();
    for (int i = 0; i < n; ++i)
      outline_[i] = &cut_.hullMotion(i);
    exact = true;
  } else {
    n = occluder->hullSize();
    for (int i = 0; i < n; ++i)
      outline_[i] = &occluder->hullPoint(i).motion;
    clip = !exact;
  }
  if (n < 2) return margin;

  double signed_distance = 0;
  if (n >= 3 && polygonContains(outline_.data(), n, pt, &signed_distance)) {
    // Inside the outline: hidden when it is exact, else only if the solid lies between the camera and the
    // point (ray cast). A point in front of the solid cannot become hidden without passing through it.
    if (!exact && !occluder->hides(pp.cP)) return margin;
    appendExitRow(problem, pp, n);
    row_tags_.push_back({k, o.id, -1, n});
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
    const int j = (i + 1) % n;
    double lo = 0.0, hi = 1.0;
    if (clip && !clipByDepth(occluder->hullPoint(i).cP, occluder->hullPoint(j).cP, pp.depth, lo, hi))
      continue;
    crit.a = outline_[i];
    crit.b = outline_[j];
    // The margin is geometric: the distance to the guarded edge (not |d| at the criterion's minimiser).
    const double distance = distanceToSegment(pt, crit.a->value, crit.b->value, lo, hi);
    margin = std::min(margin, distance);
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
    row_tags_.push_back({k, o.id, i, n});
    // The robust F_r is no parabola in s: its minimum along the edge can be flat and move from tick to
    // tick, and a row at the minimiser alone let the minimum fall while the row held. Rows at s* -/+ the
    // spacing bound F_r's fall next to it; not on an outline cut by the near plane, whose crossings' motion
    // is approximate (docs/occlusion-constraint.md, "Rows beside the minimiser").
    if (config_.side_row_spacing > 0 && (crit.rho_p > 0 || crit.rho_v > 0) && !occluder->cutByNearPlane()) {
      for (const double side : {s - config_.side_row_spacing, s + config_.side_row_spacing}) {
        if (side < lo || side > hi) continue;
        crit.row(side, config_.delta, E, g);
        problem.appendRow(E, g);
        row_tags_.push_back({k, o.id, i, n});
      }
    }
    state = OcclusionState::guarded;
  }
  return margin;
}

}  // namespace clearview
