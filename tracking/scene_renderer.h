#pragma once
/// \file scene_renderer.h
/// The simulator's synthetic camera: renders the table, the objects' faces and their AprilTags (bitmaps
/// from libapriltag's apriltag_to_image) as seen from a camera pose, in depth order, at the calibration's
/// resolution, with optional blur and noise. Two engines draw the same textured planes the same way: a
/// scan-line rasterizer written here (the default) and ViSP's vpImageSimulator (the reference it is tested
/// against pixel by pixel, about 10 times slower).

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
  /// Which code draws the planes.
  enum class Engine {
    /// Per image row, the span of pixels whose ray meets the face is solved for (each of the face's four
    /// edges and the camera plane is one linear condition along the row), and only that span is sampled:
    /// the cost is the pixels covered, not every face's bounding box tested pixel by pixel. A face reaching
    /// behind the camera is drawn where it is in front (the reference skips it whole).
    scanline,
    /// ViSP's vpImageSimulator per plane, into a shared z-buffer (the engine before issue 31).
    visp,
  };
  struct Config {
    Engine engine = Engine::scanline;
    /// Engine::scanline draws each face only within the region vpImageSimulator visits: the rows from
    /// floor(top) to before floor(bottom), the columns likewise, of the projected corners' bounding box,
    /// clamped to the image less its last row and column. It leaves out the last row and column a face
    /// covers (and the image's last row and column). For the pixel-wise test against the reference only.
    bool visp_region = false;
    /// Engine::scanline: threads drawing each frame (1 or 2; the picture is the same).
    int threads = 2;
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
