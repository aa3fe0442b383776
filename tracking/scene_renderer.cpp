#include "tracking/scene_renderer.h"

#include "tracking/apriltag_family.h"
#include "tracking/visp_conversions.h"

#include <visp3/core/vpCameraParameters.h>
#include <visp3/core/vpImage.h>
#include <visp3/core/vpMatrix.h>
#include <visp3/core/vpPoint.h>
#include <visp3/robot/vpImageSimulator.h>

extern "C" {
#include <apriltag/apriltag.h>
}

#include <algorithm>
#include <array>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <exception>
#include <functional>
#include <list>
#include <map>
#include <mutex>
#include <random>
#include <stdexcept>
#include <thread>
#include <utility>

namespace clearview {
namespace {

/// A tag's bitmap (0 black, 1 white), total_width square, white border included.
struct Bitmap {
  int width = 0;
  std::vector<unsigned char> bits;
};

/// Separable Gaussian blur in place, single precision. Written here because vpImageFilter::gaussianBlur
/// goes through a vpImage<double> and took 30 ms per 640x480 frame on this machine (this: about 3 ms).
void blur(vpImage<unsigned char>& I, double sigma, std::vector<float>& tmp, std::vector<float>& kernel) {
  const int r = static_cast<int>(std::ceil(3 * sigma));
  kernel.resize(2 * r + 1);
  float sum = 0;
  for (int k = -r; k <= r; ++k)
    sum += kernel[k + r] = static_cast<float>(std::exp(-0.5 * k * k / (sigma * sigma)));
  for (float& k : kernel)
    k /= sum;
  const int w = static_cast<int>(I.getWidth()), h = static_cast<int>(I.getHeight());
  tmp.resize(static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y)  // rows into tmp, the borders clamped
    for (int x = 0; x < w; ++x) {
      float acc = 0;
      for (int k = -r; k <= r; ++k)
        acc += kernel[k + r] * I[y][std::clamp(x + k, 0, w - 1)];
      tmp[static_cast<size_t>(y) * w + x] = acc;
    }
  for (int y = 0; y < h; ++y)  // columns back into the image
    for (int x = 0; x < w; ++x) {
      float acc = 0;
      for (int k = -r; k <= r; ++k)
        acc += kernel[k + r] * tmp[static_cast<size_t>(std::clamp(y + k, 0, h - 1)) * w + x];
      I[y][x] = static_cast<unsigned char>(std::clamp(std::lround(acc), 0L, 255L));
    }
}

/// Engine::visp does not draw an object's face reaching nearer than this to the camera plane (m).
constexpr double kVispNearZ = 0.02;

/// One textured plane: the parallelogram X0 + a (X1 - X0) + b (X3 - X0), a, b in (0, 1) (X0 top-left, X1
/// top-right, X2 bottom-right, X3 bottom-left, in its object's frame), seen from the side where
/// (X1 - X0) x (X3 - X0) points away from the camera, its texture stretched over it with texel (r, c) at
/// a = c / (w - 1), b = r / (h - 1) and sampled bilinearly: vpImageSimulator's conventions, so that both
/// engines draw the same picture.
struct Plane {
  vpImage<unsigned char> texture;
  std::array<Eigen::Vector3d, 4> X;
  int object = -1;  ///< index in Impl::objects, -1: a world plane (the table)
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< unit (X1 - X0) x (X3 - X0), object frame
  double norm_u = 1.0, norm_v = 1.0;                  ///< |X1 - X0|, |X3 - X0|
  vpImageSimulator* visp = nullptr;                   ///< the reference engine's (Engine::visp only)
};

/// vpImage<unsigned char>::getValue(i, j)'s bilinear interpolation in 16-bit fixed point (ViSP 3.5,
/// vpImage.h), written out because the reference's checks and exceptions cost as much as the rest of a
/// pixel; the same arithmetic, so the same grey levels.
inline unsigned char sampleBilinear(const unsigned char* T, int64_t w, int64_t h, double i, double j) {
  const int64_t y = static_cast<int64_t>(i * 65536.0), x = static_cast<int64_t>(j * 65536.0);
  const int64_t rratio = y & 0xFFFF, cratio = x & 0xFFFF;
  const int64_t rfrac = 65536 - rratio, cfrac = 65536 - cratio;
  const int64_t y_ = y >> 16, x_ = x >> 16;
  const unsigned char* p = T + y_ * w + x_;
  if (y_ + 1 < h && x_ + 1 < w)
    return static_cast<unsigned char>(
        ((p[0] * rfrac + p[w] * rratio) * cfrac + (p[1] * rfrac + p[w + 1] * rratio) * cratio) >> 32);
  if (y_ + 1 < h) return static_cast<unsigned char>((p[0] * rfrac + p[w] * rratio) >> 16);
  if (x_ + 1 < w) return static_cast<unsigned char>((p[0] * cfrac + p[1] * cratio) >> 16);
  return p[0];
}

/// Rounded Gaussian noise by table: a grey level plus N(0, sigma) rounded is the grey level plus the
/// noise rounded, so only the rounded noise's distribution matters; it is tabulated over 2^14 equally
/// likely entries (each offset m takes round(2^14 Phi((m + 1/2) / sigma)) - round(2^14 Phi((m - 1/2) /
/// sigma)) of them) and drawn with 14 random bits. std::normal_distribution per pixel took 6-9 ms per
/// 640x480 frame; this under 1 ms (the table, 32 KB, stays in the first-level cache). The tails beyond
/// about 4 sigma are cut (probability 2^-14 each side).
class NoiseTable {
 public:
  static constexpr int kBits = 14;
  explicit NoiseTable(double sigma) : table_(size_t{1} << kBits) {
    const double n = static_cast<double>(table_.size());
    auto cdf = [&](double m) { return 0.5 * std::erfc(-(m / sigma) / std::sqrt(2.0)); };
    size_t k = 0;
    const int reach = static_cast<int>(std::ceil(8.0 * sigma)) + 1;
    for (int m = -reach; m <= reach && k < table_.size(); ++m) {
      const size_t end = std::min(table_.size(), static_cast<size_t>(std::llround(n * cdf(m + 0.5))));
      for (; k < end; ++k)
        table_[k] = static_cast<int16_t>(m);
    }
    for (; k < table_.size(); ++k)
      table_[k] = static_cast<int16_t>(reach);
  }
  /// Adds the noise to the n grey levels from p.
  void apply(unsigned char* p, size_t n, std::mt19937_64& rng) const {
    const int16_t* table = table_.data();
    constexpr uint64_t kMask = (uint64_t{1} << kBits) - 1;
    size_t i = 0;
    for (; i + 4 <= n; i += 4) {  // four draws of 16 bits from each 64
      const uint64_t bits = rng();
      for (size_t k = 0; k < 4; ++k)
        p[i + k] =
            static_cast<unsigned char>(std::clamp(p[i + k] + table[(bits >> (16 * k)) & kMask], 0, 255));
    }
    for (uint64_t bits = rng(); i < n; ++i, bits >>= 16)
      p[i] = static_cast<unsigned char>(std::clamp(p[i] + table[bits & kMask], 0, 255));
  }

