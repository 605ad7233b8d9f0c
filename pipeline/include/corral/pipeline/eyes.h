// One robot's eyes: the team file's looks (scene/team.h) turned into the
// settings of the AprilTag and colour-collar detectors (perception/), run on
// one camera's images, and the team model the estimator starts from.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "corral/base/time.h"
#include "corral/control/geometry.h"
#include "corral/estimation/estimator.h"
#include "corral/perception/async_tag_detector.h"
#include "corral/perception/collar_detector.h"
#include "corral/perception/detection.h"
#include "corral/perception/tag_detector.h"
#include "corral/scene/team.h"

namespace corral {

// The collars robot `observer` looks for: every other robot of the team,
// with its colour (and HSV range when the team file gives one), band and
// body radius (the footprint's circle, or the radius of a polygon's area).
std::vector<CollarSpec> CollarSpecs(const Team& team, int observer);

// The goal marker, when the team's scene has a goal.
std::optional<GoalSpec> GoalMarkerSpec(const Team& team);

// What the estimator knows before it looks: per robot its camera mount
// (robot_from_camera, T_BS), mid-band collar height and footprint; the
// object's tag corners. Robots missing from `mounts` get the team file's
// down-looking camera.
TeamModel MakeTeamModel(const Team& team, const std::map<int, Eigen::Isometry3d>& mounts);

// A robot's eyes see one camera's frames in order, so its tag detector
// tracks (TagDetector::Options::tracking), and with it the collar detector
// (CollarDetector::Options::tracking): same tags, corners and collars, a tag
// or collar appearing away from the tracked ones found within 10 frames.
inline TagDetector::Options EyesTagDefaults() {
  TagDetector::Options o;
  o.tracking.enabled = true;
  return o;
}

struct EyesOptions {
  TagDetector::Options tags = EyesTagDefaults();
  // The tag views chosen from the camera and its mount (RingsForMount: the
  // down-looking rings of the mount's height when it looks down, else the
  // camera's whole field of view), in place of tags.rings. False: tags.rings
  // as given (a caller that knows no mount chooses them itself).
  bool views_from_mount = true;
  // > 0: the whole tag searches run on a worker thread (AsyncTagDetector)
  // and join tracking this many frames after the frame they search, so no
  // frame waits for one; 0: in the frame that needs them. Either way the
  // tags depend on the frames alone.
  int tag_search_lag = 0;  // [frames]
  // The collar detector's settings. Its tracking.enabled is the tags' own
  // (tags.tracking.enabled): the frame's one switch; the rest of its
  // tracking settings are used as given.
  CollarDetector::Options collars;
  // RobotPipeline: after each step the eyes expect the object's tags where
  // the step's estimate puts them (ExpectedTags, Expect), so that a next
  // frame that tracks no tag searches around those instead of every view.
  // False: such a frame searches every view.
  bool expect_tags = true;
  // An expectation is used by the next frame only, and not when that frame
  // comes more than this after the estimate it came from: the robot may
  // have turned past its windows by then [s].
  double expect_max_age = 0.3;
};

class Eyes {
 public:
  // Without a team only tags are looked for (family from options.tags).
  // With one, the tag family is the team's, and the collars of every other
  // robot and the goal marker are looked for. The tag views follow
  // robot_from_camera (options.views_from_mount). Nothing, with the reason
  // in *error, when a detector refuses the camera, mount or settings.
  static std::optional<Eyes> Create(const Camera& camera,
                                    const Eigen::Isometry3d& robot_from_camera, const Team* team,
                                    int observer, const EyesOptions& options, std::string* error);

  // Every detection in one 8-bit image of the camera's size: tags, then
  // collars and the goal. With tag tracking (the default) the frames must
  // come in order; ResetTracking before an unrelated one. False, with the reason in *error and
  // *frame unchanged, for an image the tag detector refuses. Collars need colour: on a grey image
  // (one channel, or B = G = R everywhere) the tags are kept and the collar detector's reason goes
  // to *collar_note when given. With `times`, how long the tags and the collars took [ms].
  struct SeeTimes {
    double tags_ms = 0, collars_ms = 0;
  };
  bool See(const cv::Mat& image, Nanoseconds stamp, FrameDetections* frame, std::string* error,
           std::string* collar_note = nullptr, SeeTimes* times = nullptr);

  void ResetTracking();
  // Where the next frame's tags are expected by an estimate at `stamp`
  // (TagDetector::Expect and AsyncTagDetector::Expect), for a frame that
  // tracks none: used by the next See, when its frame is stamped within
  // expect_max_age after `stamp`, and forgotten there either way.
  void Expect(std::vector<TagDetector::ExpectedTag> tags, Nanoseconds stamp);
  // The detector of the frames (with tag_search_lag, the tracking one).
  const TagDetector& tag_detector() const { return async_tags_ ? async_tags_->tracker() : *tags_; }
  // With tag_search_lag, the asynchronous detector; else null.
  const AsyncTagDetector* async_tag_detector() const {
    return async_tags_ ? &*async_tags_ : nullptr;
  }
  const Camera& camera() const { return tag_detector().camera(); }
  int observer() const { return observer_; }
  bool looks_for_collars() const { return collars_.has_value(); }

 private:
  Eyes(int observer, std::optional<TagDetector> tags, std::optional<AsyncTagDetector> async_tags,
       std::optional<CollarDetector> collars, Nanoseconds expect_max_age)
      : observer_(observer),
        tags_(std::move(tags)),
        async_tags_(std::move(async_tags)),
        collars_(std::move(collars)),
        expect_max_age_(expect_max_age) {}
  int observer_;
  std::optional<TagDetector> tags_;  // one of the two
  std::optional<AsyncTagDetector> async_tags_;
  std::optional<CollarDetector> collars_;
  Nanoseconds expect_max_age_;
  std::optional<std::vector<TagDetector::ExpectedTag>> expected_;  // Expect's, for the next See
  Nanoseconds expected_at_{0};                                     // its estimate's stamp
};

// The goal marker's centre on the floor in the robot frame, from the frame's
// goal detection (its bearing's ray through the mount meets the floor);
// nothing when the frame has none or it points at or above the horizon.
std::optional<Vec2> GoalInRobotFrame(const FrameDetections& frame,
                                     const Eigen::Isometry3d& robot_from_camera);

// The object's tags where `estimate` puts them for a camera at
// robot_from_camera on robot i (the estimate's origin): the tags of
// model.object_tags whose front faces the camera, each margin three standard
// deviations of the object's pose seen from the camera. Nothing (search as
// without an estimate) when the object is not freshly estimated, or its
// position is uncertain beyond 3 sigma = max_position [m] or its orientation
// beyond 3 sigma = max_theta [rad].
std::optional<std::vector<TagDetector::ExpectedTag>> ExpectedTags(
    const TeamEstimate& estimate, const TeamModel& model,
    const Eigen::Isometry3d& robot_from_camera, double max_position = 0.05, double max_theta = 0.1);

// A copy of `image` (BGR) with every detection drawn: tag outlines with
// their id and first corner marked, collar centres with robot id and range,
// the goal marker.
cv::Mat DrawDetections(const cv::Mat& image, const FrameDetections& frame);

}  // namespace corral
