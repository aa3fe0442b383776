#include "app/bench_track.h"

#include "app/camera_calibration.h"
#include "app/commands.h"
#include "app/scenario.h"
#include "core/data_directory.h"
#include "core/statistics.h"
#include "tracking/apriltag_detector.h"
#include "tracking/scene.h"
#include "tracking/scene_renderer.h"
#include "tracking/visp_conversions.h"

#include <visp3/core/vpImage.h>
#include <visp3/detection/vpDetectorAprilTag.h>
#include <visp3/io/vpImageIo.h>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/apriltag_pose.h>
#include <apriltag/tag36h11.h>
}

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <stdexcept>

namespace clearview::app {
namespace {

namespace fs = std::filesystem;

/// One tag as a contender reports it: corners in ViSP's pixel convention (centres at integers) as far as the
/// contender keeps it, and the tag's pose in the camera frame.
struct Found {
  int id = -1;
  std::array<Eigen::Vector2d, 4> corners;
  Eigen::Isometry3d cMo = Eigen::Isometry3d::Identity();
};

/// A detector under test: a name, and what it finds in a frame (detection and pose, all timed).
struct Contender {
  std::string name, key;
  std::function<std::vector<Found>(const vpImage<unsigned char>&)> detect;
};

/// libapriltag with its own defaults (apriltag_detector_create: quad decimation 2, one thread, no blur,
/// edge refinement on) and its own pose (estimate_tag_pose), as an application using the library alone
/// would run it. Its corners are moved to ViSP's pixel convention for the comparison only.
struct LibApriltagDefaults {
  apriltag_detector_t* detector = apriltag_detector_create();
  apriltag_family_t* family = tag36h11_create();
  CameraIntrinsics cam;
  std::map<int, double> sizes;
  double default_size;
  LibApriltagDefaults(const CameraIntrinsics& c, std::map<int, double> s, double d)
      : cam(c), sizes(std::move(s)), default_size(d) {
    apriltag_detector_add_family(detector, family);
  }
  ~LibApriltagDefaults() {
    apriltag_detector_destroy(detector);
    tag36h11_destroy(family);
  }
  LibApriltagDefaults(const LibApriltagDefaults&) = delete;
  LibApriltagDefaults& operator=(const LibApriltagDefaults&) = delete;

  std::vector<Found> operator()(const vpImage<unsigned char>& I) {
    image_u8_t im{static_cast<int32_t>(I.getWidth()), static_cast<int32_t>(I.getHeight()),
                  static_cast<int32_t>(I.getWidth()), const_cast<uint8_t*>(I.bitmap)};
    zarray_t* detections = apriltag_detector_detect(detector, &im);
    std::vector<Found> out;
    for (int i = 0; i < zarray_size(detections); ++i) {
      apriltag_detection_t* det = nullptr;
      zarray_get(detections, i, &det);
      Found f;
      f.id = det->id;
      for (int k = 0; k < 4; ++k)
        f.corners[static_cast<size_t>(k)] = {det->p[k][0] - 0.5, det->p[k][1] - 0.5};
      const auto size = sizes.find(det->id);
      apriltag_detection_info_t info{
          det, size == sizes.end() ? default_size : size->second, cam.px, cam.py, cam.u0 + 0.5, cam.v0 + 0.5};
      apriltag_pose_t pose;
      estimate_tag_pose(&info, &pose);
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c)
          f.cMo.linear()(r, c) = MATD_EL(pose.R, r, c);
        f.cMo.translation()[r] = MATD_EL(pose.t, r, 0);
      }
      // matd_destroy is not exported by Debian's libapriltag; a matd_t is one calloc'd block (matd.h).
      std::free(pose.R);
      std::free(pose.t);
      out.push_back(f);
    }
    apriltag_detections_destroy(detections);
    return out;
  }
};

