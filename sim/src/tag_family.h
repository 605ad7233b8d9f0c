// Private to corral_sim: the owner of an AprilTag family, shared by the ray
// caster and the POV-Ray scene writer so both print the same cells.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <apriltag/apriltag.h>

namespace corral::sim_internal {

// Owns one tagXXhYY family (its _create / _destroy pair); move-only.
class TagFamily {
 public:
  // Whether name is one of the families the renderers print: tag36h11,
  // tag25h9, tag16h5.
  static bool Known(const std::string& name);

  // Precondition: Known(name).
  explicit TagFamily(const std::string& name);
  TagFamily(TagFamily&& other) noexcept;
  TagFamily& operator=(TagFamily&& other) noexcept;
  TagFamily(const TagFamily&) = delete;
  TagFamily& operator=(const TagFamily&) = delete;
  ~TagFamily();

  int codes() const { return static_cast<int>(family_->ncodes); }
  int border() const { return family_->width_at_border; }

  // The border()^2 cells of the black-bordered square of tag id, row by row
  // from the top-left, 1 for white (apriltag_to_image's pattern).
  // Precondition: 0 <= id < codes().
  std::vector<uint8_t> Cells(int id) const;

 private:
  apriltag_family_t* family_ = nullptr;
  void (*destroy_)(apriltag_family_t*) = nullptr;
};

}  // namespace corral::sim_internal
