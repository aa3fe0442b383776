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
#include <cstdlib>
#include <list>
#include <map>
#include <random>
#include <stdexcept>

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

}  // namespace

struct SceneRenderer::Impl {
  CameraIntrinsics intrinsics;
  vpCameraParameters cam;
  Config config;
  TagFamily family;
  std::map<int, Bitmap> bitmaps;
  /// Every plane, the table first; objects keep iterators to their faces. A std::list because
  /// vpImageSimulator cannot be copied or moved safely (see addObject).
  std::list<vpImageSimulator> planes;
  vpMatrix zbuffer;
  struct Object {
    std::vector<std::list<vpImageSimulator>::iterator> faces;
    std::vector<std::array<Eigen::Vector3d, 4>> corners;  ///< of each face, object frame
    Eigen::Isometry3d wMo = Eigen::Isometry3d::Identity();
  };
  std::vector<const vpImageSimulator*> skipped;  ///< this frame's faces not drawn (render)
  std::vector<Object> objects;
  std::mt19937 rng;
  std::vector<float> blur_row, blur_kernel;  ///< blur scratch, kept between frames

  Impl(const CameraIntrinsics& c, const std::string& fam, const Config& cfg)
      : intrinsics(c), config(cfg), family(fam), rng(cfg.seed) {
    cam.initPersProjWithoutDistortion(c.px, c.py, c.u0, c.v0);
  }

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

  /// Grey level of a face point p (object frame) on a face with outward normal n: shaded plastic, or the
  /// tag's bitmap where a tag covers it. The tag's "size" is its black border; the bitmap's outer white
  /// ring extends beyond it (total_width / width_at_border).
  double shade(const Eigen::Vector3d& p, const Eigen::Vector3d& n, const std::vector<SceneTag>& tags) {
    const Eigen::Vector3d light = Eigen::Vector3d(0.3, 0.2, 1.0).normalized();
    const double lambert = std::max(0.0, n.dot(light));
    const double k = 0.55 + 0.45 * lambert;
    for (const SceneTag& t : tags) {
      const Eigen::Vector3d q = t.oMt.inverse() * p;
      if (std::abs(q.z()) > 1e-6) continue;
      const Bitmap& b = bitmap(t.id);
      const double full = t.size * family.get()->total_width / family.get()->width_at_border;
      const double a = q.x() / full + 0.5, c = q.y() / full + 0.5;
      if (a < 0 || a >= 1 || c < 0 || c >= 1) continue;
      const int col = std::min(b.width - 1, static_cast<int>(a * b.width));
      const int row = std::min(b.width - 1, static_cast<int>((1.0 - c) * b.width));  // y is up in the bitmap
      return (b.bits[row * b.width + col] ? 235.0 : 25.0) * k;
    }
    return 150.0 * k;
  }

