// Scene files (docs/design.md, Formats): an object, a team of robots, an optional
// rotation interval and goal, read from YAML documents and validated, with
// errors that name the file, the document, the field and the reason.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "corral/control/closure.h"
#include "corral/control/footprint.h"
#include "corral/control/geometry.h"

namespace corral {

// What a scene says its verdicts should be (extension key `expect:`); the
// demo checks them, so the shipped examples double as known answers.
struct SceneExpectation {
  std::optional<bool> caged;
  std::optional<bool> exact;
  std::optional<bool> exact_interval;
};

struct Scene {
  std::string name;                       // `name:`, or "<file stem>#<document>" when absent
  Footprint object = Footprint::Point();  // body frame: a polygon or a circle
  Pose2 object_pose;                      // world_from_object
  std::vector<Robot> robots;              // input order; ids unique, at least two
  // Absolute object orientations [rad]; contains object_pose.theta.
  std::optional<RotationInterval> rotation;
  std::optional<Vec2> goal;  // world frame [m]
  SceneExpectation expect;

  // The rotation interval, or the single slice at the object's orientation.
  RotationInterval Interval() const {
    return rotation ? *rotation : RotationInterval::Fixed(object_pose.theta);
  }
};

// A refused document (or file) or a warning. Rendered by Message() as
// "FILE:LINE:COLUMN: document K: FIELD: REASON" (line and column 1-based,
// omitted when unknown; "document K" omitted for the whole file).
struct SceneError {
  std::string file;
  int document = 0;   // 1-based; 0 means the file as a whole
  std::string field;  // path such as "robots[2].footprint.polygon"; may be empty
  std::string reason;
  int line = 0;    // 1-based; 0 unknown
  int column = 0;  // 1-based; 0 unknown

  std::string Message() const;
};

// One document of a scene file: either a scene or the error that refused it.
struct SceneDocument {
  int document = 0;  // 1-based, counting every `---`-separated document
  std::optional<Scene> scene;
  std::optional<SceneError> error;
  std::vector<SceneError> warnings;  // unknown keys, ignored
};

// Parses and validates every document of `text`; `file` names it in messages
// and in default scene names. Empty documents (a trailing `---`) are skipped.
// A YAML syntax error refuses only the document it is in. A text without any
// document gives one entry with document 0 and an error.
std::vector<SceneDocument> ParseScenes(std::string_view text, const std::string& file);

// Reads the file and parses it as ParseScenes does; an unreadable file gives
// one entry with document 0 and an error.
std::vector<SceneDocument> LoadScenes(const std::filesystem::path& path);

}  // namespace corral
