#pragma once
/// \file image_input.h
/// Image files read by the commands (`track`, `calibrate`): their size checked from the header before
/// anything is decoded, every failure naming the file.

#include <string>

template <class Type>
class vpImage;

namespace clearview::app {

/// The largest image side read (px): CameraIntrinsics' own bound, checked from the file's header before
/// it is decoded (docs/decisions.md, "The largest image side read").
inline constexpr unsigned long kMaxImageSideRead = 8192;

/// The size an image file's header announces, read before anything is decoded (PNG's IHDR, the PNM header,
/// JPEG's start-of-frame); false when the header is not one of those or is cut short.
bool imageHeaderSize(const std::string& file, unsigned long& width, unsigned long& height);

/// Reads one image file, its size checked from its header first; throws std::invalid_argument (a size out
/// of bounds) or std::runtime_error (unreadable) naming the file.
void readImage(vpImage<unsigned char>& I, const std::string& file);

}  // namespace clearview::app
