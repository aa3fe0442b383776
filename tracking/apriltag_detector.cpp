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

/// min_white_black_diff = this times imageNoiseSpan (clamped to 5..60). The span of 16 Gaussian samples is
/// about 3.5 sigma, so about 10 at sigma = 3, where a minimum of 30 was the smallest as fast as a clean image
/// (measured: 20 took 8.6 ms, 30 2.2 ms); 60 still keeps tags of 60 grey levels' contrast.
constexpr int kNoiseSpanFactor = 3;

}  // namespace

int imageNoiseSpan(const vpImage<unsigned char>& I) {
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
      if (lo == 0 || hi == 255) continue;
      ++histogram[hi - lo];
      ++tiles;
    }
  long below = 0;
  for (int span = 0; span < 256; ++span)
    if ((below += histogram[static_cast<size_t>(span)]) * 2 >= tiles) return span;
  return 0;
}

namespace {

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

/// Grey level at (x, y) (pixel centres at integers, ViSP's convention), bilinear; false outside the image.
inline bool sample(const vpImage<unsigned char>& I, double x, double y, double& value) {
  if (!(x >= 0 && y >= 0 && x < I.getWidth() - 1.0 && y < I.getHeight() - 1.0)) return false;
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double fx = x - x0, fy = y - y0;
  const unsigned char* r0 = I.bitmap + static_cast<std::ptrdiff_t>(y0) * I.getWidth() + x0;
  const unsigned char* r1 = r0 + I.getWidth();
  value = (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
  return true;
}

/// Re-fits a tag's four sides on the full-resolution image and intersects them (corners in ViSP's order and
/// pixel convention; the dark border inside the sides unless `reversed_border`). The estimator is
/// libapriltag's own edge refinement (refine_edges, static in the library, so written here): at points along
/// each side, away from the corners, the grey-level rise across it (samples 1 px either side) is weighted by
/// its square and averaged over offsets within `range` px at quarter-pixel steps; a line through those edge
/// points (total least squares), and the lines' intersections, searched within the range libapriltag uses at
/// decimation 1 (2 px) whatever the decimation the quad was found at. The samples are bilinear here where
/// libapriltag takes the pixel whose centre is below and left of the point (on rendered frames with exact
/// corners, AprilTag.RefinedEdgesBringTheDecimatedSearchsCornersToTheRenderedTruth: a median error of 0.065
/// px from a decimation-2 quad, against 0.099 px for libapriltag's refinement of it and 0.103 px at its
/// decimation 1). False (corners untouched) when a side finds no edge or a corner would move by more than 2
/// px (`bench track`: 0.4-1.4 % of the rendered tags, seen at grazing angles; none on the recorded sheet).
bool refineTagEdges(const vpImage<unsigned char>& image, bool reversed_border,
                    std::array<Eigen::Vector2d, 4>& corners, double range = 2.0) {
  const Eigen::Vector2d centre = 0.25 * (corners[0] + corners[1] + corners[2] + corners[3]);
  std::array<Eigen::Vector3d, 4> lines;  // n . p = c, n unit
  for (size_t e = 0; e < 4; ++e) {
    const Eigen::Vector2d a = corners[e], b = corners[(e + 1) % 4];
    const double length = (b - a).norm();
    if (!(length > 4)) return false;
    Eigen::Vector2d n((b - a).y() / length, -(b - a).x() / length);
    // From the dark side to the light one: outward, or inward for a family whose border is light.
    if ((n.dot(0.5 * (a + b) - centre) < 0) != reversed_border) n = -n;
    const int samples = std::max(16, static_cast<int>(length / 8));
    double Mx = 0, My = 0, Mxx = 0, Mxy = 0, Myy = 0, N = 0;
    for (int s = 0; s < samples; ++s) {
      const double alpha = (1.0 + s) / (samples + 1);
      const Eigen::Vector2d p = alpha * a + (1 - alpha) * b;
      double sum = 0, weight = 0;
      for (double o = -range; o <= range; o += 0.25) {
        double dark, light;
        if (!sample(image, p.x() + (o - 1) * n.x(), p.y() + (o - 1) * n.y(), dark) ||
            !sample(image, p.x() + (o + 1) * n.x(), p.y() + (o + 1) * n.y(), light) || light < dark)
          continue;
        const double w = (light - dark) * (light - dark);
        sum += w * o;
        weight += w;
      }
      if (weight == 0) continue;
      const Eigen::Vector2d q = p + n * (sum / weight);
      Mx += q.x();
      My += q.y();
      Mxx += q.x() * q.x();
      Mxy += q.x() * q.y();
      Myy += q.y() * q.y();
      N += 1;
    }
    if (N < 2) return false;
    const double mx = Mx / N, my = My / N;
    const double cxx = Mxx / N - mx * mx, cxy = Mxy / N - mx * my, cyy = Myy / N - my * my;
    // The line's normal: the points' covariance's eigenvector of the smaller eigenvalue.
    const double theta = 0.5 * std::atan2(-2 * cxy, cyy - cxx);
    lines[e] = {std::cos(theta), std::sin(theta), std::cos(theta) * mx + std::sin(theta) * my};
  }
  std::array<Eigen::Vector2d, 4> refined;
  for (size_t k = 0; k < 4; ++k) {
    const Eigen::Vector3d &l1 = lines[(k + 3) % 4], &l2 = lines[k];  // corner k: sides k-1 and k
    const double det = l1.x() * l2.y() - l1.y() * l2.x();
    if (std::abs(det) < 1e-9) return false;
    refined[k] = {(l1.z() * l2.y() - l2.z() * l1.y()) / det, (l1.x() * l2.z() - l2.x() * l1.z()) / det};
    if (!((refined[k] - corners[k]).norm() <= 2.0)) return false;
  }
  corners = refined;
  return true;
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
  std::map<int, Eigen::Vector2d> motion;      ///< per tag id, its centre's motion in px into the last frame
  bool refine_edges = false;                  ///< setRefineEdges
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

  /// Detects in the region r of `image`, appending ids and corners to `out`.
  void detectIn(const vpImage<unsigned char>& image, const Roi& r, std::vector<TagDetection>& out);
  /// The pose of d from its corners (planar ambiguity resolved); false when no pose is finite.
  bool estimatePose(TagDetection& d, double ambiguity_ratio);
  /// Pixel regions around `tags`, grown by `fraction` of a tag's extent (at least `at_least` px) each way,
  /// overlapping ones merged. With `predicted`, each is first moved by its tag's `motion` (if known), and
  /// its top-left corner put on libapriltag's 4 px threshold tiles and its size made whole tiles, so that a
  /// region sees the tiles the whole image does: its tags' corners are the whole-image search's.
  static std::vector<Roi> regionsAround(const std::vector<TagDetection>& tags,
                                        const std::map<int, Eigen::Vector2d>& motion, bool predicted,
                                        double fraction, double at_least, int W, int H);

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
  td->nthreads = 1;  // setThreads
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

void AprilTagDetector::setRefineEdges(bool on) {
  impl_->refine_edges = on;
}

void AprilTagDetector::setThreads(int threads) {
  if (threads < 1 || threads > 64) throw std::invalid_argument("detector threads must be 1..64");
  impl_->detector->nthreads = threads;
}

void AprilTagDetector::setQuadSigma(double sigma) {
  if (!(sigma >= 0.0)) throw std::invalid_argument("quad sigma must be >= 0");
  impl_->detector->quad_sigma = static_cast<float>(sigma);
}

std::vector<AprilTagDetector::Impl::Roi> AprilTagDetector::Impl::regionsAround(
    const std::vector<TagDetection>& tags, const std::map<int, Eigen::Vector2d>& motion, bool predicted,
    double fraction, double at_least, int W, int H) {
  constexpr int kTile = 4;  // apriltag_quad_thresh.c's threshold tile
  std::vector<Roi> rois;
  for (const TagDetection& d : tags) {
    double u0 = W, v0 = H, u1 = 0, v1 = 0;
    for (const auto& c : d.corners) {
      u0 = std::min(u0, c.x());
      v0 = std::min(v0, c.y());
      u1 = std::max(u1, c.x());
      v1 = std::max(v1, c.y());
    }
    const double grow = std::max(at_least, fraction * std::max(u1 - u0, v1 - v0));
    if (!predicted) {
      rois.push_back({std::max(0, static_cast<int>(u0 - grow)), std::max(0, static_cast<int>(v0 - grow)),
                      std::min(W, static_cast<int>(u1 + grow) + 1),
                      std::min(H, static_cast<int>(v1 + grow) + 1)});
      continue;
    }
    const auto m = motion.find(d.id);
    const Eigen::Vector2d shift = m == motion.end() ? Eigen::Vector2d::Zero() : m->second;
    const double left = std::clamp(u0 + shift.x() - grow, 0.0, static_cast<double>(W));
    const double top = std::clamp(v0 + shift.y() - grow, 0.0, static_cast<double>(H));
    const double right = std::clamp(u1 + shift.x() + grow + 1, 0.0, static_cast<double>(W));
    const double bottom = std::clamp(v1 + shift.y() + grow + 1, 0.0, static_cast<double>(H));
    Roi r{static_cast<int>(left) / kTile * kTile, static_cast<int>(top) / kTile * kTile, 0, 0};
    r.right = std::min(W, r.left + (static_cast<int>(std::ceil(right)) - r.left + kTile - 1) / kTile * kTile);
    r.bottom = std::min(H, r.top + (static_cast<int>(std::ceil(bottom)) - r.top + kTile - 1) / kTile * kTile);
    if (r.width() > 0 && r.height() > 0) rois.push_back(r);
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
  return rois;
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
    rois = Impl::regionsAround(im.last, im.motion, predicted_regions, predicted_regions ? 0.25 : 0.5, 16.0, W,
                               H);
    long area = 0;
    for (const Impl::Roi& r : rois)
      area += static_cast<long>(r.width()) * r.height();
    // Nearly the whole image: one pass is cheaper.
    full = area > 0.6 * W * H;
  }
  // A tile of the quad threshold counts as an edge only where its grey levels span more than noise does
  // (apriltag's default of 5 lets every noisy tile through: 10 times slower at sigma = 3, same tags).
  im.detector->qtp.min_white_black_diff = std::clamp(kNoiseSpanFactor * imageNoiseSpan(image), 5, 60);
  std::vector<TagDetection> found;
  if (full) {
    im.detectIn(image, {0, 0, W, H}, found);
    im.frames_since_full = 0;
  } else {
    for (const Impl::Roi& r : rois)
      im.detectIn(image, r, found);
    ++im.frames_since_full;
  }
  for (TagDetection& d : found) {
    if (im.refine_edges) refineTagEdges(image, im.family.get()->reversed_border, d.corners);
    if (im.estimatePose(d, ambiguity_ratio)) out.push_back(d);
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
  // Each tag's motion into this frame, carried on to place its region in the next one (none for a tag
  // not seen in the last frame). Only the predicted regions use it.
  im.motion.clear();
  if (predicted_regions) {
    auto centre = [](const TagDetection& d) {
      return 0.25 * (d.corners[0] + d.corners[1] + d.corners[2] + d.corners[3]);
    };
    for (const TagDetection& d : out) {
      const auto before =
          std::find_if(im.last.begin(), im.last.end(), [&](const TagDetection& l) { return l.id == d.id; });
      if (before != im.last.end()) im.motion[d.id] = centre(d) - centre(*before);
    }
  }
  for (const TagDetection& d : out)
    im.previous[d.id] = d.cMo;
  im.last = out;
  return out;
}

void AprilTagDetector::Impl::detectIn(const vpImage<unsigned char>& image, const Roi& r,
                                      std::vector<TagDetection>& out) {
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
    for (int k = 0; k < 4; ++k)
      d.corners[k] = {det->p[k][0] - 0.5 + r.left, det->p[k][1] - 0.5 + r.top};
    out.push_back(d);
  }
  apriltag_detections_destroy(found);
}

bool AprilTagDetector::Impl::estimatePose(TagDetection& d, double ambiguity_ratio) {
  const double h = sizeOf(d.id) / 2;
  const std::vector<Eigen::Vector3d> oP = {{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}};
  std::vector<Eigen::Vector2d> uv(4);
  std::array<Eigen::Vector2d, 4> xy;
  for (int k = 0; k < 4; ++k) {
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
  if (!std::isfinite(ea) && !std::isfinite(eb)) return false;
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
  return true;
}

}  // namespace clearview