 private:
  std::vector<int16_t> table_;
};

/// One thread that runs a job handed to it and says when it is done (SceneRenderer::Impl::worker).
class RowWorker {
 public:
  RowWorker() : thread_([this] { loop(); }) {}
  ~RowWorker() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_one();
    thread_.join();
  }
  /// Starts `job` on the worker (the previous one must have been waited for).
  void run(std::function<void()> job) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      job_ = std::move(job);
      busy_ = true;
    }
    wake_.notify_one();
  }
  /// Waits for the job; rethrows what it threw.
  void wait() {
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [this] { return !busy_; });
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
  }

 private:
  void loop() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait(lock, [this] { return stop_ || busy_; });
      if (stop_) return;
      std::function<void()> job = std::move(job_);
      lock.unlock();
      try {
        job();
      } catch (...) {
        lock.lock();
        error_ = std::current_exception();
        lock.unlock();
      }
      lock.lock();
      busy_ = false;
      done_.notify_one();
    }
  }
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  std::function<void()> job_;
  bool busy_ = false, stop_ = false;
  std::exception_ptr error_;
  std::thread thread_;  // last: started once the rest is built
};

}  // namespace

struct SceneRenderer::Impl {
  CameraIntrinsics intrinsics;
  vpCameraParameters cam;
  Config config;
  TagFamily family;
  std::map<int, Bitmap> bitmaps;
  /// Every plane, the table first.
  std::vector<Plane> planes;
  /// Engine::visp: one simulator per plane. A std::list because vpImageSimulator cannot be copied or
  /// moved safely (see addPlane).
  std::list<vpImageSimulator> simulators;
  vpMatrix zbuffer;          ///< Engine::visp's
  std::vector<float> depth;  ///< Engine::scanline's z-buffer, row-major, -1: empty
  struct Object {            // its faces are the planes whose `object` it is
    Eigen::Isometry3d wMo = Eigen::Isometry3d::Identity();
  };
  std::vector<const vpImageSimulator*> skipped;  ///< this frame's faces not drawn (Engine::visp)
  std::vector<Object> objects;
  std::mt19937 rng;  ///< Engine::visp's noise
  /// Engine::scanline's noise: one stream for each half of the image (the first and the second thread's,
  /// whatever the number of threads).
  std::array<std::mt19937_64, 2> noise_rng;
  std::unique_ptr<NoiseTable> noise;
  std::vector<float> blur_row, blur_kernel;  ///< blur scratch, kept between frames

