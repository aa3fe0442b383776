#pragma once
/// \file camera_capture.h
/// A live camera (V4L2 device through OpenCV's VideoCapture) or a video file played as one, delivering grey
/// images of the calibration's size from its own thread to the tracker's (VisionThread): the control loop
/// never waits on the camera.

#include "servo/camera_intrinsics.h"

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>

namespace clearview {

class VisionThread;

class CameraCapture {
 public:
  /// `source`: a device index ("0"), a device path ("/dev/video0") or a video file. Throws
  /// std::runtime_error naming the source when it cannot be opened, or when its frames are not the
  /// calibration's size. Frames are stamped in seconds since `epoch`.
  CameraCapture(const std::string& source, const CameraIntrinsics& camera, VisionThread& vision,
                std::chrono::steady_clock::time_point epoch);
  ~CameraCapture();  ///< stops the capture thread

  long frames() const { return frames_.load(); }
  bool ended() const { return ended_.load(); }  ///< a video file has no more frames

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::atomic<long> frames_{0};
  std::atomic<bool> ended_{false}, running_{true};
  std::thread thread_;
};

}  // namespace clearview
