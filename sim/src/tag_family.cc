// The AprilTag family owner of the two renderers.
#include "tag_family.h"

#include <utility>

#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>

#include "corral/base/check.h"

namespace corral::sim_internal {

bool TagFamily::Known(const std::string& name) {
  return name == "tag36h11" || name == "tag25h9" || name == "tag16h5";
}

TagFamily::TagFamily(const std::string& name) {
  if (name == "tag36h11") {
    family_ = tag36h11_create();
    destroy_ = tag36h11_destroy;
  } else if (name == "tag25h9") {
    family_ = tag25h9_create();
    destroy_ = tag25h9_destroy;
  } else {
    CORRAL_CHECK(name == "tag16h5", name.c_str());
    family_ = tag16h5_create();
    destroy_ = tag16h5_destroy;
  }
}

TagFamily::TagFamily(TagFamily&& other) noexcept
    : family_(std::exchange(other.family_, nullptr)),
      destroy_(std::exchange(other.destroy_, nullptr)) {}

TagFamily& TagFamily::operator=(TagFamily&& other) noexcept {
  std::swap(family_, other.family_);
  std::swap(destroy_, other.destroy_);
  return *this;
}

TagFamily::~TagFamily() {
  if (family_) destroy_(family_);
}

std::vector<uint8_t> TagFamily::Cells(int id) const {
  CORRAL_CHECK(id >= 0 && id < codes(), "tag id outside the family");
  image_u8_t* im = apriltag_to_image(family_, id);
  const int w = border(), start = (family_->total_width - w) / 2;
  std::vector<uint8_t> cells(w * w);
  for (int y = 0; y < w; ++y) {
    for (int x = 0; x < w; ++x)
      cells[y * w + x] = im->buf[(y + start) * im->stride + x + start] > 127;
  }
  image_u8_destroy(im);
  return cells;
}

}  // namespace corral::sim_internal