/// ViSP's vpDetectorAprilTag with its defaults (36h11, decimation 1, one thread, HOMOGRAPHY_VIRTUAL_VS).
struct VispDefaults {
  vpDetectorAprilTag detector;
  vpCameraParameters cam;
  std::map<int, double> sizes;
  double default_size;
  VispDefaults(const CameraIntrinsics& c, std::map<int, double> s, double d)
      : cam(c.px, c.py, c.u0, c.v0), sizes(std::move(s)), default_size(d) {}

  std::vector<Found> operator()(const vpImage<unsigned char>& I) {
    detector.detect(I);
    const std::vector<int> ids = detector.getTagsId();
    std::vector<Found> out;
    for (size_t i = 0; i < ids.size(); ++i) {
      Found f;
      f.id = ids[i];
      const std::vector<vpImagePoint>& p = detector.getPolygon(i);
      for (size_t k = 0; k < 4 && k < p.size(); ++k)
        f.corners[k] = {p[k].get_u(), p[k].get_v()};
      const auto size = sizes.find(f.id);
      vpHomogeneousMatrix cMo;
      if (!detector.getPose(i, size == sizes.end() ? default_size : size->second, cam, cMo)) continue;
      f.cMo = toEigen(cMo);
      out.push_back(f);
    }
    return out;
  }
};

struct OursConfig {
  std::string name, key;
  double decimate = 1;
  bool refine = false, roi = false;
  int threads = 1;
  bool predicted = false;  ///< AprilTagDetector::predicted_regions
};

/// ViSP's, libapriltag's and ours in the configurations worth comparing, built for one camera and tag set.
std::vector<Contender> contenders(const std::string& family, const CameraIntrinsics& cam,
                                  const std::map<int, double>& sizes, double default_size, bool video) {
  std::vector<Contender> all;
  auto visp = std::make_shared<VispDefaults>(cam, sizes, default_size);
  all.push_back({"ViSP vpDetectorAprilTag, its defaults", "visp_defaults",
                 [visp](const vpImage<unsigned char>& I) { return (*visp)(I); }});
  auto lib = std::make_shared<LibApriltagDefaults>(cam, sizes, default_size);
  all.push_back({"libapriltag, its defaults and pose", "libapriltag_defaults",
                 [lib](const vpImage<unsigned char>& I) { return (*lib)(I); }});
  std::vector<OursConfig> ours = {
      {"ours, decimation 1", "ours_decimate_1", 1, false, false, 1},
      {"ours, decimation 1, 2 threads", "ours_decimate_1_threads_2", 1, false, false, 2},
      {"ours, decimation 1, edges refined", "ours_decimate_1_refined", 1, true, false, 1},
      {"ours, decimation 2", "ours_decimate_2", 2, false, false, 1},
      {"ours, decimation 2, edges refined", "ours_decimate_2_refined", 2, true, false, 1},
      {"ours, decimation 2, refined, 2 threads", "ours_decimate_2_refined_threads_2", 2, true, false, 2},
  };
  if (video) {
    ours.push_back({"ours, video, decimation 1", "ours_video_decimate_1", 1, false, true, 1});
    ours.push_back({"ours, video, decimation 1, predicted regions", "ours_video_decimate_1_predicted", 1,
                    false, true, 1, true});
    ours.push_back({"ours, video, decimation 2, refined", "ours_video_decimate_2_refined", 2, true, true, 1});
  }
  for (const OursConfig& o : ours) {
    auto d = std::make_shared<AprilTagDetector>(family, default_size, cam, sizes, o.decimate);
    d->setRefineEdges(o.refine);
    d->setThreads(o.threads);
    d->roi_tracking = o.roi;
    d->predicted_regions = o.predicted;
    all.push_back({o.name, o.key, [d](const vpImage<unsigned char>& I) {
                     std::vector<Found> out;
                     for (const TagDetection& t : d->detect(I))
                       out.push_back({t.id, t.corners, t.cMo});
                     return out;
                   }});
  }
  return all;
}

struct Timing {
  double p50 = 0, p99 = 0, max = 0;
};

