#pragma once
/// \file camera_capture.h
/// A live camera (V4L2 device through OpenCV's VideoCapture) or a video file played as one, delivering grey
/// images of the calibration's size from its own thread to the tracker's (VisionThread): the control loop
/// never waits on the camera.

#include "core/camera_intrinsics.h"

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>

namespace cv {
class Mat;
}

namespace clearview {

class VisionThread;

class CameraCapture {
 public:
  /// `source`: a device index ("0"), a device path ("/dev/video0"), a video file (played at its own rate)
  /// or a printf-style image sequence (played at `sequence_rate_hz`). Throws std::runtime_error naming the
  /// source when it cannot be opened, or when its first frame is not the calibration's size; a later frame
  /// of another size fails the capture thread (VisionThread::fail). Frames are stamped in seconds since
  /// `epoch`.
  CameraCapture(const std::string& source, const CameraIntrinsics& camera, VisionThread& vision,
                std::chrono::steady_clock::time_point epoch, double sequence_rate_hz = 20.0);
  ~CameraCapture();  ///< stops the capture thread

  long frames() const { return frames_.load(); }
  bool ended() const { return ended_.load(); }  ///< a video file has no more frames

 private:
  /// The capture thread's loop; what it throws goes to the VisionThread (VisionThread::fail).
  void capture(VisionThread& vision, std::chrono::steady_clock::time_point epoch, cv::Mat first, int width,
               int height, const std::string& source);

  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::atomic<long> frames_{0};
  std::atomic<bool> ended_{false}, running_{true};
  std::thread thread_;
};

}  // namespace clearview
