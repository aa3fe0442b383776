#include "tracking/apriltag_detector.h"

#include "tracking/apriltag_family.h"
#include "tracking/pose_refinement.h"

#include <visp3/core/vpImage.h>

extern "C" {
#include <apriltag/apriltag.h>
}

#include <Eigen/LU>
#include <Eigen/SVD>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <stdexcept>

namespace clearview {
namespace {

/// min_white_black_diff = this times noiseSpan (clamped to 5..60). The span of 16 Gaussian samples is about
/// 3.5 sigma, so about 10 at sigma = 3, where a minimum of 30 was the smallest as fast as a clean image
/// (measured: 20 took 8.6 ms, 30 2.2 ms); 60 still keeps tags of 60 grey levels' contrast.
constexpr int kNoiseSpanFactor = 3;

/// The grey-level span of image noise: over 4x4 tiles (apriltag's threshold tiles; every other one), the
/// median of max - min. Flat surfaces fill most tiles, so edges hardly move the median.
int noiseSpan(const vpImage<unsigned char>& I) {
  const unsigned W = I.getWidth(), H = I.getHeight();
  std::array<long, 256> histogram{};
  long tiles = 0;
  for (unsigned y = 0; y + 4 <= H; y += 8)
    for (unsigned x = 0; x + 4 <= W; x += 8) {
      unsigned char lo = 255, hi = 0;
      for (unsigned r = y; r < y + 4; ++r)
        for (unsigned c = x; c < x + 4; ++c) {
          lo = std::min(lo, I[r][c]);
          hi = std::max(hi, I[r][c]);
        }
      ++histogram[hi - lo];
      ++tiles;
    }
  long below = 0;
  for (int span = 0; span < 256; ++span)
    if ((below += histogram[static_cast<size_t>(span)]) * 2 >= tiles) return span;
  return 0;
}

/// The pose of a square tag of side `size` (corners in ViSP's order, object frame z = 0) from its corners
/// in normalised image coordinates: the plane-to-image homography (DLT with h33 = 1) decomposed, its
/// rotation made orthonormal. A start for refinePose, not a final pose.
Eigen::Isometry3d squarePose(const std::array<Eigen::Vector2d, 4>& xy, double size) {
  const double h = size / 2;
  const Eigen::Vector2d X[4] = {{-h, -h}, {h, -h}, {h, h}, {-h, h}};
  Eigen::Matrix<double, 8, 8> A;
  Eigen::Matrix<double, 8, 1> b;
  for (int k = 0; k < 4; ++k) {
    const double x = xy[k].x(), y = xy[k].y(), U = X[k].x(), V = X[k].y();
    A.row(2 * k) << U, V, 1, 0, 0, 0, -x * U, -x * V;
    A.row(2 * k + 1) << 0, 0, 0, U, V, 1, -y * U, -y * V;
    b(2 * k) = x;
    b(2 * k + 1) = y;
  }
  const Eigen::Matrix<double, 8, 1> g = A.fullPivLu().solve(b);
  Eigen::Matrix3d H;
  H << g(0), g(1), g(2), g(3), g(4), g(5), g(6), g(7), 1.0;
  double scale = 2.0 / (H.col(0).norm() + H.col(1).norm());
  if (H(2, 2) * scale < 0) scale = -scale;  // the tag in front of the camera
  Eigen::Matrix3d R;
  R.col(0) = scale * H.col(0);
  R.col(1) = scale * H.col(1);
  R.col(2) = R.col(0).cross(R.col(1));
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = svd.matrixU() * D * svd.matrixV().transpose();
  T.translation() = scale * H.col(2);
  return T;
}

}  // namespace

/// Debian's libapriltag, called directly rather than through vpDetectorAprilTag: ViSP 3.5 does not expose
/// the quad threshold's minimum contrast (qtp.min_white_black_diff), and with image noise that one setting
/// decides the speed (measured on rendered frames at sigma = 3: 23 ms at apriltag's default of 5, 2.2 ms at
/// 30, with the same tags found).
struct AprilTagDetector::Impl {
  TagFamily family;
  apriltag_detector_t* detector = nullptr;
  CameraIntrinsics intrinsics;
  double default_size;
  std::map<int, double> sizes;
  std::map<int, Eigen::Isometry3d> previous;  ///< last pose per tag id
  std::vector<TagDetection> last;             ///< the last frame's tags (regions of interest)
  int frames_since_full = 0;
  int full_frames_left = 0;                  ///< whole-image searches still due after a tag went missing
  std::vector<unsigned char> region_pixels;  ///< a region's copy, kept between calls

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

