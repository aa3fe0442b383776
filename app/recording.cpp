#include "app/recording.h"

#include "app/output_files.h"

#include <visp3/core/vpImage.h>
#include <visp3/io/vpVideoWriter.h>

#include <filesystem>
#include <stdexcept>

namespace clearview::app {

Recording::Recording(std::string file, double rate_hz) : file_(std::move(file)), rate_hz_(rate_hz) {}

Recording::~Recording() {
  abandon();
}

template <class Pixel>
void Recording::append(const vpImage<Pixel>& frame) {
  if (!active()) return;
  // vpVideoWriter takes non-const images but does not modify them.
  auto& image = const_cast<vpImage<Pixel>&>(frame);
  if (!writer_) {
    // Kept only once open: vpVideoWriter::close() throws on a writer that never opened.
    auto writer = std::make_unique<vpVideoWriter>();
    writer->setFileName(file_);
    writer->setFramerate(rate_hz_);
    if (std::filesystem::path(file_).extension() == ".avi")
      writer->setCodec(cv::VideoWriter::fourcc('M', 'J', 'P', 'G'));
    try {
      writer->open(image);
    } catch (const std::exception& e) {
      throw std::runtime_error(file_ + ": cannot write the recording: " + e.what());
    }
    writer_ = std::move(writer);
  }
  writer_->saveFrame(image);
  ++frames_;
}

void Recording::add(const vpImage<unsigned char>& frame) {
  append(frame);
}

void Recording::add(const vpImage<vpRGBa>& frame) {
  append(frame);
}

void Recording::close() {
  if (!writer_) return;
  writer_->close();
  writer_.reset();
  if (!isFramePattern(file_)) {
    checkWritten(file_);
    return;
  }
  checkWritten(frameFileName(file_, 0));
  checkWritten(frameFileName(file_, frames_ - 1));
}

void Recording::abandon() {
  if (!writer_) return;
  try {
    writer_->close();
  } catch (const std::exception&) {
    // On the way out of a failed run: what went wrong was reported already.
  }
  writer_.reset();
}

}  // namespace clearview::app