  Impl(const CameraIntrinsics& c, const std::string& fam, const Config& cfg)
      : intrinsics(c), config(cfg), family(fam), rng(cfg.seed) {
    std::seed_seq first{cfg.seed, 0u}, second{cfg.seed, 1u};
    noise_rng[0].seed(first);
    noise_rng[1].seed(second);
    cam.initPersProjWithoutDistortion(c.px, c.py, c.u0, c.v0);
    if (cfg.noise_sigma > 0 && cfg.engine == Engine::scanline)
      noise = std::make_unique<NoiseTable>(cfg.noise_sigma);
  }

  /// Adds a plane with its texture (corners as Plane::X).
  void addPlane(vpImage<unsigned char> texture, const std::array<Eigen::Vector3d, 4>& X, int object) {
    Plane& p = planes.emplace_back();
    p.X = X;
    p.object = object;
    p.normal = (X[1] - X[0]).cross(X[3] - X[0]).normalized();
    p.norm_u = (X[1] - X[0]).norm();
    p.norm_v = (X[3] - X[0]).norm();
    if (config.engine == Engine::visp) {
      std::vector<vpPoint> corners(4);
      for (int k = 0; k < 4; ++k)
        corners[k].setWorldCoordinates(X[k].x(), X[k].y(), X[k].z());
      // Built in place: vpImageSimulator's copy constructor crashes in ViSP 3.5 (it projects points it
      // has not copied yet).
      vpImageSimulator& sim = simulators.emplace_back(vpImageSimulator::GRAY_SCALED);
      sim.init(texture, corners);
      sim.setInterpolationType(vpImageSimulator::BILINEAR_INTERPOLATION);
      p.visp = &sim;
    }
    p.texture = std::move(texture);
  }

  /// Draws the rows first_row, first_row + row_step, ... (the caller has cleared `depth`).
  void renderScanline(const Eigen::Isometry3d& cMw, vpImage<unsigned char>& image, int first_row,
                      int row_step);
  /// The scan-line engine's second thread, which draws the even rows while the caller draws the odd ones:
  /// in the simulator's loop the tracker waits for the frame being drawn, so the machine's second core is
  /// idle meanwhile. The rows are disjoint, each pixel is computed the same whichever thread draws it.
  std::unique_ptr<RowWorker> worker;
  void renderVisp(const Eigen::Isometry3d& cMw, vpImage<unsigned char>& image);

