#include "app/commands.h"
#include "app/output_files.h"
#include "app/scenario.h"
#include "tracking/apriltag_detector.h"
#include "tracking/object_tracker.h"
#include "tracking/visp_conversions.h"

#include <visp3/core/vpImageConvert.h>
#include <visp3/core/vpImageDraw.h>
#include <visp3/io/vpImageIo.h>
#include <visp3/io/vpVideoReader.h>
#include <visp3/io/vpVideoWriter.h>
#include <boost/program_options.hpp>

#include <Eigen/Geometry>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>

namespace clearview::app {
namespace {

namespace po = boost::program_options;
namespace fs = std::filesystem;

/// "FAMILY:SIZE", e.g. "36h11:0.053" (a plain sheet of tags of one size); a scene file otherwise.
void parseSheet(const std::string& text, std::string& family, double& size) {
  const size_t colon = text.find(':');
  char* end = nullptr;
  if (colon != std::string::npos) size = std::strtod(text.c_str() + colon + 1, &end);
  if (colon == std::string::npos || !end || *end != '\0' || !(size > 0))
    throw std::invalid_argument("--scene '" + text +
                                "': expected a scene file (docs/scenes.md) or FAMILY:SIZE, e.g. 36h11:0.053 "
                                "(tag size in m)");
  family = text.substr(0, colon);
}

/// The first camera name in a ViSP XML calibration file.
std::string firstCameraName(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw std::invalid_argument(file + ": cannot open the camera calibration");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::smatch m;
  if (!std::regex_search(text, m, std::regex("<camera>\\s*<name>\\s*([^<]*?)\\s*</name>")))
    throw std::invalid_argument(file + ": no <camera><name> in this calibration file");
  return m[1];
}

bool isImageFile(const std::string& f) {
  const std::string ext = fs::path(f).extension().string();
  return ext == ".pgm" || ext == ".ppm" || ext == ".png" || ext == ".jpg" || ext == ".jpeg";
}

void annotate(vpImage<vpRGBa>& I, const std::vector<TagDetection>& tags, const CameraIntrinsics& cam) {
  vpCameraParameters c;
  c.initPersProjWithoutDistortion(cam.px, cam.py, cam.u0, cam.v0);
  for (const TagDetection& d : tags) {
    std::vector<vpImagePoint> poly;
    for (const auto& p : d.corners)
      poly.emplace_back(p.y(), p.x());
    vpImageDraw::drawPolygon(I, poly, vpColor::green, 2, true);
    vpImageDraw::drawFrame(I, toVisp(d.cMo), c, 0.025, vpColor::none, 2);
  }
}

/// Object estimates: each found object's frame and the outline of its model.
void annotate(vpImage<vpRGBa>& I, const Scene& scene, const std::vector<ObjectEstimate>& estimates,
              const CameraIntrinsics& cam) {
  vpCameraParameters c;
  c.initPersProjWithoutDistortion(cam.px, cam.py, cam.u0, cam.v0);
  for (size_t i = 0; i < estimates.size(); ++i) {
    const ObjectEstimate& e = estimates[i];
    if (!e.found) continue;
    const CaoModel& m = scene.objects[i].model;
    const vpColor colour = e.source == ObjectEstimate::Source::model ? vpColor::cyan : vpColor::yellow;
    for (const auto& face : m.faces)
      for (size_t k = 0; k < face.size(); ++k) {
        const CameraIntrinsics::Projection pa = cam.project(e.cMo * m.points[face[k]], 0.0),
                                           pb = cam.project(e.cMo * m.points[face[(k + 1) % face.size()]],
                                                            0.0);
        if (!pa.in_front || !pb.in_front) continue;
        const Eigen::Vector2d &ua = pa.uv, &ub = pb.uv;
        vpImageDraw::drawLine(I, vpImagePoint(ua.y(), ua.x()), vpImagePoint(ub.y(), ub.x()), colour, 1);
      }
    vpImageDraw::drawFrame(I, toVisp(e.cMo), c, 0.03, vpColor::none, 2);
  }
}

std::string poseRow(long k, double t, const std::string& id, bool found, const Eigen::Isometry3d& cMo,
                    double error) {
  char line[256];
  if (!found) {
    std::snprintf(line, sizeof line, "%ld,%.4f,%s,0,,,,,,,\n", k, t, id.c_str());
    return line;
  }
  const Eigen::AngleAxisd aa(cMo.linear());
  const Eigen::Vector3d tu = aa.angle() * aa.axis(), p = cMo.translation();
  std::snprintf(line, sizeof line, "%ld,%.4f,%s,1,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.3f\n", k, t, id.c_str(),
                p.x(), p.y(), p.z(), tu.x(), tu.y(), tu.z(), error);
  return line;
}

/// Frame numbers looked through past a gap in an image sequence.
constexpr long kGapSearch = 1000;

}  // namespace

int runTrackCommand(const std::vector<std::string>& args) {
  po::options_description options("clearview track options");
  options.add_options()("help,h", "show this help")(
      "input", po::value<std::string>(), "image, printf-style image pattern (image%04d.pgm) or video")(
      "camera", po::value<std::string>(), "ViSP XML camera calibration")(
      "camera-name", po::value<std::string>(), "camera name in the calibration file (default: the first)")(
      "scene", po::value<std::string>(),
      "scene file of AprilTag-marked objects (docs/scenes.md), or FAMILY:SIZE for a sheet of tags (e.g. "
      "36h11:0.053)")(
      "model-tracking", po::value<std::string>()->default_value("off"),
      "with a scene file: off, klt, edges or edges+klt (vpMbGenericTracker between detections)")(
      "out", po::value<std::string>(), "per-frame CSV of tag poses (default: standard output)")(
      "annotate", po::value<std::string>(), "annotated output: an image, an image pattern or a video file")(
      "quiet", "no progress display");
  po::variables_map vm;
  try {
    po::store(po::command_line_parser(args).options(options).run(), vm);
    po::notify(vm);
    if (vm.count("help")) {
      std::cout
          << "usage: clearview track --input VIDEO|PATTERN|IMAGE --camera CAM.xml --scene SCENE|FAMILY:SIZE\n"
             "                       [--out poses.csv] [--annotate OUT] [--model-tracking MODE]\n"
             "Estimates, frame by frame, the poses in the camera frame of a scene's objects (id = object "
             "name)\n"
             "or of the tags of a sheet (id = tag id). CSV columns:\n"
             "frame,time,id,detected,tx,ty,tz,tux,tuy,tuz,reprojection_px (m, rad: theta-u).\n\n"
          << options;
      return kExitOk;
    }
    for (const char* required : {"input", "camera", "scene"})
      if (!vm.count(required)) throw std::invalid_argument(std::string("--") + required + " is required");
    if (vm.count("annotate")) checkOutputName("--annotate", vm["annotate"].as<std::string>());
    if (vm.count("out")) checkOutputName("--out", vm["out"].as<std::string>());
  } catch (const std::exception& e) {
    std::cerr << "clearview track: " << e.what() << "\n";
    return kExitUsage;
  }
  // Bad input (files, their contents) exits 2; a failure while tracking or writing exits 1.
  int failure = kExitUsage;
  try {
    const std::string input = vm["input"].as<std::string>(), camera_file = vm["camera"].as<std::string>();
    const std::string name =
        vm.count("camera-name") ? vm["camera-name"].as<std::string>() : firstCameraName(camera_file);
    const CameraIntrinsics cam = loadCameraCalibration(camera_file, name);
    const std::string scene_arg = vm["scene"].as<std::string>();
    std::unique_ptr<Scene> scene;
    std::unique_ptr<ObjectTracker> tracker;
    std::unique_ptr<AprilTagDetector> detector;
    if (fs::is_regular_file(scene_arg)) {
      scene = std::make_unique<Scene>(loadScene(scene_arg));
      ObjectTracker::Config tc;
      const std::string mode = vm["model-tracking"].as<std::string>();
      if (mode != "off" && mode != "klt" && mode != "edges" && mode != "edges+klt")
        throw std::invalid_argument("--model-tracking '" + mode + "': expected off, klt, edges or edges+klt");
      tc.model_tracking = mode != "off";
      tc.edges = mode == "edges" || mode == "edges+klt";
      tc.klt = mode == "klt" || mode == "edges+klt";
      tracker = std::make_unique<ObjectTracker>(*scene, cam, tc);
    } else {
      std::string family;
      double size = 0;
      parseSheet(scene_arg, family, size);
      detector = std::make_unique<AprilTagDetector>(family, size, cam);
    }

    std::ofstream file;
    if (vm.count("out")) {
      file.open(vm["out"].as<std::string>());
      if (!file) {
        std::cerr << "clearview track: " << vm["out"].as<std::string>() << ": cannot write\n";
        return kExitFailure;
      }
    }
    std::ostream& csv = vm.count("out") ? file : std::cout;
    csv << "frame,time,id,detected,tx,ty,tz,tux,tuy,tuz,reprojection_px\n";
    const std::string annotate_to = vm.count("annotate") ? vm["annotate"].as<std::string>() : "";
    const bool quiet = vm.count("quiet") != 0;

    vpImage<unsigned char> I;
    vpImage<vpRGBa> A;
    vpVideoReader reader;
    vpVideoWriter writer;
    const bool pattern = input.find('%') != std::string::npos;  // an image sequence
    const bool single = isImageFile(input) && !pattern;
    long frames = 1, first = 0;
    double fps = 0;
    if (single) {
      if (!fs::exists(input)) throw std::runtime_error(input + ": no such image");
      vpImageIo::read(I, input);
    } else {
      if (pattern) checkOutputName("--input", input);  // ViSP formats it with sprintf too
      reader.setFileName(input);
      reader.open(I);  // reads the first frame into I
      first = reader.getFirstFrameIndex();
      long last = reader.getLastFrameIndex();
      // vpVideoReader ends an image sequence at its first gap: look on for the frames after one, so that
      // the frames missing in between are reported rather than silently the end.
      if (pattern)
        for (long i = last + 1; i <= last + kGapSearch; ++i)
          if (fs::exists(frameFileName(input, i))) last = i;
      frames = last - first + 1;
      fps = reader.getFramerate();
    }
    // The calibration is for one image size (and the tracker needs at least a few tags' worth of pixels).
    if (I.getWidth() != static_cast<unsigned>(cam.width) ||
        I.getHeight() != static_cast<unsigned>(cam.height))
      throw std::invalid_argument(input + ": images of " + std::to_string(I.getWidth()) + " x " +
                                  std::to_string(I.getHeight()) + " px, but camera '" + name + "' of " +
                                  camera_file + " is calibrated for " + std::to_string(cam.width) + " x " +
                                  std::to_string(cam.height));
    failure = kExitFailure;
    long k = 0, detections = 0, missing = 0;
    size_t shown = 0;
    std::vector<std::string> written;  // annotated files, checked at the end
    while (true) {
      const double t = fps > 0 ? k / fps : 0.0;
      std::vector<TagDetection> tags;
      std::vector<ObjectEstimate> objects;
      if (tracker) {
        objects = tracker->track(I);
        tags = tracker->lastTags();
        for (const ObjectEstimate& e : objects) {
          csv << poseRow(k, t, e.name, e.found, e.cMo, e.reprojection_error_px);
          detections += e.found ? 1 : 0;
        }
        shown = 0;
        for (const ObjectEstimate& e : objects)
          shown += e.found ? 1 : 0;
      } else {
        tags = detector->detect(I);
        for (const TagDetection& d : tags)
          csv << poseRow(k, t, std::to_string(d.id), true, d.cMo, d.reprojection_error_px);
        if (tags.empty()) csv << poseRow(k, t, "-1", false, Eigen::Isometry3d::Identity(), 0);
        detections += static_cast<long>(tags.size());
        shown = tags.size();
      }
      if (!annotate_to.empty()) {
        vpImageConvert::convert(I, A);
        annotate(A, tags, cam);
        if (scene) annotate(A, *scene, objects, cam);
        if (single || !isFramePattern(annotate_to)) {
          if (single) {
            vpImageIo::write(A, annotate_to);
          } else {
            if (written.empty()) {
              writer.setFileName(annotate_to);
              writer.open(A);
              written.push_back(annotate_to);
            }
            writer.saveFrame(A);
          }
          if (written.empty()) written.push_back(annotate_to);
        } else {
          // An image sequence numbered like the input's frames.
          const std::string name = frameFileName(annotate_to, first + k);
          vpImageIo::write(A, name);
          written.push_back(name);
        }
      }
      if (!quiet && !single)
        std::fprintf(stderr, "\rtrack: frame %ld / %ld, %zu %s", k + 1, frames, shown,
                     tracker ? "objects" : "tags");
      ++k;
      if (single || k >= frames) break;
      // Frame by index: vpVideoReader::open already read the first one, and acquire() after it reads that
      // one again (the last was then never read). A frame that cannot be read is reported, not made up.
      while (k < frames) {
        bool read = false;
        try {
          if (pattern) {
            const std::string name = frameFileName(input, first + k);
            read = fs::exists(name);
            if (read) vpImageIo::read(I, name);
          } else {
            read = reader.getFrame(I, first + k);
          }
        } catch (const std::exception&) {
          read = false;
        }
        if (read) break;
        if (!pattern) {
          // A video's header only estimates its frame count (OpenCV's MJPG: one more than written): the
          // first frame that cannot be decoded ends it.
          if (k + 1 < frames)
            std::fprintf(stderr, "\ntrack: %s ends after %ld frames (its header announces %ld)\n",
                         input.c_str(), k, frames);
          frames = k;
          break;
        }
        std::fprintf(stderr, "\ntrack: %s: frame %ld cannot be read, skipped\n", input.c_str(), first + k);
        ++missing;
        ++k;
      }
      if (k >= frames) break;
    }
    if (!quiet && !single) std::fprintf(stderr, "\n");
    if (!annotate_to.empty() && !single && !isFramePattern(annotate_to)) writer.close();
    if (file.is_open()) {
      file.close();
      if (!file) throw std::runtime_error(vm["out"].as<std::string>() + ": the poses could not be written");
    }
    for (const std::string& w : written)
      checkWritten(w);
    std::fprintf(stderr, "track: %ld frames%s, %ld %s poses%s%s\n", k - missing,
                 missing ? (" (" + std::to_string(missing) + " missing)").c_str() : "", detections,
                 tracker ? "object" : "tag",
                 vm.count("out") ? (", written to " + vm["out"].as<std::string>()).c_str() : "",
                 annotate_to.empty() ? "" : (", annotated: " + annotate_to).c_str());
    return missing ? kExitFailure : kExitOk;
  } catch (const std::exception& e) {
    std::cerr << "clearview track: " << e.what() << "\n";
    return failure;
  }
}

}  // namespace clearview::app
