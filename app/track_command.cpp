#include "app/camera_calibration.h"
#include "app/command_settings.h"
#include "app/commands.h"
#include "app/image_draw.h"
#include "app/image_input.h"
#include "app/output_files.h"
#include "app/scenario.h"
#include "tracking/apriltag_detector.h"
#include "tracking/object_tracker.h"

#include <visp3/core/vpImageConvert.h>
#include <visp3/io/vpImageIo.h>
#include <visp3/io/vpVideoReader.h>
#include <visp3/io/vpVideoWriter.h>
#include <boost/program_options.hpp>

#include <Eigen/Geometry>

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <regex>

#include <unistd.h>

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

void annotate(vpImage<vpRGBa>& I, const std::vector<TagDetection>& tags, const CameraIntrinsics& cam) {
  for (const TagDetection& d : tags) {
    drawPolygon(I, d.corners.data(), static_cast<int>(d.corners.size()), vpColor::green, 2);
    drawFrame(I, d.cMo, cam, 0.025, 2);
  }
}

/// Object estimates: each found object's frame and the outline of its model.
void annotate(vpImage<vpRGBa>& I, const Scene& scene, const std::vector<ObjectEstimate>& estimates,
              const CameraIntrinsics& cam) {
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
        drawLine(I, pa.uv, pb.uv, colour, 1);
      }
    drawFrame(I, e.cMo, cam, 0.03, 2);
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

namespace {

po::options_description trackOptions() {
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
  return options;
}

/// The frames of --input: one image, an image sequence (printf-style pattern) or a video, read by index.
class FrameSource {
 public:
  /// Opens it and reads its first frame into `I`; throws naming the input.
  FrameSource(const std::string& input, vpImage<unsigned char>& I)
      : input_(input),
        pattern_(input.find('%') != std::string::npos),
        single_(isImageFileName(input) && !pattern_) {
    std::error_code ec;
    if (fs::is_directory(input, ec))
      throw std::invalid_argument(input + ": is a directory; --input is an image, an image sequence " +
                                  "(frame%04d.png) or a video");
    if (single_) {
      if (!fs::exists(input)) throw std::invalid_argument(input + ": no such image");
      readImage(I, input);
      return;
    }
    if (pattern_) {
      checkOutputName("--input", input);  // ViSP formats it with sprintf too
      long found = -1;
      for (long i = 0; i <= kGapSearch && found < 0; ++i)
        if (fs::exists(frameFileName(input, i))) found = i;
      if (found < 0)
        throw std::invalid_argument(input + ": no frame of this image sequence exists (looked for " +
                                    frameFileName(input, 0) + " to " + frameFileName(input, kGapSearch) +
                                    ")");
      readImage(I, frameFileName(input, found));  // its size checked before the reader decodes it
    } else if (!fs::exists(input)) {
      throw std::invalid_argument(input + ": no such video");
    }
    reader_.setFileName(input);
    try {
      reader_.open(I);  // reads the first frame into I
    } catch (const std::exception& e) {
      throw std::invalid_argument(input + ": cannot read it as a video or an image sequence: " + e.what());
    }
    first_ = reader_.getFirstFrameIndex();
    long last = reader_.getLastFrameIndex();
    // vpVideoReader ends an image sequence at its first gap: look on for the frames after one, so that
    // the frames missing in between are reported rather than silently the end.
    if (pattern_)
      for (long i = last + 1; i <= last + kGapSearch; ++i)
        if (fs::exists(frameFileName(input, i))) last = i;
    frames_ = last - first_ + 1;
    fps_ = reader_.getFramerate();
  }

  bool single() const { return single_; }
  long frames() const { return frames_; }  ///< for a video, its header's estimate until its end is met
  long first() const { return first_; }    ///< the index of the first frame (an image sequence's number)
  double fps() const { return fps_; }
  long missing() const { return missing_; }