  const Bitmap& bitmap(int id) {
    auto it = bitmaps.find(id);
    if (it != bitmaps.end()) return it->second;
    if (id < 0 || static_cast<uint32_t>(id) >= family.get()->ncodes)
      throw std::invalid_argument("tag id " + std::to_string(id) + " is not in the family (0.." +
                                  std::to_string(family.get()->ncodes - 1) + ")");
    image_u8_t* im = apriltag_to_image(family.get(), id);
    Bitmap b;
    b.width = im->width;
    b.bits.resize(static_cast<size_t>(im->width) * im->height);
    for (int r = 0; r < im->height; ++r)
      for (int col = 0; col < im->width; ++col)
        b.bits[r * im->width + col] = im->buf[r * im->stride + col] > 127 ? 1 : 0;
    // Debian's libapriltag does not export image_u8_destroy; the image and its buffer are two calloc()
    // blocks (common/image_u8.c), released here the same way.
    std::free(im->buf);
    std::free(im);
    return bitmaps.emplace(id, std::move(b)).first->second;
  }

  /// A tag as a face's texture needs it: object to tag frame, its bitmap, the bitmap's full width (m).
  struct FaceTag {
    Eigen::Isometry3d tMo;
    const Bitmap* bitmap;
    double full;
  };
  std::vector<FaceTag> faceTags(const std::vector<SceneTag>& tags) {
    std::vector<FaceTag> out;
    for (const SceneTag& t : tags)
      out.push_back({t.oMt.inverse(), &bitmap(t.id),
                     t.size * family.get()->total_width / family.get()->width_at_border});
    return out;
  }

  /// Grey level of a face point p (object frame) on a face lit by `light` (0.55 + 0.45 n.l of plastic's
  /// 150): shaded plastic, or the tag's bitmap where a tag covers it. The tag's "size" is its black
  /// border; the bitmap's outer white ring extends beyond it (total_width / width_at_border).
  static double shade(const Eigen::Vector3d& p, double light, const std::vector<FaceTag>& tags) {
    for (const FaceTag& t : tags) {
      const Eigen::Vector3d q = t.tMo * p;
      if (std::abs(q.z()) > 1e-6) continue;
      const Bitmap& b = *t.bitmap;
      const double a = q.x() / t.full + 0.5, c = q.y() / t.full + 0.5;
      if (a < 0 || a >= 1 || c < 0 || c >= 1) continue;
      const int col = std::min(b.width - 1, static_cast<int>(a * b.width));
      const int row = std::min(b.width - 1, static_cast<int>((1.0 - c) * b.width));  // y is up in the bitmap
      return (b.bits[row * b.width + col] ? 235.0 : 25.0) * light;
    }
    return 150.0 * light;
  }

  /// The texel centred on p, spanning du and dv: the mean of shade() over a 5x5 grid of its footprint.
  /// Point samples would put every tag edge on the texel grid: up to half a texel off (0.25 mm, about
  /// 0.4 px at 35 cm), the same error every frame (measured: a steady 1.1 px on the goal's vertices
  /// whatever the image noise). With area means, the bilinear interpolation crosses the middle grey where
  /// the edge really is.
  static unsigned char texel(const Eigen::Vector3d& p, const Eigen::Vector3d& du, const Eigen::Vector3d& dv,
                             double light, const std::vector<FaceTag>& tags) {
    constexpr int kSamples = 5;
    if (tags.empty()) return static_cast<unsigned char>(std::lround(150.0 * light));  // the mean of equals
    double sum = 0;
    for (int i = 0; i < kSamples; ++i)
      for (int j = 0; j < kSamples; ++j)
        sum += shade(p + ((i + 0.5) / kSamples - 0.5) * du + ((j + 0.5) / kSamples - 0.5) * dv, light, tags);
    return static_cast<unsigned char>(std::lround(sum / (kSamples * kSamples)));
  }
};

