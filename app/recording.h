#pragma once
/// \file recording.h
/// A video or image-sequence output of a run (the camera view, the synthetic camera's raw images), opened
/// on its first frame and checked when closed.

#include <memory>
#include <string>

class vpRGBa;
class vpVideoWriter;
template <class Type>
class vpImage;

namespace clearview::app {

class Recording {
 public:
  /// `file`: a video (.avi, .mp4, .mpeg: through OpenCV) or a printf-style image sequence (view%04d.png);
  /// empty: a recording that records nothing.
  Recording(std::string file, double rate_hz);
  ~Recording();
  Recording(const Recording&) = delete;
  Recording& operator=(const Recording&) = delete;

  bool active() const { return !file_.empty(); }
  void add(const vpImage<unsigned char>& frame);
  void add(const vpImage<vpRGBa>& frame);
  /// Closes it and checks that it was written (the file, or an image sequence's first and last frames);
  /// throws std::runtime_error naming the file otherwise.
  void close();
  /// Closes it without checks, on the way out of a failed run.
  void abandon();

 private:
  template <class Pixel>
  void append(const vpImage<Pixel>& frame);

  std::string file_;
  double rate_hz_;
  std::unique_ptr<vpVideoWriter> writer_;
  long frames_ = 0;
};

}  // namespace clearview::app
