#pragma once
/// \file scene.h
/// The tracker's knowledge of the world: the AprilTag-marked objects (goal, occluder, tool marker), each a
/// convex .cao model with one or more tags glued on its faces. File format (JSON): docs/scenes.md.

#include "tracking/cao_model.h"

#include <Eigen/Geometry>

#include <stdexcept>
#include <string>
#include <vector>

namespace clearview {

class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class ObjectRole { goal, occluder, tool, other };
const char* toString(ObjectRole role);

/// One tag on an object. Tag frame as ViSP's vpDetectorAprilTag (setZAlignedWithCameraAxis(false), the
/// default): origin at the tag's centre, x to the right and y up in the tag's bitmap, z out of the surface.
struct SceneTag {
  int id = -1;
  double size = 0.0;                                      ///< m, outer edge of the black border
  Eigen::Isometry3d oMt = Eigen::Isometry3d::Identity();  ///< tag frame in the object frame
  int face = -1;                                          ///< the model face it lies on
  /// The tag's four corners in the object frame, in the order of ViSP's detector (see scene.cpp).
  std::array<Eigen::Vector3d, 4> corners() const;
};

struct SceneObject {
  std::string name;
  ObjectRole role = ObjectRole::other;
  CaoModel model;  ///< scaled to metres, object frame
  std::string model_file;
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  std::vector<SceneTag> tags;
  /// For the goal: the face whose vertices form the goal polygon (default: the face whose outward normal
  /// is closest to the object's +z).
  int goal_face = -1;
  /// For the tool marker: the marker's pose in the tool arm's TCP frame, and the TCP in the object frame.
  Eigen::Isometry3d tcpMo = Eigen::Isometry3d::Identity();
};

struct Scene {
  std::string file;
  std::string family = "36h11";
  std::vector<SceneObject> objects;

  /// The object with this role, or nullptr.
  /// The first object with this role (the only one, but for occluders).
  const SceneObject* find(ObjectRole role) const;
  /// The occluders in file order: the k-th is the observation's occluders[k].
  std::vector<const SceneObject*> occluders() const;
};

/// Reads a scene file. Throws SceneError naming the file, the key (JSON path, e.g. objects[1].tags[0].size)
/// and the value at fault: unknown keys, wrong types, non-positive sizes, duplicate tag ids, a tag that does
/// not lie flat inside one face of its object, a missing or broken model.
Scene loadScene(const std::string& file);

}  // namespace clearview