SceneRenderer::SceneRenderer(const CameraIntrinsics& camera, const std::string& family, const Config& config)
    : impl_(std::make_unique<Impl>(camera, family, config)) {
  // The table: a plain grey plane with a faint 5 cm grid, so that it is visibly a surface but offers the tag
  // detector no quads.
  const Config& c = impl_->config;
  const double texel = 0.005;
  const int w = std::max(2, static_cast<int>((c.table_max.x() - c.table_min.x()) / texel));
  const int h = std::max(2, static_cast<int>((c.table_max.y() - c.table_min.y()) / texel));
  vpImage<unsigned char> tex(static_cast<unsigned>(h), static_cast<unsigned>(w), 120);
  for (int r = 0; r < h; ++r)
    for (int col = 0; col < w; ++col)
      if (col % 10 == 0 || r % 10 == 0) tex[r][col] = 112;
  const double z = c.table_height;
  // Texture corners: top-left, top-right, bottom-right, bottom-left.
  if (c.table)
    impl_->addPlane(std::move(tex),
                    {Eigen::Vector3d(c.table_max.x(), c.table_max.y(), z),
                     Eigen::Vector3d(c.table_max.x(), c.table_min.y(), z),
                     Eigen::Vector3d(c.table_min.x(), c.table_min.y(), z),
                     Eigen::Vector3d(c.table_min.x(), c.table_max.y(), z)},
                    -1);
}

SceneRenderer::SceneRenderer(const CameraIntrinsics& camera, const std::string& family)
    : SceneRenderer(camera, family, Config()) {}

SceneRenderer::~SceneRenderer() = default;

int SceneRenderer::addObject(const CaoModel& model, const std::vector<SceneTag>& tags) {
  Impl::Object object;
  const int index = static_cast<int>(impl_->objects.size());
  const double texel = impl_->config.texel;
  for (size_t f = 0; f < model.faces.size(); ++f) {
    const auto& idx = model.faces[f];
    if (idx.size() != 3 && idx.size() != 4)
      throw std::invalid_argument(model.file + ": face " + std::to_string(f) + " has " +
                                  std::to_string(idx.size()) +
                                  " vertices; the renderer draws triangles and quadrilaterals");
    // The plane X0 + a (X1 - X0) + b (X3 - X0) is drawn only from the side where (X1 - X0) x (X2 - X1)
    // points away from the camera: U x V must be the inward normal, whichever way the .cao face winds. A
    // triangle repeats its last vertex (and is drawn as the parallelogram on its first two edges: the
    // shipped models have none).
    const Eigen::Vector3d p0 = model.points[idx[0]], p1 = model.points[idx[1]], p2 = model.points[idx[2]];
    const Eigen::Vector3d p3 = idx.size() == 4 ? model.points[idx[3]] : p2;
    const bool ccw = (p1 - p0).cross(p3 - p0).dot(model.normals[f]) > 0;  // seen from outside
    const Eigen::Vector3d U = ccw ? p3 - p0 : p1 - p0, V = ccw ? p1 - p0 : p3 - p0;
    const int w = std::max(2, static_cast<int>(std::ceil(U.norm() / texel)));
    const int h = std::max(2, static_cast<int>(std::ceil(V.norm() / texel)));
    std::vector<SceneTag> on_face;
    for (const SceneTag& t : tags)
      if (t.face == static_cast<int>(f)) on_face.push_back(t);
    const std::vector<Impl::FaceTag> face_tags = impl_->faceTags(on_face);
    const double light =
        0.55 + 0.45 * std::max(0.0, model.normals[f].dot(Eigen::Vector3d(0.3, 0.2, 1.0).normalized()));
    vpImage<unsigned char> tex(static_cast<unsigned>(h), static_cast<unsigned>(w));
    // Texel (r, c) is sampled at X0 + c / (w - 1) U + r / (h - 1) V.
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c)
        tex[r][c] = Impl::texel(p0 + c / (w - 1.0) * U + r / (h - 1.0) * V, U / (w - 1.0), V / (h - 1.0),
                                light, face_tags);
    impl_->addPlane(std::move(tex), {p0, p0 + U, p0 + U + V, p0 + V}, index);
  }
  impl_->objects.push_back(std::move(object));
  return index;
}

