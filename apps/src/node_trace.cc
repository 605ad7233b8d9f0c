#include "node_trace.h"

#include <cmath>

#include "json_writer.h"

namespace corral {
namespace {

void WritePose(JsonWriter& j, const Pose2& p) {
  j.BeginArray().Number(p.t.x()).Number(p.t.y()).Number(p.theta).EndArray();
}

void WriteConstraint(JsonWriter& j, const char* key, const PairConstraint& c) {
  j.Key(key).Number(c.value);
}

}  // namespace

std::optional<NodeTrace> NodeTrace::Open(const std::filesystem::path& file, std::string* error) {
  std::ofstream out(file, std::ios::trunc);
  if (!out) {
    *error = "--trace " + file.string() + ": cannot be written";
    return std::nullopt;
  }
  return NodeTrace(std::move(out));
}

void NodeTrace::Write(const SourceFrame& frame, const RobotStep& step) {
  JsonWriter j;
  j.BeginObject().Key("t").Number(static_cast<double>(step.stamp.count()) * 1e-9, 12);
  if (step.control) {
    const ControllerOutput& u = *step.control;
    j.Key("mode").String(ToString(u.mode));
    j.Key("u").BeginArray().Number(u.u.x()).Number(u.u.y()).EndArray();
    j.Key("closure").Bool(u.closure_achieved);
    j.Key("left").Int(u.left_id).Key("right").Int(u.right_id);
    // The constraints' values [m] (negative: satisfied), on the estimates and
    // as vouched for (tightened by the neighbours' uncertainty and age).
    WriteConstraint(j, "g_left", u.closure.left);
    WriteConstraint(j, "g_right", u.closure.right);
    WriteConstraint(j, "vouched_left", u.vouched.left);
    WriteConstraint(j, "vouched_right", u.vouched.right);
    j.Key("interval")
        .BeginArray()
        .Number(u.interval.theta_min)
        .Number(u.interval.theta_max)
        .EndArray();
    j.Key("blocked_by").Int(u.blocked_by);
  } else {
    j.Key("mode").String("Stopped");
  }
  j.Key("goal_source").String(ToString(step.goal_source));
  if (step.goal)
    j.Key("goal").BeginArray().Number(step.goal->x()).Number(step.goal->y()).EndArray();
  const TeamEstimate& e = step.estimate;
  if (e.object) {
    j.Key("object")
        .BeginArray()
        .Number(e.object->position.x())
        .Number(e.object->position.y())
        .Number(e.object->theta)
        .EndArray();
    j.Key("object_fresh").Bool(e.object_fresh);
    j.Key("sigma_theta").Number(e.object->sigma_theta);
  }
  j.Key("neighbours").BeginArray();
  for (const NeighbourEstimate& n : e.neighbours) {
    j.BeginObject().Key("id").Int(n.estimate.robot.id).Key("pose");
    WritePose(j, n.estimate.robot.pose);
    j.Key("age").Number(static_cast<double>((step.stamp - n.estimate.stamp).count()) * 1e-9);
    const Eigen::Matrix3d& c = n.estimate.covariance;
    j.Key("sigma_xy").Number(std::sqrt(std::max(0.0, c(0, 0) + c(1, 1))));
    j.EndObject();
  }
  j.EndArray().Key("shared_frames").Int(step.shared_frames);
  if (!step.unheard.empty()) {
    j.Key("unheard").BeginArray();
    for (int id : step.unheard) j.Int(id);
    j.EndArray();
  }
  if (!step.enclosing.empty()) {
    j.Key("enclosing").BeginArray();
    for (int id : step.enclosing) j.Int(id);
    j.EndArray();
  }
  if (step.stopped_for_lost) j.Key("stopped_for_lost").Bool(true);
  if (step.stopped_for_unheard) j.Key("stopped_for_unheard").Bool(true);
  // Truth (a simulated camera's): the robot and the object in the world.
  if (frame.self) {
    j.Key("truth_self");
    WritePose(j, *frame.self);
  }
  if (frame.object) {
    j.Key("truth_object");
    WritePose(j, *frame.object);
  }
  out_ << j.EndObject().str() << std::endl;
}

}  // namespace corral
