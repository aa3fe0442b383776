#include "tracking/apriltag_detector.h"

#include "tracking/pose_refinement.h"
#include "tracking/visp_conversions.h"

#include <visp3/core/vpImage.h>
#include <visp3/core/vpImageTools.h>
#include <visp3/core/vpPoint.h>
#include <visp3/detection/vpDetectorAprilTag.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>

namespace clearview {
namespace {

vpDetectorAprilTag::vpAprilTagFamily parseFamily(const std::string& f) {
  if (f == "36h11") return vpDetectorAprilTag::TAG_36h11;
  if (f == "25h9") return vpDetectorAprilTag::TAG_25h9;
  if (f == "16h5") return vpDetectorAprilTag::TAG_16h5;
  if (f == "circle21h7") return vpDetectorAprilTag::TAG_CIRCLE21h7;
  throw std::invalid_argument("tag family '" + f +
                              "' is not one ViSP 3.5 detects (36h11, 25h9, 16h5, circle21h7)");
}

}  // namespace

struct AprilTagDetector::Impl {
  vpDetectorAprilTag detector;
  vpCameraParameters cam;
  CameraIntrinsics intrinsics;
  double default_size;
  std::map<int, double> sizes;
  std::map<int, Eigen::Isometry3d> previous;  ///< last pose per tag id
  std::vector<TagDetection> last;             ///< the last frame's tags (regions of interest)
  int frames_since_full = 0;
  int full_frames_left = 0;  ///< whole-image searches still due after a tag went missing

  /// A pixel rectangle [left, right) x [top, bottom).
  struct Roi {
    int left, top, right, bottom;
    int width() const { return right - left; }
    int height() const { return bottom - top; }
    bool overlaps(const Roi& o) const {
      return left < o.right && o.left < right && top < o.bottom && o.top < bottom;
    }
    Roi united(const Roi& o) const {
      return {std::min(left, o.left), std::min(top, o.top), std::max(right, o.right),
              std::max(bottom, o.bottom)};
    }
  };

  /// Detects in `image`, whose pixel (0, 0) is (left, top) of the full image, appending to `out`.
  void detectIn(const vpImage<unsigned char>& image, int left, int top, double ambiguity_ratio,
                std::vector<TagDetection>& out);

  double sizeOf(int id) const {
    const auto it = sizes.find(id);
    return it == sizes.end() ? default_size : it->second;
  }
};

AprilTagDetector::AprilTagDetector(const std::string& family, double default_size,
                                   const CameraIntrinsics& camera, std::map<int, double> sizes,
                                   double quad_decimate)
    : impl_(std::make_unique<Impl>()) {
  if (!(default_size > 0)) throw std::invalid_argument("tag size must be positive");
  if (!(quad_decimate >= 1.0)) throw std::invalid_argument("quad decimation must be >= 1");
  impl_->detector.setAprilTagFamily(parseFamily(family));
  // The homography's two solutions only start our own refinement (pose_refinement.h), on corners in ViSP's
  // pixel convention: ViSP's own virtual visual servoing on top would be spent twice.
  impl_->detector.setAprilTagPoseEstimationMethod(vpDetectorAprilTag::HOMOGRAPHY);
  impl_->detector.setAprilTagQuadDecimate(static_cast<float>(quad_decimate));
  impl_->detector.setAprilTagNbThreads(1);  // a second thread only adds overhead on 2 cores (measured)
  impl_->cam.initPersProjWithoutDistortion(camera.px, camera.py, camera.u0, camera.v0);
  impl_->intrinsics = camera;
  impl_->default_size = default_size;
  impl_->sizes = std::move(sizes);
}

AprilTagDetector::~AprilTagDetector() = default;

std::map<int, Eigen::Isometry3d> loadTagGroundTruth(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file + ": cannot open the ground truth");
  std::map<int, Eigen::Isometry3d> truth;
  std::string name;
  while (in >> name) {
    Eigen::Vector3d t, tu;
    if (!(in >> t.x() >> t.y() >> t.z() >> tu.x() >> tu.y() >> tu.z()) ||
        name.rfind('_') == std::string::npos)
      throw std::runtime_error(file + ": '" + name + "' is not followed by tx ty tz tux tuy tuz");
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = t;
    if (tu.norm() > 0) T.linear() = Eigen::AngleAxisd(tu.norm(), tu.normalized()).toRotationMatrix();
    truth[std::stoi(name.substr(name.rfind('_') + 1))] = T;
  }
  if (truth.empty()) throw std::runtime_error(file + ": no tag pose in it");
  return truth;
}