void SceneRenderer::setPose(int object, const Eigen::Isometry3d& wMo) {
  impl_->objects.at(static_cast<size_t>(object)).wMo = wMo;
}

void SceneRenderer::render(const Eigen::Isometry3d& wMc, vpImage<unsigned char>& image) {
  Impl& im = *impl_;
  image.resize(static_cast<unsigned>(im.intrinsics.height), static_cast<unsigned>(im.intrinsics.width), 0);
  const Eigen::Isometry3d cMw = wMc.inverse();
  const bool blurred = im.config.blur_sigma_px > 0;
  if (im.config.engine == Engine::scanline) {
    im.depth.assign(image.getSize(), -1.0f);
    // The noise, on each half of the image from its own stream; here with the drawing unless a blur comes
    // between.
    const size_t half = image.getSize() / 2;
    auto noise = [&](int k) {
      if (im.noise)
        im.noise->apply(image.bitmap + k * half, k == 0 ? half : image.getSize() - half, im.noise_rng[k]);
    };
    if (im.config.threads > 1) {
      if (!im.worker) im.worker = std::make_unique<RowWorker>();
      im.worker->run([&] { im.renderScanline(cMw, image, 0, 2); });
      im.renderScanline(cMw, image, 1, 2);
      im.worker->wait();
      if (blurred) blur(image, im.config.blur_sigma_px, im.blur_row, im.blur_kernel);
      im.worker->run([&] { noise(0); });
      noise(1);
      im.worker->wait();
    } else {
      im.renderScanline(cMw, image, 0, 1);
      if (blurred) blur(image, im.config.blur_sigma_px, im.blur_row, im.blur_kernel);
      noise(0);
      noise(1);
    }
    return;
  }
  im.renderVisp(cMw, image);
  if (blurred) blur(image, im.config.blur_sigma_px, im.blur_row, im.blur_kernel);
  if (im.config.noise_sigma > 0) {
    std::normal_distribution<double> n(0.0, im.config.noise_sigma);
    for (unsigned i = 0; i < image.getSize(); ++i)
      image.bitmap[i] =
          static_cast<unsigned char>(std::clamp(std::lround(image.bitmap[i] + n(im.rng)), 0L, 255L));
  }
}

