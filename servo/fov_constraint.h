#pragma once
/// \file fov_constraint.h
/// Field of view: protected image points stay inside the image, with a margin.

#include "core/camera_intrinsics.h"
#include "servo/constraint.h"
#include "servo/feature_motion.h"

#include <stdexcept>
#include <string>
#include <vector>

namespace clearview {

/// For each protected point and each image border, h = distance to the border minus the margin (px) is kept
/// non-negative by the second-order barrier (Grönwall's lemma applied twice, with rate lambda):
/// \f[ \ddot h + 2\lambda \dot h + \lambda^2 h \ge 0 \f]
/// i.e. \f$ \psi = \dot h + \lambda h \f$ obeys \f$ \dot\psi \ge -\lambda\psi \f$; if \f$ \psi(0) \ge 0 \f$
/// and h(0) >= 0 then h(t) >= 0 for all t, and otherwise h is driven back at rate lambda. 4 rows per point.
/// Visibility also needs the point in front of the camera: for points given with their depth, a fifth row
/// keeps Z >= min_depth by the same barrier (without it the camera can run into the tool or the goal, where
/// the interaction matrix grows without bound).
/// Each point has a name: rowsOf(name) are its 4 border rows (u >= min, u <= max, v >= min, v <= max),
/// rowsOf(name + ".depth") its depth row.
class FovConstraint final : public Constraint {
 public:
  /// `max_points`: the most points it is given in a tick (addPoint refuses more).
  FovConstraint(std::string name, int max_points, const CameraIntrinsics* camera, double margin_px,
                double lambda, double min_depth = 0.0);

  /// Removes every point (keeps the storage: no allocation once the lists have grown).
  void clearPoints() {
    points_.clear();
    depths_.clear();
    names_.clear();
  }
  /// A point to keep in view (bound by pointer, refreshed by the caller every tick), with its depth motion
  /// or nullptr, and its name (a string that outlives the constraint, e.g. a literal).
  void addPoint(const PointMotion* point, const ScalarMotion* depth, const char* name) {
    if (static_cast<int>(points_.size()) >= max_points_)
      throw std::logic_error(this->name() + ": more than " + std::to_string(max_points_) + " points");
    points_.push_back(point);
    depths_.push_back(depth);
    names_.push_back(name);
  }
  int maxRows() const override { return 5 * static_cast<int>(points_.size()); }
  int rowCapacity() const override { return 5 * max_points_; }
  /// Appends 4 rows per point; returns the smallest h (px).
  double apply(QpProblem& problem) override;
  RowRange rowsOf(std::string_view part) const override;
  /// "tool: u >= 20 px" (the border row of a point), "goal0: depth >= 0.15 m".
  std::string describeRow(int row) const override;

 private:
  int max_points_;
  const CameraIntrinsics* camera_;
  double margin_;
  double lambda_;
  double min_depth_;
  std::vector<const PointMotion*> points_;
  std::vector<const ScalarMotion*> depths_;
  std::vector<const char*> names_;
};

}  // namespace clearview
