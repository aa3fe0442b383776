#include "servo/fov_constraint.h"

#include <cstdio>
#include <limits>

namespace clearview {

FovConstraint::FovConstraint(std::string name, int max_points, const CameraIntrinsics* camera,
                             double margin_px, double lambda, double min_depth)
    : Constraint(std::move(name)),
      max_points_(max_points),
      camera_(camera),
      margin_(margin_px),
      lambda_(lambda),
      min_depth_(min_depth) {
  points_.reserve(static_cast<size_t>(max_points));
  depths_.reserve(static_cast<size_t>(max_points));
  names_.reserve(static_cast<size_t>(max_points));
}

RowRange FovConstraint::rowsOf(std::string_view part) const {
  constexpr std::string_view kDepth = ".depth";
  const bool depth = part.size() > kDepth.size() && part.substr(part.size() - kDepth.size()) == kDepth;
  const std::string_view point = depth ? part.substr(0, part.size() - kDepth.size()) : part;
  int row = 0;
  for (size_t k = 0; k < points_.size(); ++k) {
    if (point == names_[k]) {
      if (!depth) return {row, 4};
      return depths_[k] ? RowRange{row + 4, 1} : RowRange{};
    }
    row += depths_[k] ? 5 : 4;
  }
  return {};
}

std::string FovConstraint::describeRow(int row) const {
  static const char* const kBorders[4] = {"u >=", "u <=", "v >=", "v <="};
  const double limits[4] = {margin_, camera_->width - margin_, margin_, camera_->height - margin_};
  char text[96];
  int first = 0;
  for (size_t k = 0; k < points_.size(); ++k) {
    const int rows = depths_[k] ? 5 : 4, i = row - first;
    first += rows;
    if (i < 0 || i >= rows) continue;
    if (i == 4)
      std::snprintf(text, sizeof text, "%s: depth >= %g m", names_[k], min_depth_);
    else
      std::snprintf(text, sizeof text, "%s: %s %g px", names_[k], kBorders[i], limits[i]);
    return text;
  }
  return Constraint::describeRow(row);
}

double FovConstraint::apply(QpProblem& problem) {
  double smallest = std::numeric_limits<double>::infinity();
  const double limits[2][2] = {{margin_, camera_->width - margin_}, {margin_, camera_->height - margin_}};
  for (size_t k = 0; k < points_.size(); ++k) {
    const PointMotion* p = points_[k];
    for (int axis = 0; axis < 2; ++axis) {
      const double y = p->value[axis], yd = p->rate[axis], d = p->drift[axis];
      const double h_lo = y - limits[axis][0], h_hi = limits[axis][1] - y;
      problem.appendBarrierRow(p->J.row(axis), d, yd, h_lo, lambda_);     // h = y - y_min
      problem.appendBarrierRow(-p->J.row(axis), -d, -yd, h_hi, lambda_);  // h = y_max - y
      smallest = std::min({smallest, h_lo, h_hi});
    }
    if (const ScalarMotion* z = depths_[k]) {  // Z - min_depth >= 0 (a margin in m: not in `smallest`)
      problem.appendBarrierRow(z->J, z->drift[0], z->rate[0], z->value[0] - min_depth_, lambda_);
    }
  }
  return smallest;
}

}  // namespace clearview