  /// Reads the next readable frame after frame k into `I`, moving k on; false at the end. A frame of an
  /// image sequence that cannot be read is reported and skipped (counted in missing()); a video ends at
  /// its first frame that cannot be decoded (its header only estimates its frame count).
  bool next(long& k, vpImage<unsigned char>& I) {
    ++k;
    if (single_) return false;
    // Frame by index: vpVideoReader::open already read the first one, and acquire() after it reads that
    // one again (the last was then never read).
    for (; k < frames_; ++k) {
      bool read = false;
      try {
        if (pattern_) {
          const std::string name = frameFileName(input_, first_ + k);
          read = fs::exists(name);
          if (read) readImage(I, name);
        } else {
          read = reader_.getFrame(I, first_ + k);
        }
      } catch (const std::exception&) {
        read = false;
      }
      if (read) return true;
      if (!pattern_) {
        if (k + 1 < frames_) {  // a video cut short: the frames its header announces are missing
          std::fprintf(stderr, "\ntrack: %s ends after %ld frames (its header announces %ld)\n",
                       input_.c_str(), k, frames_);
          missing_ += frames_ - k;
        }
        frames_ = k;
        return false;
      }
      std::fprintf(stderr, "\ntrack: %s: frame %ld cannot be read, skipped\n", input_.c_str(), first_ + k);
      ++missing_;
    }
    return false;
  }

 private:
  std::string input_;
  bool pattern_, single_;
  vpVideoReader reader_;
  long frames_ = 1, first_ = 0, missing_ = 0;
  double fps_ = 0;
};

/// The --annotate output: one image, an image sequence numbered like the input's frames, or a video.
class AnnotationWriter {
 public:
  AnnotationWriter(std::string target, bool single_input)
      : target_(std::move(target)), single_(single_input) {}

  void add(const vpImage<vpRGBa>& A, long frame_number) {
    if (target_.empty()) return;
    auto& image = const_cast<vpImage<vpRGBa>&>(A);  // ViSP's writers take non-const images, unmodified
    if (single_) {
      vpImageIo::write(image, target_);
    } else if (!isFramePattern(target_)) {
      if (!open_) {
        writer_.setFileName(target_);
        writer_.open(image);
        open_ = true;
      }
      writer_.saveFrame(image);
    } else {
      const std::string name = frameFileName(target_, frame_number);
      vpImageIo::write(image, name);
      written_.push_back(name);
      return;
    }
    if (written_.empty()) written_.push_back(target_);
  }

  /// Closes it and checks every file written (throws naming the first missing one).
  void close() {
    if (open_) writer_.close();
    open_ = false;
    for (const std::string& w : written_)
      checkWritten(w);
  }

 private:
  std::string target_;
  bool single_;
  vpVideoWriter writer_;
  bool open_ = false;
  std::vector<std::string> written_;
};

/// The poses of one frame: a scene's objects (with the model-based tracker if asked) or a sheet's tags.
class PoseSource {
 public:
  PoseSource(const po::variables_map& vm, const CameraIntrinsics& cam) : cam_(cam) {
    const std::string scene_arg = vm["scene"].as<std::string>();
    if (!fs::is_regular_file(scene_arg)) {
      std::string family;
      double size = 0;
      parseSheet(scene_arg, family, size);
      detector_ = std::make_unique<AprilTagDetector>(family, size, cam);
      return;
    }
    scene_ = std::make_unique<Scene>(loadScene(scene_arg));
    ObjectTracker::Config tc;
    const std::string mode = vm["model-tracking"].as<std::string>();  // checked with the options
    tc.model_tracking = mode != "off";
    tc.edges = mode == "edges" || mode == "edges+klt";
    tc.klt = mode == "klt" || mode == "edges+klt";
    tracker_ = std::make_unique<ObjectTracker>(*scene_, cam, tc);
  }

  const char* what() const { return tracker_ ? "object" : "tag"; }

  /// Writes frame k's CSV rows; returns the number of poses found, and draws them on `A` when given.
  size_t process(const vpImage<unsigned char>& I, long k, double t, std::ostream& csv, vpImage<vpRGBa>* A) {
    std::vector<TagDetection> tags;
    std::vector<ObjectEstimate> objects;
    size_t found = 0;
    if (tracker_) {
      objects = tracker_->track(I);
      tags = tracker_->lastTags();
      for (const ObjectEstimate& e : objects) {
        csv << poseRow(k, t, e.name, e.found, e.cMo, e.reprojection_error_px);
        found += e.found ? 1 : 0;
      }
    } else {
      tags = detector_->detect(I);
      for (const TagDetection& d : tags)
        csv << poseRow(k, t, std::to_string(d.id), true, d.cMo, d.reprojection_error_px);
      if (tags.empty()) csv << poseRow(k, t, "-1", false, Eigen::Isometry3d::Identity(), 0);
      found = tags.size();
    }
    if (A) {
      vpImageConvert::convert(I, *A);
      annotate(*A, tags, cam_);
      if (scene_) annotate(*A, *scene_, objects, cam_);
    }
    return found;
  }