void SceneRenderer::Impl::renderScanline(const Eigen::Isometry3d& cMw, vpImage<unsigned char>& image,
                                         int first_row, int row_step) {
  const int w = static_cast<int>(image.getWidth()), h = static_cast<int>(image.getHeight());
  // Pixel (i, j) looks along r = (x, y, 1), x = (j - u0) / px, y = (i - v0) / py (vpPixelMeterConversion).
  const double inv_px = 1.0 / intrinsics.px, inv_py = 1.0 / intrinsics.py;
  const double u0 = intrinsics.u0, v0 = intrinsics.v0;
  for (const Plane& plane : planes) {
    const Eigen::Isometry3d cMo =
        plane.object < 0 ? cMw : cMw * objects[static_cast<size_t>(plane.object)].wMo;
    std::array<Eigen::Vector3d, 4> P;
    for (int k = 0; k < 4; ++k)
      P[k] = cMo * plane.X[k];
    // Seen from its front (vpImageSimulator::setCameraPosition's two tests).
    if (P[0].dot((P[1] - P[0]).cross(P[2] - P[1])) <= 0) continue;
    const Eigen::Vector3d n = cMo.linear() * plane.normal;
    const double distance = n.dot(P[1]);  // of the camera's centre from the plane
    if (distance < 0) continue;
    const Eigen::Vector3d U = P[1] - P[0], V = P[3] - P[0];
    const double nu2 = plane.norm_u * plane.norm_u, nv2 = plane.norm_v * plane.norm_v;
    const double inv_nu2 = 1.0 / nu2, inv_nv2 = 1.0 / nv2;
    const unsigned char* texels = plane.texture.bitmap;
    const int64_t tw = plane.texture.getWidth(), th = plane.texture.getHeight();
    const double pU = P[0].dot(U), pV = P[0].dot(V);
    // The ray meets the plane at z = distance / (n . r) > 0, at the point z r, whose face coordinates are
    // a = (z r - P0) . U / |U|^2 and b likewise with V. With n . r > 0, each of 0 < a, a < 1, 0 < b, b < 1
    // is the sign of a function linear in x along a row: the span of the row the face covers.
    int row_begin = 0, row_end = h, col_begin = 0, col_end = w;
    bool in_front = true;
    for (const Eigen::Vector3d& p : P)
      in_front = in_front && p.z() > 0;
    if (config.visp_region) {
      double nearest = INFINITY, top = INFINITY, bottom = -INFINITY, left = INFINITY, right = -INFINITY;
      for (const Eigen::Vector3d& p : P) {
        nearest = std::min(nearest, p.z());
        const double u = u0 + intrinsics.px * p.x() / p.z(), v = v0 + intrinsics.py * p.y() / p.z();
        top = std::min(top, v);
        bottom = std::max(bottom, v);
        left = std::min(left, u);
        right = std::max(right, u);
      }
      if (plane.object >= 0 && nearest < kVispNearZ) continue;  // the reference skips it
      auto clamp = [](double value, int size) { return std::clamp(value, 0.0, size - 1.0); };
      // The table reaching behind the camera is clipped by the reference, its region the clipped outline's:
      // here the whole image less its last row and column.
      row_begin = in_front ? static_cast<int>(clamp(top, h)) : 0;
      row_end = in_front ? static_cast<int>(clamp(bottom, h)) : h - 1;
      col_begin = in_front ? static_cast<int>(clamp(left, w)) : 0;
      col_end = in_front ? static_cast<int>(clamp(right, w)) : w - 1;
    } else {
      // The part in front of the camera (the quadrilateral clipped at z = kClipZ), projected: its bounding
      // box bounds the rows and columns to visit; nothing of it in the image, nothing to draw.
      constexpr double kClipZ = 1e-4;
      std::array<Eigen::Vector3d, 8> front;
      int count = 0;
      for (int k = 0; k < 4; ++k) {
        const Eigen::Vector3d &p = P[k], &q = P[(k + 1) % 4];
        if (p.z() >= kClipZ) front[count++] = p;
        if ((p.z() >= kClipZ) != (q.z() >= kClipZ))
          front[count++] = p + (kClipZ - p.z()) / (q.z() - p.z()) * (q - p);
      }
      if (count == 0) continue;
      double top = INFINITY, bottom = -INFINITY, left = INFINITY, right = -INFINITY;
      for (int k = 0; k < count; ++k) {
        const double u = u0 + intrinsics.px * front[k].x() / front[k].z();
        const double v = v0 + intrinsics.py * front[k].y() / front[k].z();
        top = std::min(top, v);
        bottom = std::max(bottom, v);
        left = std::min(left, u);
        right = std::max(right, u);
      }
      if (bottom < -1 || top > h || right < -1 || left > w) continue;
      row_begin = std::max(0, static_cast<int>(std::floor(top)) - 1);
      row_end = std::min(h, static_cast<int>(std::ceil(bottom)) + 2);
      col_begin = std::max(0, static_cast<int>(std::floor(left)) - 1);
      col_end = std::min(w, static_cast<int>(std::ceil(right)) + 2);
    }
    // The first of this thread's rows at or after row_begin.
    row_begin += ((first_row - row_begin) % row_step + row_step) % row_step;
    for (int i = row_begin; i < row_end; i += row_step) {
      const double y = (i - v0) * inv_py;
      double lo = -1e9, hi = 1e9;  // the span in x
      bool empty = false;
      auto keep = [&](double slope, double offset) {  // slope x + offset > 0
        if (slope > 0)
          lo = std::max(lo, -offset / slope);
        else if (slope < 0)
          hi = std::min(hi, -offset / slope);
        else if (!(offset > 0))
          empty = true;
      };
      const double nD = n.y() * y + n.z();  // n . r = n.x x + nD
      const double rU = U.y() * y + U.z(), rV = V.y() * y + V.z();
      keep(n.x(), nD);
      keep(distance * U.x() - pU * n.x(), distance * rU - pU * nD);
      keep((pU + nu2) * n.x() - distance * U.x(), (pU + nu2) * nD - distance * rU);
      keep(distance * V.x() - pV * n.x(), distance * rV - pV * nD);
      keep((pV + nv2) * n.x() - distance * V.x(), (pV + nv2) * nD - distance * rV);
      if (empty || !(lo < hi)) continue;
      // A pixel of margin each side: the span's ends are rounded; each pixel is tested exactly below.
      const int j_begin = std::max(col_begin, static_cast<int>(std::floor(u0 + intrinsics.px * lo)) - 1);
      const int j_end = std::min(col_end, static_cast<int>(std::ceil(u0 + intrinsics.px * hi)) + 2);
      unsigned char* out = image.bitmap + static_cast<size_t>(i) * w;
      float* zrow = depth.data() + static_cast<size_t>(i) * w;
      // Per pixel one division: z = distance / (n . r), a = (z (r . U) - P0 . U) / |U|^2 (the reference's
      // quantities grouped otherwise, which could round otherwise: the test finds the same pictures).
      const double nx = n.x(), Ux = U.x(), Vx = V.x();
      const double sa = tw - 1.0, sb = th - 1.0;
      // In blocks: first the arithmetic of every pixel (branch-free, which the compiler vectorises), then
      // the tests and the texture reads.
      constexpr int kBlock = 64;
      alignas(64) double zs[kBlock], as[kBlock], bs[kBlock];
      for (int j0 = j_begin; j0 < j_end; j0 += kBlock) {
        const int m = std::min(kBlock, j_end - j0);
        for (int k = 0; k < m; ++k) {
          const double x = (j0 + k - u0) * inv_px;
          const double z = distance / (nx * x + nD);
          zs[k] = z;
          as[k] = (z * (Ux * x + rU) - pU) * inv_nu2;
          bs[k] = (z * (Vx * x + rV) - pV) * inv_nv2;
        }
        for (int k = 0; k < m; ++k) {
          const double z = zs[k], a = as[k], b = bs[k];
          if (!(z > 0) || !(a > 0 && b > 0 && a < 1 && b < 1)) continue;
          const int j = j0 + k;
          const float zf = static_cast<float>(z), zb = zrow[j];
          if (zf < zb || zb < 0) {
            out[j] = sampleBilinear(texels, tw, th, b * sb, a * sa);
            zrow[j] = zf;
          }
        }
      }
    }
  }
}