/// Runs every contender on `frames` for `passes` passes, interleaved frame by frame (each contender sees
/// the frames in order, as a video), so that a machine whose speed drifts during the run slows them all
/// alike and the ratios between them hold. Returns their times and each one's first pass's findings per
/// frame.
std::vector<Timing> timeAll(const std::vector<Contender>& contenders,
                            const std::vector<vpImage<unsigned char>>& frames, int passes,
                            std::vector<std::vector<std::vector<Found>>>& found) {
  std::vector<std::vector<double>> ms(contenders.size());
  found.assign(contenders.size(), std::vector<std::vector<Found>>(frames.size()));
  for (int pass = 0; pass < passes; ++pass)
    for (size_t i = 0; i < frames.size(); ++i)
      for (size_t c = 0; c < contenders.size(); ++c) {
        const auto t0 = std::chrono::steady_clock::now();
        std::vector<Found> f = contenders[c].detect(frames[i]);
        ms[c].push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        if (pass == 0) found[c][i] = std::move(f);
      }
  std::vector<Timing> t;
  for (const std::vector<double>& m : ms)
    t.push_back({quantile(m, 0.5), quantile(m, 0.99), quantile(m, 1.0)});
  return t;
}

/// Debian's recorded 640x480 sheet of 12 tags, 200 passes per contender. Its ground truth is ViSP's own
/// pipeline's (ground_truth_detection.txt holds libapriltag's decimation-1 corners, to 0.03 px once moved
/// to ViSP's pixel convention), so on it "accuracy" is agreement with decimation 1; the rendered frames
/// below have exact corners.
void benchSheet(bool json, nlohmann::json& j) {
  const std::string dir = "/usr/share/visp-images-data/ViSP-images/AprilTag/";
  if (!fs::exists(dir + "AprilTag.pgm"))
    throw std::runtime_error(dir + "AprilTag.pgm missing: setup.sh installs visp-images-data");
  std::vector<vpImage<unsigned char>> frames(1);
  vpImageIo::read(frames[0], dir + "AprilTag.pgm");
  const CameraIntrinsics cam = loadCameraCalibration(
      (fs::path(dataDirectory()) / "cameras" / "visp-images-apriltag.xml").string(), "apriltag-sample");
  const std::map<int, Eigen::Isometry3d> truth = loadTagGroundTruth(dir + "ground_truth_pose.txt");
  if (!json)
    std::printf(
        "Debian's recorded 640x480 sheet of 12 tags (visp-images-data), 200 frames each; worst position and "
        "rotation against its ground truth:\n");
  const std::vector<Contender> all = contenders("36h11", cam, {}, 0.053, true);
  std::vector<std::vector<std::vector<Found>>> found_by;
  const std::vector<Timing> times = timeAll(all, frames, 200, found_by);
  const double visp_p50 = times[0].p50;
  for (size_t ci = 0; ci < all.size(); ++ci) {
    const Contender& c = all[ci];
    const Timing& t = times[ci];
    const std::vector<std::vector<Found>>& found = found_by[ci];
    double worst_t = 0, worst_r = 0;
    size_t matched = 0;
    for (const Found& f : found[0]) {
      const auto g = truth.find(f.id);
      if (g == truth.end()) continue;
      ++matched;
      worst_t = std::max(worst_t, (f.cMo.translation() - g->second.translation()).norm());
      worst_r = std::max(worst_r, Eigen::AngleAxisd(f.cMo.linear() * g->second.linear().transpose()).angle());
    }
    // libapriltag's tag frame is not ViSP's (x right, y down, z into the tag): only its position compares.
    const bool frame_compares = c.key != "libapriltag_defaults";
    j["sheet"][c.key] = {{"p50_ms", t.p50},
                         {"p99_ms", t.p99},
                         {"max_ms", t.max},
                         {"tags", found[0].size()},
                         {"worst_mm", 1e3 * worst_t},
                         {"worst_rad", worst_r},
                         {"p50_ratio_to_visp", t.p50 / visp_p50}};
    if (!json) {
      std::printf(
          "  %-58s p50 %5.2f ms, p99 %5.2f ms, max %5.2f ms, %.2fx ViSP's; %2zu tags (%zu matched), %.2f mm",
          c.name.c_str(), t.p50, t.p99, t.max, t.p50 / visp_p50, found[0].size(), matched, 1e3 * worst_t);
      if (frame_compares) std::printf(", %.4f rad", worst_r);
      std::printf("; p50 <= 3 ms, p99 <= 5 ms: %s\n", t.p50 <= 3.0 && t.p99 <= 5.0 ? "met" : "MISSED");
    }
  }
}

