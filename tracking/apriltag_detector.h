#pragma once
/// \file apriltag_detector.h
/// AprilTag detection (Debian's libapriltag, its quad threshold adapted to the image's noise) and per-tag
/// pose, with the planar pose ambiguity resolved and a reprojection error in pixels for every pose.

#include "core/camera_intrinsics.h"

#include <Eigen/Geometry>

#include <array>
#include <map>
#include <memory>
#include <string>
#include <vector>

template <class Type>
class vpImage;

namespace clearview {

struct TagDetection {
  int id = -1;
  std::array<Eigen::Vector2d, 4> corners;                 ///< px, in ViSP's order
  Eigen::Isometry3d cMo = Eigen::Isometry3d::Identity();  ///< tag frame in the camera frame
  double reprojection_error_px = 0.0;                     ///< RMS over the 4 corners
  bool ambiguous = false;  ///< the two planar solutions were close in error: temporal consistency chose
};

/// Detects tags of one family; every tag's size comes from `sizes` (by id) or `default_size` (m).
///
/// Planar ambiguity: a square seen from afar has two poses with almost the same reprojection error (a flip
/// about the image plane). Both are refined (from the homography and from its mirror); the lower error wins,
/// unless the two are within `ambiguity_ratio` of each other, in which case the one closer in rotation to the
/// tag's previous pose wins (temporal consistency across calls).
///
/// With roi_tracking, successive calls are frames of one video.
class AprilTagDetector {
 public:
  /// `family`: 36h11 | 25h9 | 16h5 | circle21h7 (those ViSP 3.5 supports); throws std::invalid_argument.
  /// `quad_decimate` > 1 detects quads on a decimated image: faster, less accurate (`clearview bench track`
  /// on the recorded sheet: whole image at 2 takes 0.3 of the time at 1; 0.76 -> 1.9 mm, 0.0017 -> 0.0056
  /// rad worst).
  AprilTagDetector(const std::string& family, double default_size, const CameraIntrinsics& camera,
                   std::map<int, double> sizes = {}, double quad_decimate = 1.0);
  ~AprilTagDetector();

  std::vector<TagDetection> detect(const vpImage<unsigned char>& image);
  /// Gaussian blur (sigma, px) applied to the image the quads are searched in: helps on noisy images.
  void setQuadSigma(double sigma);

  double ambiguity_ratio = 1.5;
  /// Video: search only around the last frame's tags (regions grown by half a tag), with a full-image pass
  /// every `full_every` frames, on each of the `full_every` frames after a tag goes missing, and when the
  /// regions cover most of the image. New tags elsewhere are then found within `full_every` frames. Off:
  /// every call searches the whole image.
  bool roi_tracking = false;
  int full_every = 3;  ///< a tag entering the view is found within 3 frames
  /// With roi_tracking, regions placed where each tag's last motion carries it, grown by a quarter of a
  /// tag (at least 16 px) rather than half, their corners and sizes on libapriltag's 4 px threshold tiles
  /// so that a region's tags have the whole image's corners (the half-tag regions, off the tiles, moved
  /// those of 11-15 % of a video's tags by up to 1 px: AprilTag.PredictedRegionsFindTheWholeImages...).
  /// `clearview bench track` on the recorded sheet: 0.85 of the half-tag regions' time at the median, the
  /// same accuracy. Off by default: docs/performance.md says why.
  bool predicted_regions = false;
  /// Each tag's sides re-fitted on the full-resolution image with bilinear samples (the .cpp says how):
  /// with quad decimation 2, corners as accurate as decimation 1's on rendered frames at less than half its
  /// time (decimation 2 still finds fewer small tags: `clearview bench track`).
  void setRefineEdges(bool on);
  /// libapriltag's worker threads (1 by default: in the simulator the renderer and the controller share
  /// the machine's cores with it); throws std::invalid_argument outside 1..64.
  void setThreads(int threads);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The grey-level span of image noise: over 4x4 tiles (apriltag's threshold tiles; every other one), the
/// median of max - min. Flat surfaces fill most tiles, so edges hardly move the median. Tiles that reach
/// black (0) or white (255) are left out: clipped, their noise is cut, and where they filled most of the
/// image (the synthetic camera's black beyond the table) the span came out low, the quad threshold let the
/// table's noise through, and a frame took twice as long (`clearview bench track`, the rendered video).
/// (The quad threshold's contrast floor is 3 times this, clamped to 5..60.)
int imageNoiseSpan(const vpImage<unsigned char>& image);

/// Tag poses in the format of ViSP's recorded data (visp-images-data AprilTag/ground_truth_pose.txt): per
/// tag a name ending in "_<id>", then tx ty tz θux θuy θuz (m, rad). Throws std::runtime_error naming the
/// file when it cannot be read or holds no pose.
std::map<int, Eigen::Isometry3d> loadTagGroundTruth(const std::string& file);

}  // namespace clearview
