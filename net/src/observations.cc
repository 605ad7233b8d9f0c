// FrameDetections <-> corral_Observations, and the receiver's checks.
#include "corral/net/observations.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <utility>

#include <Eigen/Core>

namespace corral::net {
namespace {

// IDL bounds of corral.idl.
constexpr size_t kMaxDetections = 256;
constexpr size_t kMaxBearings = 16;
constexpr size_t kMaxFamily = 32;

using RowMajor3d = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

struct Problem {
  DropReason reason;
  std::string message;
};

const char* KindName(Detection::Kind kind) {
  switch (kind) {
    case Detection::Kind::kTag:
      return "tag";
    case Detection::Kind::kCollar:
      return "collar";
    case Detection::Kind::kGoal:
      return "goal";
  }
  return "?";
}

std::string Where(size_t i, const Detection& d) {
  return "detections[" + std::to_string(i) + "] (" + KindName(d.kind) + " " +
         std::to_string(d.target) + ")";
}

// The checks both sides apply to a frame's content; tolerances from `o`.
std::optional<Problem> CheckContent(const FrameDetections& frame,
                                    const ObservationFilter::Options& o) {
  for (size_t i = 0; i < frame.detections.size(); ++i) {
    const Detection& d = frame.detections[i];
    // Messages are built only on failure: the accepting path allocates none.
    const auto at = [&] { return Where(i, d); };
    const size_t want = d.kind == Detection::Kind::kTag ? 4 : 1;
    if (d.bearings.size() != want)
      return Problem{DropReason::kMalformed,
                     at() + ".bearings: " + std::to_string(d.bearings.size()) + " given, a " +
                         KindName(d.kind) + " has " + std::to_string(want)};
    if (d.bearing_covariances.size() != d.bearings.size())
      return Problem{DropReason::kMalformed,
                     at() +
                         ".bearing_covariances: " + std::to_string(d.bearing_covariances.size()) +
                         " for " + std::to_string(d.bearings.size()) + " bearings"};
    if (!d.pixels.empty() && d.pixels.size() != d.bearings.size())
      return Problem{DropReason::kMalformed, at() + ".pixels: " + std::to_string(d.pixels.size()) +
                                                 " for " + std::to_string(d.bearings.size()) +
                                                 " bearings (give one per bearing or none)"};
    if (d.kind == Detection::Kind::kGoal && d.target != 0)
      return Problem{DropReason::kMalformed, at() + ".target: the goal's is 0"};
    if (d.kind == Detection::Kind::kTag && d.target < 0)
      return Problem{DropReason::kMalformed, at() + ".target: a tag id is >= 0"};
    if (!std::isfinite(d.quality))
      return Problem{DropReason::kNonFinite, at() + ".quality is not finite"};
    for (size_t k = 0; k < d.pixels.size(); ++k)
      if (!d.pixels[k].allFinite())
        return Problem{DropReason::kNonFinite,
                       at() + ".pixels[" + std::to_string(k) + "] is not finite"};
    for (size_t k = 0; k < d.bearings.size(); ++k) {
      const auto b = [&] { return at() + ".bearings[" + std::to_string(k) + "]"; };
      if (!d.bearings[k].allFinite())
        return Problem{DropReason::kNonFinite, b() + " is not finite"};
      const Eigen::Matrix3d& c = d.bearing_covariances[k];
      if (!c.allFinite())
        return Problem{DropReason::kNonFinite,
                       at() + ".bearing_covariances[" + std::to_string(k) + "] is not finite"};
      const double norm = d.bearings[k].norm();
      if (std::abs(norm - 1.0) > o.unit_tolerance) {
        std::ostringstream m;
        m << b() << ": norm " << norm << " is not 1 (tolerance " << o.unit_tolerance << ")";
        return Problem{DropReason::kNonUnitBearing, m.str()};
      }
      if ((c - c.transpose()).cwiseAbs().maxCoeff() > o.symmetry_tolerance ||
          c.diagonal().minCoeff() < 0.0)
        return Problem{DropReason::kBadCovariance,
                       at() + ".bearing_covariances[" + std::to_string(k) +
                           "] is asymmetric or has a negative variance"};
    }
    if (d.range && !std::isfinite(*d.range))
      return Problem{DropReason::kNonFinite, at() + ".range is not finite"};
    if (d.range_sigma && !std::isfinite(*d.range_sigma))
      return Problem{DropReason::kNonFinite, at() + ".range_sigma is not finite"};
    if (d.range && !(*d.range > 0.0))
      return Problem{DropReason::kBadRange, at() + ".range must be > 0 [m]"};
    if (d.range_sigma && !(*d.range_sigma > 0.0))
      return Problem{DropReason::kBadRange, at() + ".range_sigma must be > 0 [m]"};
  }
  return std::nullopt;
}

corral_DetectionKind ToIdl(Detection::Kind kind) {
  switch (kind) {
    case Detection::Kind::kTag:
      return corral_DETECTION_TAG;
    case Detection::Kind::kCollar:
      return corral_DETECTION_COLLAR;
    case Detection::Kind::kGoal:
      return corral_DETECTION_GOAL;
  }
  return corral_DETECTION_TAG;
}

}  // namespace

const char* ToString(DropReason reason) {
  switch (reason) {
    case DropReason::kMalformed:
      return "malformed";
    case DropReason::kNonFinite:
      return "non_finite";
    case DropReason::kNonUnitBearing:
      return "non_unit_bearing";
    case DropReason::kBadCovariance:
      return "bad_covariance";
    case DropReason::kBadRange:
      return "bad_range";
    case DropReason::kUnknownRobot:
      return "unknown_robot";
    case DropReason::kFutureStamp:
      return "future_stamp";
  }
  return "?";
}

uint64_t DropCounts::Total() const {
  uint64_t total = 0;
  for (uint64_t n : by_reason) total += n;
  return total;
}

std::string DropCounts::BriefReport() const {
  std::string out = "dropped " + std::to_string(Total());
  std::string parts;
  for (int r = 0; r < kNumDropReasons; ++r) {
    if (by_reason[r] == 0) continue;
    if (!parts.empty()) parts += ", ";
    parts += std::string(ToString(static_cast<DropReason>(r))) + " " + std::to_string(by_reason[r]);
  }
  return parts.empty() ? out : out + " (" + parts + ")";
}

bool ObservationsMessage::Assign(const FrameDetections& frame, uint32_t seq, std::string* error) {
  auto fail = [error, &frame](std::string message) {
    if (error)
      *error =
          "observations of robot " + std::to_string(frame.observer) + ": " + std::move(message);
    return false;
  };
  if (frame.observer < 0)
    return fail("observer " + std::to_string(frame.observer) + " is negative");
  if (frame.detections.size() > kMaxDetections)
    return fail("detections: " + std::to_string(frame.detections.size()) +
                " exceed the IDL bound " + std::to_string(kMaxDetections));
  size_t pixels = 0;
  size_t bearings = 0;
  for (size_t i = 0; i < frame.detections.size(); ++i) {
    const Detection& d = frame.detections[i];
    if (d.bearings.size() > kMaxBearings || d.pixels.size() > kMaxBearings)
      return fail(Where(i, d) + ": more than " + std::to_string(kMaxBearings) +
                  " bearings or pixels");
    if (d.family.size() > kMaxFamily || d.family.find('\0') != std::string::npos)
      return fail(Where(i, d) + ".family: longer than " + std::to_string(kMaxFamily) +
                  " characters or holds a NUL");
    pixels += d.pixels.size();
    bearings += d.bearings.size();
  }
  if (auto problem = CheckContent(frame, ObservationFilter::Options{}))
    return fail(problem->message);

  // Flat buffers first, pointers after, so no reallocation moves them.
  detections_.assign(frame.detections.size(), corral_Detection{});
  pixels_.resize(pixels);
  bearings_.resize(bearings);
  size_t p = 0;
  size_t b = 0;
  for (size_t i = 0; i < frame.detections.size(); ++i) {
    const Detection& d = frame.detections[i];
    corral_Detection& out = detections_[i];
    out.kind = ToIdl(d.kind);
    out.target = d.target;
    std::memcpy(out.family, d.family.data(), d.family.size());
    out.family[d.family.size()] = '\0';
    out.pixels = {static_cast<uint32_t>(d.pixels.size()), static_cast<uint32_t>(d.pixels.size()),
                  pixels_.data() + p, false};
    for (const Eigen::Vector2d& px : d.pixels) pixels_[p++] = {px.x(), px.y()};
    out.bearings = {static_cast<uint32_t>(d.bearings.size()),
                    static_cast<uint32_t>(d.bearings.size()), bearings_.data() + b, false};
    for (size_t k = 0; k < d.bearings.size(); ++k) {
      corral_Bearing& cb = bearings_[b++];
      cb.x = d.bearings[k].x();
      cb.y = d.bearings[k].y();
      cb.z = d.bearings[k].z();
      Eigen::Map<RowMajor3d>(cb.covariance) = d.bearing_covariances[k];
    }
    out.has_range = d.range.has_value();
    out.range = d.range.value_or(0.0);
    out.has_range_sigma = d.range_sigma.has_value();
    out.range_sigma = d.range_sigma.value_or(0.0);
    out.quality = d.quality;
  }
  sample_.robot_id = static_cast<uint32_t>(frame.observer);
  sample_.header.stamp_ns = frame.stamp.count();
  sample_.header.robot_id = sample_.robot_id;
  sample_.header.seq = seq;
  sample_.detections = {static_cast<uint32_t>(detections_.size()),
                        static_cast<uint32_t>(detections_.size()), detections_.data(), false};
  return true;
}

bool ObservationFilter::Options::IsValid(std::string* error) const {
  auto fail = [error](const char* message) {
    if (error) *error = message;
    return false;
  };
  if (team.empty()) return fail("team: no robot ids");
  if (std::any_of(team.begin(), team.end(), [](int id) { return id <= 0; }))
    return fail("team: robot ids are > 0");
  if (future_tolerance.count() < 0) return fail("future_tolerance must be >= 0");
  if (!(unit_tolerance > 0.0 && unit_tolerance < 0.5))
    return fail("unit_tolerance must be in (0, 0.5)");
  if (!(symmetry_tolerance >= 0.0)) return fail("symmetry_tolerance must be >= 0");
  return true;
}

ObservationFilter::ObservationFilter(Options options) : options_(std::move(options)) {
  std::string error;
  if (!options_.IsValid(&error)) {
    std::fprintf(stderr, "corral::net::ObservationFilter: invalid options: %s\n", error.c_str());
    std::abort();
  }
}

std::optional<FrameDetections> ObservationFilter::Drop(DropReason reason, std::string message) {
  ++dropped_.by_reason[static_cast<int>(reason)];
  last_error_ = std::move(message);
  return std::nullopt;
}

std::optional<FrameDetections> ObservationFilter::Accept(const corral_Observations& s,
                                                         std::chrono::nanoseconds now) {
  const auto from = [&s] { return "observations from robot " + std::to_string(s.robot_id) + ": "; };
  if (s.header.robot_id != s.robot_id)
    return Drop(DropReason::kMalformed,
                from() + "header.robot_id " + std::to_string(s.header.robot_id) + " != robot_id");
  if (s.robot_id > static_cast<uint32_t>(INT_MAX))
    return Drop(DropReason::kUnknownRobot, from() + "robot_id out of range");
  if (s.detections._length > kMaxDetections || (s.detections._length > 0 && !s.detections._buffer))
    return Drop(DropReason::kMalformed, from() + "detections: bad sequence");

  FrameDetections frame;
  frame.stamp = std::chrono::nanoseconds(s.header.stamp_ns);
  frame.observer = static_cast<int>(s.robot_id);
  frame.detections.resize(s.detections._length);
  for (uint32_t i = 0; i < s.detections._length; ++i) {
    const corral_Detection& in = s.detections._buffer[i];
    const auto at = [&from, i] { return from() + "detections[" + std::to_string(i) + "]"; };
    Detection& d = frame.detections[i];
    switch (in.kind) {
      case corral_DETECTION_TAG:
        d.kind = Detection::Kind::kTag;
        break;
      case corral_DETECTION_COLLAR:
        d.kind = Detection::Kind::kCollar;
        break;
      case corral_DETECTION_GOAL:
        d.kind = Detection::Kind::kGoal;
        break;
      default:
        return Drop(DropReason::kMalformed,
                    at() + ".kind: " + std::to_string(in.kind) + " is unknown");
    }
    d.target = in.target;
    if (!std::memchr(in.family, '\0', sizeof(in.family)))
      return Drop(DropReason::kMalformed, at() + ".family is not terminated");
    d.family = in.family;
    if (in.pixels._length > kMaxBearings || in.bearings._length > kMaxBearings ||
        (in.pixels._length > 0 && !in.pixels._buffer) ||
        (in.bearings._length > 0 && !in.bearings._buffer))
      return Drop(DropReason::kMalformed, at() + ": bad pixels or bearings sequence");
    d.pixels.reserve(in.pixels._length);
    for (uint32_t k = 0; k < in.pixels._length; ++k)
      d.pixels.emplace_back(in.pixels._buffer[k].u, in.pixels._buffer[k].v);
    d.bearings.reserve(in.bearings._length);
    d.bearing_covariances.reserve(in.bearings._length);
    for (uint32_t k = 0; k < in.bearings._length; ++k) {
      const corral_Bearing& cb = in.bearings._buffer[k];
      d.bearings.emplace_back(cb.x, cb.y, cb.z);
      d.bearing_covariances.emplace_back(Eigen::Map<const RowMajor3d>(cb.covariance));
    }
    if (in.has_range) d.range = in.range;
    if (in.has_range_sigma) d.range_sigma = in.range_sigma;
    d.quality = in.quality;
  }

  if (auto problem = CheckContent(frame, options_))
    return Drop(problem->reason, from() + problem->message);

  const auto known = [this](int id) {
    return std::find(options_.team.begin(), options_.team.end(), id) != options_.team.end();
  };
  if (!known(frame.observer))
    return Drop(DropReason::kUnknownRobot, from() + "observer is not in the team");
  for (size_t i = 0; i < frame.detections.size(); ++i) {
    const Detection& d = frame.detections[i];
    if (d.kind == Detection::Kind::kCollar && (!known(d.target) || d.target == frame.observer))
      return Drop(DropReason::kUnknownRobot,
                  from() + Where(i, d) + ".target is not a neighbour in the team");
  }
  if (frame.stamp > now + options_.future_tolerance)
    return Drop(DropReason::kFutureStamp,
                from() + "header.stamp_ns " + std::to_string(frame.stamp.count()) + " is " +
                    std::to_string((frame.stamp - now).count()) + " ns after the receiver's clock");
  ++accepted_;
  return frame;
}

}  // namespace corral::net