/// The synthetic camera's frames of the table-top scene (20 viewpoints around the goal and the occluder,
/// 30-45 cm away; 3 cm tags, 25-50 px), clean and with image noise and blur: time per frame, tags found,
/// and the corners' error against the rendered truth.
/// n views of the table-top scene from a circle round it, rising a little at each.
std::vector<Eigen::Isometry3d> benchViewpoints(size_t n) {
  std::vector<Eigen::Isometry3d> wMc(n);
  for (size_t i = 0; i < n; ++i) {
    const double a = 0.3 * static_cast<double>(i);
    const Eigen::Vector3d eye(0.40 + 0.3 * std::cos(a), 0.10 + 0.3 * std::sin(a), 0.30 + 0.005 * i);
    const Eigen::Vector3d z = (Eigen::Vector3d(0.42, 0.14, 0.04) - eye).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    wMc[i].setIdentity();
    wMc[i].linear() << x, z.cross(x), z;
    wMc[i].translation() = eye;
  }
  return wMc;
}

/// A video of n frames: the camera circles the table-top objects once at 30 cm, 30 cm up, its view
/// swinging up off them and back three times (AprilTag.PredictedRegionsFindTheWholeImagesTagsAndCorners'
/// video): how the video searches fare when the tags move from frame to frame.
std::vector<Eigen::Isometry3d> benchVideo(size_t n) {
  std::vector<Eigen::Isometry3d> wMc(n);
  const Eigen::Vector3d centre(0.42, 0.14, 0.04);
  for (size_t i = 0; i < n; ++i) {
    const double a = 2.0 * M_PI * static_cast<double>(i) / static_cast<double>(n);
    const Eigen::Vector3d eye = centre + Eigen::Vector3d(0.3 * std::cos(a), 0.3 * std::sin(a), 0.3);
    const Eigen::Vector3d target = centre + Eigen::Vector3d(0, 0, 0.25 * std::max(0.0, std::sin(3 * a)));
    const Eigen::Vector3d z = (target - eye).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    wMc[i].setIdentity();
    wMc[i].linear() << x, z.cross(x), z;
    wMc[i].translation() = eye;
  }
  return wMc;
}

/// The RMS (px) of the found tags' corners from the exact ones (their world corners projected), and how
/// many tags were found.
double cornerRms(const std::vector<std::vector<Found>>& found,
                 const std::map<int, std::array<Eigen::Vector3d, 4>>& world_corners,
                 const std::vector<Eigen::Isometry3d>& wMc, const CameraIntrinsics& cam, long& tags) {
  long corners = 0;
  double squared = 0;
  for (size_t i = 0; i < found.size(); ++i)
    for (const Found& f : found[i]) {
      ++tags;
      const auto it = world_corners.find(f.id);
      if (it == world_corners.end()) continue;
      for (size_t k = 0; k < 4; ++k) {
        const CameraIntrinsics::Projection p = cam.project(wMc[i].inverse() * it->second[k], 0.0);
        squared += (f.corners[k] - p.uv).squaredNorm();
        ++corners;
      }
    }
  return corners ? std::sqrt(squared / static_cast<double>(corners)) : 0.0;
}

