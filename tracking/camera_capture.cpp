#include "tracking/camera_capture.h"

#include "tracking/vision_thread.h"

#include <visp3/core/vpImage.h>
#include <visp3/core/vpImageConvert.h>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cctype>
#include <stdexcept>

namespace clearview {

struct CameraCapture::Impl {
  cv::VideoCapture capture;
  bool is_file = false;
  double file_fps = 0;
};

CameraCapture::CameraCapture(const std::string& source, const CameraIntrinsics& camera, VisionThread& vision,
                             std::chrono::steady_clock::time_point epoch, double sequence_rate_hz)
    : impl_(std::make_unique<Impl>()) {
  if (!(sequence_rate_hz > 0))
    throw std::invalid_argument("camera '" + source + "': the rate must be positive");
  const bool index = !source.empty() && std::all_of(source.begin(), source.end(), ::isdigit);
  const bool sequence = source.find('%') != std::string::npos;
  // An image sequence is read as it is: FFmpeg's image2 demuxer, OpenCV's default for it, rescales every
  // frame to the first one's size and reports 1 frame/s.
  if (index)
    impl_->capture.open(std::stoi(source), cv::CAP_V4L2);
  else if (sequence)
    impl_->capture.open(source, cv::CAP_IMAGES);
  else
    impl_->capture.open(source);
  if (!impl_->capture.isOpened()) throw std::runtime_error("camera '" + source + "': cannot open it");
  impl_->is_file = !index && source.rfind("/dev/", 0) != 0;
  impl_->file_fps = !impl_->is_file ? 0 : sequence ? sequence_rate_hz : impl_->capture.get(cv::CAP_PROP_FPS);
  if (!index && !impl_->is_file) {  // a device: ask for the calibration's size
    impl_->capture.set(cv::CAP_PROP_FRAME_WIDTH, camera.width);
    impl_->capture.set(cv::CAP_PROP_FRAME_HEIGHT, camera.height);
  }
  cv::Mat first;
  if (!impl_->capture.read(first) || first.empty())
    throw std::runtime_error("camera '" + source + "': no frame");
  if (first.cols != camera.width || first.rows != camera.height)
    throw std::runtime_error("camera '" + source + "': frames are " + std::to_string(first.cols) + "x" +
                             std::to_string(first.rows) + ", the calibration is for " +
                             std::to_string(camera.width) + "x" + std::to_string(camera.height));
  thread_ = std::thread(
      [this, &vision, epoch, first, width = camera.width, height = camera.height, source]() mutable {
        try {
          capture(vision, epoch, first, width, height, source);
        } catch (...) {
          vision.fail("the camera's thread (" + source + ")", std::current_exception());
        }
        ended_ = true;
      });
}

void CameraCapture::capture(VisionThread& vision, std::chrono::steady_clock::time_point epoch, cv::Mat first,
                            int width, int height, const std::string& source) {
  cv::Mat frame = first, grey;
  vpImage<unsigned char> image;
  const auto start = std::chrono::steady_clock::now();
  while (running_.load()) {
    if (frame.cols != width || frame.rows != height)  // a video (or a device) changing its size
      throw std::runtime_error("camera '" + source + "': frame " + std::to_string(frames_.load()) + " is " +
                               std::to_string(frame.cols) + "x" + std::to_string(frame.rows) +
                               ", the calibration is for " + std::to_string(width) + "x" +
                               std::to_string(height));
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - epoch).count();
    if (frame.channels() == 3)
      cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
    else
      grey = frame;
    vpImageConvert::convert(grey, image);
    vision.submit(t, image);
    ++frames_;
    if (impl_->is_file && impl_->file_fps > 0)  // a file plays at its own frame rate, as a camera would
      std::this_thread::sleep_until(start +
                                    std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>(frames_.load() / impl_->file_fps)));
    if (!impl_->capture.read(frame) || frame.empty()) return;
  }
}

CameraCapture::~CameraCapture() {
  running_ = false;
  thread_.join();
}

}  // namespace clearview