 private:
  CameraIntrinsics cam_;
  std::unique_ptr<Scene> scene_;
  std::unique_ptr<ObjectTracker> tracker_;
  std::unique_ptr<AprilTagDetector> detector_;
};

}  // namespace

namespace {

/// The command line read and checked (or the exit code: --help, or bad options, said on stderr).
std::optional<int> readTrackOptions(const std::vector<std::string>& args, po::variables_map& vm) {
  po::options_description options = trackOptions();
  try {
    po::store(parseCommandLine(args, options), vm);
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
    if (vm.count("annotate")) checkImageOutputName("--annotate", vm["annotate"].as<std::string>(), true);
    const std::string mode = vm["model-tracking"].as<std::string>();
    if (mode != "off" && mode != "klt" && mode != "edges" && mode != "edges+klt")
      throw std::invalid_argument("--model-tracking '" + mode + "': expected off, klt, edges or edges+klt");
    if (mode != "off" && !fs::is_regular_file(vm["scene"].as<std::string>()))
      throw std::invalid_argument("--model-tracking " + mode +
                                  ": the model-based tracker needs a scene file, " + "not the tag sheet '" +
                                  vm["scene"].as<std::string>() + "'");
    if (vm.count("out")) checkOutputName("--out", vm["out"].as<std::string>());
  } catch (const std::exception& e) {
    std::cerr << "clearview track: " << e.what() << "\n";
    return kExitUsage;
  }
  return std::nullopt;
}

}  // namespace

int runTrackCommand(const std::vector<std::string>& args) {
  po::variables_map vm;
  if (const std::optional<int> exit_code = readTrackOptions(args, vm)) return *exit_code;
  // Bad input (files, their contents) exits 2; a failure while tracking or writing exits 1.
  int failure = kExitUsage;
  try {
    const std::string input = vm["input"].as<std::string>(), camera_file = vm["camera"].as<std::string>();
    const std::string name =
        vm.count("camera-name") ? vm["camera-name"].as<std::string>() : firstCameraName(camera_file);
    const CameraIntrinsics cam = loadCameraCalibration(camera_file, name);
    PoseSource poses(vm, cam);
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
    FrameSource source(input, I);
    // The calibration is for one image size (and the tracker needs at least a few tags' worth of pixels).
    if (I.getWidth() != static_cast<unsigned>(cam.width) ||
        I.getHeight() != static_cast<unsigned>(cam.height))
      throw std::invalid_argument(input + ": images of " + std::to_string(I.getWidth()) + " x " +
                                  std::to_string(I.getHeight()) + " px, but camera '" + name + "' of " +
                                  camera_file + " is calibrated for " + std::to_string(cam.width) + " x " +
                                  std::to_string(cam.height));
    failure = kExitFailure;
    AnnotationWriter annotations(annotate_to, source.single());
    long k = 0, detections = 0;
    const bool tty = isatty(fileno(stderr)) != 0;
    do {
      const double t = source.fps() > 0 ? k / source.fps() : 0.0;
      const size_t shown = poses.process(I, k, t, csv, annotate_to.empty() ? nullptr : &A);
      detections += static_cast<long>(shown);
      annotations.add(A, source.first() + k);
      // On a terminal the line redraws in place; into a file or a pipe, one line every tenth.
      if (!quiet && !source.single() &&
          (tty || (10 * (k + 1)) / source.frames() != (10 * k) / source.frames() || k == 0))
        std::fprintf(stderr, "%strack: frame %ld / %ld, %zu %ss%s", tty ? "\r" : "", k + 1, source.frames(),
                     shown, poses.what(), tty ? "" : "\n");
    } while (source.next(k, I));
    if (!quiet && !source.single() && tty) std::fprintf(stderr, "\n");
    annotations.close();
    if (file.is_open()) {
      file.close();
      if (!file) throw std::runtime_error(vm["out"].as<std::string>() + ": the poses could not be written");
    }
    const long missing = source.missing();
    std::fprintf(stderr, "track: %ld frames%s, %ld %s poses%s%s\n", k - missing,
                 missing ? (" (" + std::to_string(missing) + " missing)").c_str() : "", detections,
                 poses.what(), vm.count("out") ? (", written to " + vm["out"].as<std::string>()).c_str() : "",
                 annotate_to.empty() ? "" : (", annotated: " + annotate_to).c_str());
    return missing ? kExitFailure : kExitOk;
  } catch (const std::exception& e) {
    std::cerr << "clearview track: " << e.what() << "\n";
    return failure;
  }
}

}  // namespace clearview::app