void benchRendered(bool json, nlohmann::json& j) {
  const Scene scene = loadScene((fs::path(dataDirectory()) / "scenes" / "tabletop.json").string());
  const CameraIntrinsics cam = loadCameraCalibration(
      (fs::path(dataDirectory()) / "cameras" / "webcam-640x480.xml").string(), "webcam");
  std::map<int, double> sizes;
  std::map<int, std::array<Eigen::Vector3d, 4>> world_corners;
  auto at = [](const Eigen::Vector3d& p) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = p;
    return T;
  };
  const std::map<ObjectRole, Eigen::Isometry3d> poses = {{ObjectRole::goal, at({0.40, 0.10, 0.02})},
                                                         {ObjectRole::occluder, at({0.44, 0.19, 0.06})}};
  for (const auto& [role, wMo] : poses)
    for (const SceneTag& t : scene.find(role)->tags) {
      sizes[t.id] = t.size;
      auto c = t.corners();
      for (auto& p : c)
        p = wMo * p;
      world_corners[t.id] = c;
    }
  if (!json)
    std::printf(
        "Rendered table-top frames (synthetic camera, 640x480, 20 viewpoints, 3 passes; %zu tags in the "
        "scene):\n",
        world_corners.size());
  struct Level {
    double noise, blur;
    bool video;
  };
  for (const auto& [noise, blur, video] :
       std::vector<Level>{{0, 0, false}, {3, 0, false}, {3, 0.7, false}, {8, 1.5, false}, {3, 0, true}}) {
    SceneRenderer::Config rc;
    rc.noise_sigma = noise;
    rc.blur_sigma_px = blur;
    SceneRenderer renderer(cam, scene.family, rc);
    for (const auto& [role, wMo] : poses) {
      const SceneObject& o = *scene.find(role);
      renderer.setPose(renderer.addObject(o.model, o.tags), wMo);
    }
    const std::vector<Eigen::Isometry3d> wMc = video ? benchVideo(120) : benchViewpoints(20);
    std::vector<vpImage<unsigned char>> frames(wMc.size());
    for (size_t i = 0; i < frames.size(); ++i)
      renderer.render(wMc[i], frames[i]);
    if (!json)
      std::printf(" noise sigma %.0f, blur %.1f px%s:\n", noise, blur,
                  video ? ", a video of 120 frames circling the objects (1 pass)" : "");
    char level[64];
    std::snprintf(level, sizeof level, "rendered_%snoise_%.0f_blur_%.1f", video ? "video_" : "", noise, blur);
    const std::vector<Contender> all = contenders(scene.family, cam, sizes, 0.03, video);
    std::vector<std::vector<std::vector<Found>>> found_by;
    const std::vector<Timing> times = timeAll(all, frames, video ? 1 : 3, found_by);
    const double visp_p50 = times[0].p50;
    for (size_t ci = 0; ci < all.size(); ++ci) {
      const Contender& c = all[ci];
      const Timing& t = times[ci];
      const std::vector<std::vector<Found>>& found = found_by[ci];
      long tags = 0;
      const double rms = cornerRms(found, world_corners, wMc, cam, tags);
      const double per_frame = static_cast<double>(tags) / static_cast<double>(frames.size());
      j[level][c.key] = {{"p50_ms", t.p50},      {"p99_ms", t.p99},
                         {"max_ms", t.max},      {"tags_per_frame", per_frame},
                         {"corner_rms_px", rms}, {"p50_ratio_to_visp", t.p50 / visp_p50}};
      if (!json)
        std::printf(
            "  %-58s p50 %5.2f ms, p99 %5.2f ms, max %5.2f ms, %.2fx ViSP's; %4.1f tags per frame, "
            "corners %.2f px RMS from the truth\n",
            c.name.c_str(), t.p50, t.p99, t.max, t.p50 / visp_p50, per_frame, rms);
    }
  }
}

}  // namespace

int benchTrack(bool json) {
  nlohmann::json j;
  benchSheet(json, j);
  benchRendered(json, j);
  if (json) std::cout << j.dump(2) << "\n";
  return kExitOk;
}

}  // namespace clearview::app