  /// The texel centred on p, spanning du and dv: the mean of shade() over a 5x5 grid of its footprint.
  /// Point samples would put every tag edge on the texel grid: up to half a texel off (0.25 mm, about
  /// 0.4 px at 35 cm), the same error every frame (measured: a steady 1.1 px on the goal's vertices
  /// whatever the image noise). With area means, the bilinear interpolation crosses the middle grey where
  /// the edge really is.
  unsigned char texel(const Eigen::Vector3d& p, const Eigen::Vector3d& du, const Eigen::Vector3d& dv,
                      const Eigen::Vector3d& n, const std::vector<SceneTag>& tags) {
    constexpr int kSamples = 5;
    double sum = 0;
    for (int i = 0; i < kSamples; ++i)
      for (int j = 0; j < kSamples; ++j)
        sum += shade(p + ((i + 0.5) / kSamples - 0.5) * du + ((j + 0.5) / kSamples - 0.5) * dv, n, tags);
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
  std::vector<vpPoint> X(4);
  const double z = c.table_height;
  // Texture corners: top-left, top-right, bottom-right, bottom-left.
  X[0].setWorldCoordinates(c.table_max.x(), c.table_max.y(), z);
  X[1].setWorldCoordinates(c.table_max.x(), c.table_min.y(), z);
  X[2].setWorldCoordinates(c.table_min.x(), c.table_min.y(), z);
  X[3].setWorldCoordinates(c.table_min.x(), c.table_max.y(), z);
  if (c.table) {
    // Built in place: vpImageSimulator's copy constructor crashes in ViSP 3.5 (it projects points it has
    // not copied yet).
    vpImageSimulator& table = impl_->planes.emplace_back(vpImageSimulator::GRAY_SCALED);
    table.init(tex, X);
    table.setInterpolationType(vpImageSimulator::BILINEAR_INTERPOLATION);
  }
}

SceneRenderer::SceneRenderer(const CameraIntrinsics& camera, const std::string& family)
    : SceneRenderer(camera, family, Config()) {}

SceneRenderer::~SceneRenderer() = default;

int SceneRenderer::addObject(const CaoModel& model, const std::vector<SceneTag>& tags) {
  Impl::Object object;
  const double texel = impl_->config.texel;
  for (size_t f = 0; f < model.faces.size(); ++f) {
    const auto& idx = model.faces[f];
    if (idx.size() != 3 && idx.size() != 4)
      throw std::invalid_argument(model.file + ": face " + std::to_string(f) + " has " +
                                  std::to_string(idx.size()) +
                                  " vertices; the renderer draws triangles and quadrilaterals");
    // vpImageSimulator maps the texture onto the parallelogram X0 + a (X1 - X0) + b (X3 - X0) (X0 top-left,
    // X1 top-right, X3 bottom-left) and draws it only from the side where (X1 - X0) x (X2 - X1) points away
    // from the camera: U x V must be the inward normal, whichever way the .cao face winds. A triangle
    // repeats its last vertex.
    const Eigen::Vector3d p0 = model.points[idx[0]], p1 = model.points[idx[1]], p2 = model.points[idx[2]];
    const Eigen::Vector3d p3 = idx.size() == 4 ? model.points[idx[3]] : p2;
    const bool ccw = (p1 - p0).cross(p3 - p0).dot(model.normals[f]) > 0;  // seen from outside
    const Eigen::Vector3d U = ccw ? p3 - p0 : p1 - p0, V = ccw ? p1 - p0 : p3 - p0;
    const int w = std::max(2, static_cast<int>(std::ceil(U.norm() / texel)));
    const int h = std::max(2, static_cast<int>(std::ceil(V.norm() / texel)));
    std::vector<SceneTag> on_face;
    for (const SceneTag& t : tags)
      if (t.face == static_cast<int>(f)) on_face.push_back(t);
    vpImage<unsigned char> tex(static_cast<unsigned>(h), static_cast<unsigned>(w));
    // vpImageSimulator samples texel (r, c) at X0 + c / (w - 1) U + r / (h - 1) V.
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c)
        tex[r][c] = impl_->texel(p0 + c / (w - 1.0) * U + r / (h - 1.0) * V, U / (w - 1.0), V / (h - 1.0),
                                 model.normals[f], on_face);
    std::vector<vpPoint> X(4);
    const Eigen::Vector3d corner[4] = {p0, p0 + U, p0 + U + V, p0 + V};
    for (int k = 0; k < 4; ++k)
      X[k].setWorldCoordinates(corner[k].x(), corner[k].y(), corner[k].z());
    const auto face = impl_->planes.emplace(impl_->planes.end(), vpImageSimulator::GRAY_SCALED);
    face->init(tex, X);
    face->setInterpolationType(vpImageSimulator::BILINEAR_INTERPOLATION);
    object.faces.push_back(face);
    object.corners.push_back({corner[0], corner[1], corner[2], corner[3]});
  }
  impl_->objects.push_back(std::move(object));
  return static_cast<int>(impl_->objects.size()) - 1;
}

void SceneRenderer::setPose(int object, const Eigen::Isometry3d& wMo) {
  impl_->objects.at(static_cast<size_t>(object)).wMo = wMo;
}

void SceneRenderer::render(const Eigen::Isometry3d& wMc, vpImage<unsigned char>& image) {
  Impl& im = *impl_;
  image.resize(static_cast<unsigned>(im.intrinsics.height), static_cast<unsigned>(im.intrinsics.width), 0);
  const Eigen::Isometry3d cMw = wMc.inverse();
  if (im.config.table) im.planes.front().setCameraPosition(toVisp(cMw));
  // A face reaching to within kNearZ of the camera plane is not drawn: ViSP 3.5's vpImageSimulator prints
  // "Empty triangle" and may crash on a face that crosses it (a tool-arm link box around the camera when
  // the arms touch). Such a face would fill the view; the picture is wrong there, and the run says so in
  // summary.json's camera_link_contact_ticks.
  constexpr double kNearZ = 0.02;
  im.skipped.clear();
  for (Impl::Object& o : im.objects) {
    const Eigen::Isometry3d cMo_e = cMw * o.wMo;
    const vpHomogeneousMatrix cMo = toVisp(cMo_e);
    for (size_t i = 0; i < o.faces.size(); ++i) {
      bool near = false;
      for (const Eigen::Vector3d& X : o.corners[i])
        near = near || (cMo_e * X).z() < kNearZ;
      if (near)
        im.skipped.push_back(&*o.faces[i]);
      else
        o.faces[i]->setCameraPosition(cMo);
    }
  }
  // One plane at a time into a shared z-buffer (-1: empty). ViSP 3.5's list overload of getImage reads
  // uninitialised pointers when a plane faces away from the camera, and paints empty pixels white.
  im.zbuffer.resize(image.getHeight(), image.getWidth(), false);
  im.zbuffer = -1.0;
  for (vpImageSimulator& plane : im.planes)
    if (std::find(im.skipped.begin(), im.skipped.end(), &plane) == im.skipped.end())
      plane.getImage(image, im.cam, im.zbuffer);
  if (im.config.blur_sigma_px > 0) blur(image, im.config.blur_sigma_px, im.blur_row, im.blur_kernel);
  if (im.config.noise_sigma > 0) {
    std::normal_distribution<double> n(0.0, im.config.noise_sigma);
    for (unsigned i = 0; i < image.getSize(); ++i)
      image.bitmap[i] =
          static_cast<unsigned char>(std::clamp(std::lround(image.bitmap[i] + n(im.rng)), 0L, 255L));
  }
}

}  // namespace clearview
