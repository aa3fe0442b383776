#pragma once
/// \file scene_renderer.h
/// The simulator's synthetic camera: renders the table, the objects' faces and their AprilTags (bitmaps
/// from libapriltag's apriltag_to_image) as seen from a camera pose, in depth order (ViSP's
/// vpImageSimulator with a list of planes), at the calibration's resolution, with optional blur and noise.

#include "core/camera_intrinsics.h"
#include "tracking/scene.h"

#include <Eigen/Geometry>

#include <memory>
#include <vector>

template <class Type>
class vpImage;

namespace clearview {

class SceneRenderer {
 public:
  struct Config {
    double texel = 0.0005;     ///< texture resolution on the objects' faces, m
    double blur_sigma_px = 0;  ///< Gaussian blur of the rendered image, px (0: none)
    double noise_sigma = 0;    ///< Gaussian noise on every grey level (0..255)
    unsigned seed = 1;
    bool table = true;          ///< a table plane z = table_height in the world frame
    double table_height = 0.0;  ///< m
    Eigen::Vector2d table_min{-0.2, -0.6}, table_max{0.9, 0.6};  ///< m, its extent in x and y
  };

  /// `family` names the tag family of every tag (36h11, 25h9, 16h5, circle21h7).
  SceneRenderer(const CameraIntrinsics& camera, const std::string& family, const Config& config);
  SceneRenderer(const CameraIntrinsics& camera, const std::string& family);
  ~SceneRenderer();

  /// Adds an object (its model's faces: triangles or quadrilaterals) with its tags; returns its index for
  /// setPose().
  int addObject(const CaoModel& model, const std::vector<SceneTag>& tags);
  void setPose(int object, const Eigen::Isometry3d& wMo);

  /// Renders the view of a camera at wMc (world frame: the objects' and the table's).
  void render(const Eigen::Isometry3d& wMc, vpImage<unsigned char>& image);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace clearview