void AprilTagDetector::setQuadSigma(double sigma) {
  if (!(sigma >= 0.0)) throw std::invalid_argument("quad sigma must be >= 0");
  impl_->detector.setAprilTagQuadSigma(static_cast<float>(sigma));
}

std::vector<TagDetection> AprilTagDetector::detect(const vpImage<unsigned char>& image) {
  Impl& im = *impl_;
  const int W = static_cast<int>(image.getWidth()), H = static_cast<int>(image.getHeight());
  std::vector<TagDetection> out;
  // Regions around last frame's tags, grown by half a tag (and 16 px) each way, overlapping ones merged.
  std::vector<Impl::Roi> rois;
  bool full =
      !roi_tracking || im.last.empty() || im.frames_since_full + 1 >= full_every || im.full_frames_left > 0;
  im.full_frames_left = std::max(0, im.full_frames_left - 1);
  if (!full) {
    for (const TagDetection& d : im.last) {
      double u0 = W, v0 = H, u1 = 0, v1 = 0;
      for (const auto& c : d.corners) {
        u0 = std::min(u0, c.x());
        v0 = std::min(v0, c.y());
        u1 = std::max(u1, c.x());
        v1 = std::max(v1, c.y());
      }
      const double grow = std::max(16.0, 0.5 * std::max(u1 - u0, v1 - v0));
      Impl::Roi r{std::max(0, static_cast<int>(u0 - grow)), std::max(0, static_cast<int>(v0 - grow)),
                  std::min(W, static_cast<int>(u1 + grow) + 1), std::min(H, static_cast<int>(v1 + grow) + 1)};
      rois.push_back(r);
    }
    for (bool merged = true; merged;) {
      merged = false;
      for (size_t i = 0; i < rois.size() && !merged; ++i)
        for (size_t j = i + 1; j < rois.size() && !merged; ++j)
          if (rois[i].overlaps(rois[j])) {
            rois[i] = rois[i].united(rois[j]);
            rois.erase(rois.begin() + static_cast<long>(j));
            merged = true;
          }
    }
    long area = 0;
    for (const Impl::Roi& r : rois)
      area += static_cast<long>(r.width()) * r.height();
    full = area > 0.6 * W * H;  // nearly the whole image: one pass is cheaper
  }
  if (full) {
    im.detectIn(image, 0, 0, ambiguity_ratio, out);
    im.frames_since_full = 0;
  } else {
    vpImage<unsigned char> crop;
    for (const Impl::Roi& r : rois) {
      vpImageTools::crop(image, static_cast<unsigned>(r.top), static_cast<unsigned>(r.left),
                         static_cast<unsigned>(r.height()), static_cast<unsigned>(r.width()), crop);
      im.detectIn(crop, r.left, r.top, ambiguity_ratio, out);
    }
    ++im.frames_since_full;
  }
  // A tag of the last frame missing: search the whole image for the next full_every frames (it may be
  // anywhere now, or come back from behind something), then every full_every frames again.
  for (const TagDetection& d : im.last)
    if (std::none_of(out.begin(), out.end(), [&](const TagDetection& o) { return o.id == d.id; }))
      im.full_frames_left = full_every;
  // The same tag found twice (in two regions, or two copies in view): keep the better fit.
  std::sort(out.begin(), out.end(), [](const TagDetection& a, const TagDetection& b) {
    return a.id != b.id ? a.id < b.id : a.reprojection_error_px < b.reprojection_error_px;
  });
  out.erase(std::unique(out.begin(), out.end(),
                        [](const TagDetection& a, const TagDetection& b) { return a.id == b.id; }),
            out.end());
  for (const TagDetection& d : out)
    im.previous[d.id] = d.cMo;
  im.last = out;
  return out;
}