void SceneRenderer::Impl::renderVisp(const Eigen::Isometry3d& cMw, vpImage<unsigned char>& image) {
  // A face reaching to within kNearZ of the camera plane is not drawn: ViSP 3.5's vpImageSimulator prints
  // "Empty triangle" and may crash on a face that crosses it (a tool-arm link box around the camera when
  // the arms touch). The table, whose far corners may well lie behind the camera, is clipped by ViSP.
  constexpr double kNearZ = kVispNearZ;
  skipped.clear();
  for (const Plane& plane : planes) {
    const Eigen::Isometry3d cMo =
        plane.object < 0 ? cMw : cMw * objects[static_cast<size_t>(plane.object)].wMo;
    bool near = false;
    for (const Eigen::Vector3d& X : plane.X)
      near = near || (plane.object >= 0 && (cMo * X).z() < kNearZ);
    if (near)
      skipped.push_back(plane.visp);
    else
      plane.visp->setCameraPosition(toVisp(cMo));
  }
  // One plane at a time into a shared z-buffer (-1: empty). ViSP 3.5's list overload of getImage reads
  // uninitialised pointers when a plane faces away from the camera, and paints empty pixels white.
  zbuffer.resize(image.getHeight(), image.getWidth(), false);
  zbuffer = -1.0;
  for (const Plane& plane : planes)
    if (std::find(skipped.begin(), skipped.end(), plane.visp) == skipped.end())
      plane.visp->getImage(image, cam, zbuffer);
}

}  // namespace clearview
