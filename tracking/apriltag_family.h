#pragma once
/// \file apriltag_family.h
/// One of Debian's libapriltag tag families, owned: the detector decodes with it, the renderer draws its
/// bitmaps. The families are those ViSP 3.5 also knows (its recorded data and tools use them).

#include <string>

struct apriltag_family;

namespace clearview {

class TagFamily {
 public:
  /// `name`: 36h11 | 25h9 | 16h5 | circle21h7; throws std::invalid_argument naming it otherwise.
  explicit TagFamily(const std::string& name);
  ~TagFamily();
  TagFamily(const TagFamily&) = delete;
  TagFamily& operator=(const TagFamily&) = delete;

  apriltag_family* get() const { return family_; }
  /// Number of codes: valid tag ids are 0 .. codes() - 1.
  int codes() const;

 private:
  apriltag_family* family_ = nullptr;
  void (*destroy_)(apriltag_family*) = nullptr;
};

}  // namespace clearview