void AprilTagDetector::Impl::detectIn(const vpImage<unsigned char>& image, int left, int top,
                                      double ambiguity_ratio, std::vector<TagDetection>& out) {
  if (!detector.detect(image)) return;
  // The region's pixels are the image's shifted by (left, top): the same camera with its principal point
  // moved gives poses in the camera frame.
  vpCameraParameters roi_cam;
  roi_cam.initPersProjWithoutDistortion(intrinsics.px, intrinsics.py, intrinsics.u0 - left,
                                        intrinsics.v0 - top);
  const std::vector<int> ids = detector.getTagsId();
  const std::vector<std::vector<vpImagePoint>> corners = detector.getTagsCorners();
  std::map<int, double> size_map;
  for (int id : ids)
    size_map[id] = sizeOf(id);
  const std::vector<std::vector<vpPoint>> object = detector.getTagsPoints3D(ids, size_map);
  for (size_t i = 0; i < ids.size(); ++i) {
    TagDetection d;
    d.id = ids[i];
    // The apriltag library puts pixel centres at half-integers, ViSP's camera model at integers: without
    // this shift every corner is half a pixel off (measured on rendered tags: +0.5 px in u and v, which on
    // a 30-pixel tag is a 1.7 % depth error).
    std::vector<Eigen::Vector3d> oP(4);
    std::vector<Eigen::Vector2d> uv(4);
    for (int k = 0; k < 4; ++k) {
      d.corners[k] = {corners[i][k].get_u() - 0.5 + left, corners[i][k].get_v() - 0.5 + top};
      uv[k] = d.corners[k];
      oP[k] = {object[i][k].get_oX(), object[i][k].get_oY(), object[i][k].get_oZ()};
    }
    // The homography's pose, refined on the shifted corners, and the planar ambiguity's other local
    // minimum, reached by refining from the tag's normal reflected about the line of sight. (ViSP's own
    // second solution, apriltag's orthogonal iteration, cost 2.7 ms per frame of 12 tags here.)
    vpHomogeneousMatrix cMo1;
    if (!detector.getPose(i, sizeOf(d.id), roi_cam, cMo1)) continue;
    auto finite = [](const Eigen::Isometry3d& T) { return T.matrix().allFinite(); };
    auto refine = [&](const Eigen::Isometry3d& start, double& err) {
      err = INFINITY;
      if (!finite(start)) return start;
      const Eigen::Isometry3d T = refinePose(oP, uv, intrinsics, start, &err);
      if (!finite(T) || !std::isfinite(err)) err = INFINITY;
      return T;
    };
    double ea = INFINITY, eb = INFINITY;
    const Eigen::Isometry3d a = refine(toEigen(cMo1), ea);
    Eigen::Isometry3d b = a;
    if (std::isfinite(ea)) {
      const Eigen::Vector3d n = a.linear().col(2), v = a.translation().normalized();
      const Eigen::Vector3d n2 = 2 * n.dot(v) * v - n;
      const Eigen::Vector3d axis = n.cross(n2);
      if (axis.norm() > 1e-6) {
        Eigen::Isometry3d flipped = a;
        flipped.linear() =
            Eigen::AngleAxisd(std::atan2(axis.norm(), n.dot(n2)), axis.normalized()).toRotationMatrix() *
            a.linear();
        b = refine(flipped, eb);
        // Back in the same minimum: there is no second solution.
        if (Eigen::AngleAxisd(a.linear() * b.linear().transpose()).angle() < 1e-3) eb = INFINITY;
      }
    }
    if (!std::isfinite(ea) && !std::isfinite(eb)) continue;
    bool pick_a = ea <= eb;
    const double ratio = std::max(ea, eb) / std::max(std::min(ea, eb), 1e-9);
    if (ratio < ambiguity_ratio && previous.count(d.id)) {
      const Eigen::Matrix3d& R = previous[d.id].linear();
      const double da = Eigen::AngleAxisd(a.linear() * R.transpose()).angle();
      const double db = Eigen::AngleAxisd(b.linear() * R.transpose()).angle();
      pick_a = da <= db;
      d.ambiguous = true;
    }
    d.cMo = pick_a ? a : b;
    d.reprojection_error_px = pick_a ? ea : eb;
    out.push_back(d);
  }
}

}  // namespace clearview
