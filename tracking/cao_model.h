#pragma once
/// \file cao_model.h
/// CAD models in ViSP's .cao format (the one vpMbGenericTracker reads), restricted to what a convex obstacle
/// or goal needs: "3D points" and "Faces from 3D points". Read by hand because ViSP parses .cao only inside
/// its tracker (vpMbTracker::loadModel), with no API that returns the geometry.

#include <Eigen/Core>

#include <stdexcept>
#include <string>
#include <vector>

namespace clearview {

class CaoModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A convex polyhedron: vertices (m, model frame) and faces as vertex index lists, each face's outward
/// normal.
struct CaoModel {
  std::string file;
  std::vector<Eigen::Vector3d> points;
  std::vector<std::vector<int>> faces;
  std::vector<Eigen::Vector3d> normals;  ///< outward unit normal per face
};

/// Reads a .cao file; throws CaoModelError naming the file and line for malformed input, for lines, cylinders
/// or circles (not supported), for non-planar faces and for a model that is not convex.
CaoModel loadCaoModel(const std::string& file);

/// Writes the model as a .cao file (points and faces from points), e.g. a scaled copy for ViSP's tracker,
/// which reads models only from files. Throws CaoModelError when the file cannot be written.
void writeCaoModel(const CaoModel& model, const std::string& file);

}  // namespace clearview