  explicit Impl(const std::string& name) : family(name), detector(apriltag_detector_create()) {
    apriltag_detector_add_family(detector, family.get());
  }
  ~Impl() { apriltag_detector_destroy(detector); }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  /// Detects in the region r of `image`, appending to `out`.
  void detectIn(const vpImage<unsigned char>& image, const Roi& r, double ambiguity_ratio,
                std::vector<TagDetection>& out);

  double sizeOf(int id) const {
    const auto it = sizes.find(id);
    return it == sizes.end() ? default_size : it->second;
  }
};

AprilTagDetector::AprilTagDetector(const std::string& family, double default_size,
                                   const CameraIntrinsics& camera, std::map<int, double> sizes,
                                   double quad_decimate)
    : impl_(std::make_unique<Impl>(family)) {
  if (!(default_size > 0)) throw std::invalid_argument("tag size must be positive");
  if (!(quad_decimate >= 1.0)) throw std::invalid_argument("quad decimation must be >= 1");
  apriltag_detector_t* td = impl_->detector;
  td->quad_decimate = static_cast<float>(quad_decimate);
  td->quad_sigma = 0.0f;
  td->nthreads = 1;  // a second thread only adds overhead on 2 cores (measured)
  td->refine_edges = 1;
  td->decode_sharpening = 0.25;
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
  impl_->detector->quad_sigma = static_cast<float>(sigma);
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
  // A tile of the quad threshold counts as an edge only where its grey levels span more than noise does
  // (apriltag's default of 5 lets every noisy tile through: 10 times slower at sigma = 3, same tags).
  im.detector->qtp.min_white_black_diff = std::clamp(kNoiseSpanFactor * noiseSpan(image), 5, 60);
  if (full) {
    im.detectIn(image, {0, 0, W, H}, ambiguity_ratio, out);
    im.frames_since_full = 0;
  } else {
    for (const Impl::Roi& r : rois)
      im.detectIn(image, r, ambiguity_ratio, out);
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

void AprilTagDetector::Impl::detectIn(const vpImage<unsigned char>& image, const Roi& r,
                                      double ambiguity_ratio, std::vector<TagDetection>& out) {
  // A region is copied out, contiguous: apriltag copies images as height x stride bytes from their first
  // pixel (image_u8_copy, with quad_sigma > 0), which for a region viewed in place through the full
  // image's stride runs past the image's end (AddressSanitizer found it).
  unsigned char* pixels = const_cast<unsigned char*>(image.bitmap);
  const int W = static_cast<int>(image.getWidth());
  if (r.width() != W || r.height() != static_cast<int>(image.getHeight())) {
    region_pixels.resize(static_cast<size_t>(r.width()) * static_cast<size_t>(r.height()));
    for (int y = 0; y < r.height(); ++y)
      std::copy_n(image.bitmap + static_cast<size_t>(r.top + y) * W + r.left, r.width(),
                  region_pixels.data() + static_cast<size_t>(y) * r.width());
    pixels = region_pixels.data();
  }
  image_u8_t region{r.width(), r.height(), r.width(), pixels};
  zarray_t* found = apriltag_detector_detect(detector, &region);
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* det = nullptr;
    zarray_get(found, i, &det);
    TagDetection d;
    d.id = det->id;
    // The apriltag library puts pixel centres at half-integers, ViSP's camera model at integers: without
    // this shift every corner is half a pixel off (measured on rendered tags: +0.5 px in u and v, which on
    // a 30-pixel tag is a 1.7 % depth error). apriltag's corner order is the one of ViSP's tag points.
    const double h = sizeOf(d.id) / 2;
    const std::vector<Eigen::Vector3d> oP = {{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}};
    std::vector<Eigen::Vector2d> uv(4);
    std::array<Eigen::Vector2d, 4> xy;
    for (int k = 0; k < 4; ++k) {
      d.corners[k] = {det->p[k][0] - 0.5 + r.left, det->p[k][1] - 0.5 + r.top};
      uv[k] = d.corners[k];
      xy[k] = intrinsics.toNormalized(uv[k]);
    }
    // The homography's pose, refined on the shifted corners, and the planar ambiguity's other local
    // minimum, reached by refining from the tag's normal reflected about the line of sight. (ViSP's own
    // second solution, apriltag's orthogonal iteration, cost 2.7 ms per frame of 12 tags here.)
    auto finite = [](const Eigen::Isometry3d& T) { return T.matrix().allFinite(); };
    auto refine = [&](const Eigen::Isometry3d& start, double& err) {
      err = INFINITY;
      if (!finite(start)) return start;
      const Eigen::Isometry3d T = refinePose(oP, uv, intrinsics, start, &err);
      if (!finite(T) || !std::isfinite(err)) err = INFINITY;
      return T;
    };
    double ea = INFINITY, eb = INFINITY;
    const Eigen::Isometry3d a = refine(squarePose(xy, 2 * h), ea);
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
  apriltag_detections_destroy(found);
}

}  // namespace clearview
