// `corral node --trace FILE`: one JSON line per control step, so that a live
// run can be studied step by step beside the world's truth (docs/design.md,
// Formats: node trace).
#pragma once

#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

#include "corral/pipeline/frame_source.h"
#include "corral/pipeline/robot_pipeline.h"

namespace corral {

class NodeTrace {
 public:
  // Nothing, with the reason naming the file, when it cannot be written.
  static std::optional<NodeTrace> Open(const std::filesystem::path& file, std::string* error);

  // The step taken on `frame`: what the robot estimated, decided and claimed,
  // and the truth where the source has it (sim). Lines are flushed, so a run
  // cut short keeps every step it took.
  void Write(const SourceFrame& frame, const RobotStep& step);

 private:
  explicit NodeTrace(std::ofstream out) : out_(std::move(out)) {}
  std::ofstream out_;
};

}  // namespace corral
