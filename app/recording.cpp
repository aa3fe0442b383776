#include "app/recording.h"

#include "app/output_files.h"

#include <visp3/core/vpImage.h>
#include <visp3/io/vpVideoWriter.h>

#include <filesystem>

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
    writer_ = std::make_unique<vpVideoWriter>();
    writer_->setFileName(file_);
    writer_->setFramerate(rate_hz_);
    if (std::filesystem::path(file_).extension() == ".avi")
      writer_->setCodec(cv::VideoWriter::fourcc('M', 'J', 'P', 'G'));
    writer_->open(image);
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
  writer_->close();
  writer_.reset();
}

}  // namespace clearview::app
