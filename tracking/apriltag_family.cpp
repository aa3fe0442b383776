#include "tracking/apriltag_family.h"

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagCircle21h7.h>
}

#include <stdexcept>

namespace clearview {

TagFamily::TagFamily(const std::string& name) {
  if (name == "36h11") {
    family_ = tag36h11_create();
    destroy_ = tag36h11_destroy;
  } else if (name == "25h9") {
    family_ = tag25h9_create();
    destroy_ = tag25h9_destroy;
  } else if (name == "16h5") {
    family_ = tag16h5_create();
    destroy_ = tag16h5_destroy;
  } else if (name == "circle21h7") {
    family_ = tagCircle21h7_create();
    destroy_ = tagCircle21h7_destroy;
  } else {
    throw std::invalid_argument("tag family '" + name + "' is not supported (36h11, 25h9, 16h5, circle21h7)");
  }
}

TagFamily::~TagFamily() {
  destroy_(family_);
}

int TagFamily::codes() const {
  return static_cast<int>(family_->ncodes);
}

}  // namespace clearview
