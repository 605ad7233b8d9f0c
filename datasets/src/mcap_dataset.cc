// A recorded dataset exported to an MCAP file and imported from one, with
// the ROS 2 topic map of docs/design.md, Formats.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "corral/datasets/mcap.h"
#include "corral/datasets/ros2_messages.h"
#include "corral/perception/mount.h"
#include "corral/scene/team.h"

namespace corral {
namespace fs = std::filesystem;
namespace {

constexpr char kSchemaEncoding[] = "ros2msg";
constexpr char kMessageEncoding[] = "cdr";
constexpr char kTeamAttachment[] = "corral/team.yaml";
constexpr char kFilesPrefix[] = "corral/files/";

std::string SensorAttachment(int robot) {
  return "corral/robot" + std::to_string(robot) + "/sensor.yaml";
}

std::optional<std::vector<uint8_t>> ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::vector<uint8_t> b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return std::nullopt;
  return b;
}

// The CameraInfo of a sensor: k and p from the focal lengths and principal
// point; distortion_model "plumb_bob" (d = k1 k2 p1 p2 k3) for a pinhole
// camera, else Kalibr's model names "<camera_model>-<distortion_model>"
// with d = the intrinsics before the focal lengths (omni: xi; ds: xi,
// alpha) followed by the distortion coefficients.
ros2::CameraInfo CameraInfoOf(const CameraSensor& s, const ros2::Header& header) {
  ros2::CameraInfo info;
  info.header = header;
  info.width = static_cast<uint32_t>(s.width);
  info.height = static_cast<uint32_t>(s.height);
  const size_t lead = s.intrinsics.size() >= 4 ? s.intrinsics.size() - 4 : 0;
  if (s.intrinsics.size() >= 4) {
    const double fu = s.intrinsics[lead], fv = s.intrinsics[lead + 1];
    const double pu = s.intrinsics[lead + 2], pv = s.intrinsics[lead + 3];
    info.k = {fu, 0, pu, 0, fv, pv, 0, 0, 1};
    info.p = {fu, 0, pu, 0, 0, fv, pv, 0, 0, 0, 1, 0};
  }
  info.r = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  if (s.camera_model == "pinhole") {
    info.distortion_model = "plumb_bob";
    info.d = {0, 0, 0, 0, 0};
    if (s.distortion_model == "radtan") {
      std::copy_n(s.distortion_coefficients.begin(),
                  std::min<size_t>(4, s.distortion_coefficients.size()), info.d.begin());
    }
  } else {
    info.distortion_model = s.camera_model + "-" + s.distortion_model;
    info.d.assign(s.intrinsics.begin(), s.intrinsics.begin() + static_cast<long>(lead));
    info.d.insert(info.d.end(), s.distortion_coefficients.begin(), s.distortion_coefficients.end());
  }
  return info;
}

// A pinhole sensor from a plain CameraInfo ("plumb_bob" with k3 = 0, or no
// distortion): Kalibr's pinhole-radtan. nullopt for any other model.
std::optional<CameraSensor> SensorOf(const ros2::CameraInfo& info) {
  const bool plumb_bob = info.distortion_model == "plumb_bob" &&
                         (info.d.size() == 4 || (info.d.size() == 5 && info.d[4] == 0.0));
  const bool none = info.d.empty() ||
                    std::all_of(info.d.begin(), info.d.end(), [](double v) { return v == 0.0; });
  if (!plumb_bob && !none) return std::nullopt;
  if (info.k[0] <= 0 || info.k[4] <= 0 || info.width == 0 || info.height == 0) return std::nullopt;
  CameraSensor s;
  s.camera_model = "pinhole";
  s.intrinsics = {info.k[0], info.k[4], info.k[2], info.k[5]};
  s.width = static_cast<int>(info.width);
  s.height = static_cast<int>(info.height);
  if (plumb_bob && !none) {
    s.distortion_model = "radtan";
    s.distortion_coefficients.assign(info.d.begin(), info.d.begin() + 4);
  }
  return s;
}

// The planar pose (docs/design.md, Formats) as a PoseStamped: yaw about z.
ros2::PoseStamped PoseOf(const GroundTruthSample& g) {
  ros2::PoseStamped p;
  p.header.stamp = ros2::ToTime(g.stamp);
  p.header.frame_id = "world";
  p.position = {g.pose.t.x(), g.pose.t.y(), 0.0};
  p.orientation = {0.0, 0.0, std::sin(g.pose.theta / 2), std::cos(g.pose.theta / 2)};
  return p;
}

// The yaw of a quaternion (x, y, z, w), in (-pi, pi].
double Yaw(const std::array<double, 4>& q) {
  const auto [x, y, z, w] = q;
  return std::atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
}

bool Refuse(std::string* error, const std::string& why) {
  if (error) *error = why;
  return false;
}

}  // namespace

bool McapExportOptions::IsValid(std::string* error) const {
  McapWriter::Options w;
  w.chunk_size = chunk_size;
  return w.IsValid(error);
}

bool ExportMcap(const fs::path& dataset_dir, const fs::path& file, const McapExportOptions& options,
                McapTransferSummary* summary, std::string* error) {
  if (!options.IsValid(error)) return false;
  std::vector<DatasetProblem> problems;
  const auto dataset = Dataset::Open(dataset_dir, &problems);
  if (!dataset) {
    std::string why = dataset_dir.string() + ": cannot be opened";
    for (const DatasetProblem& p : problems) why += "\n" + p.Message();
    return Refuse(error, why);
  }
  McapWriter::Options writer_options;
  writer_options.chunk_size = options.chunk_size;
  auto writer = McapWriter::Create(file, writer_options, error);
  if (!writer) return false;

  // The dataset's own files first, so that an importer has the team and the
  // sensors before any frame.
  auto attach = [&](const fs::path& path, const std::string& name, const std::string& media_type) {
    const auto bytes = ReadBytes(path);
    if (!bytes) return Refuse(error, path.string() + ": cannot be read");
    writer->AddAttachment({0, 0, name, media_type, *bytes});
    return true;
  };
  if (!attach(dataset_dir / "team.yaml", kTeamAttachment, "application/yaml")) return false;
  const std::vector<int> robots = dataset->Robots();
  for (int robot : robots) {
    if (!attach(CameraFolder(dataset_dir, robot) / "sensor.yaml", SensorAttachment(robot),
                "application/yaml")) {
      return false;
    }
  }
  std::vector<fs::path> extra;
  for (const auto& entry : fs::directory_iterator(dataset_dir)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_regular_file() && name != "team.yaml" && name != "groundtruth.csv" &&
        name[0] != '.') {
      extra.push_back(entry.path());
    }
  }
  std::sort(extra.begin(), extra.end());
  for (const fs::path& p : extra) {
    const std::string ext = p.extension().string();
    const std::string type = ext == ".yaml"  ? "application/yaml"
                             : ext == ".csv" ? "text/csv"
                             : ext == ".md"  ? "text/markdown"
                                             : "application/octet-stream";
    if (!attach(p, kFilesPrefix + p.filename().string(), type)) return false;
  }

  const uint16_t image_schema = writer->AddSchema(ros2::CompressedImage::kName, kSchemaEncoding,
                                                  ros2::Definition(ros2::CompressedImage{}));
  const uint16_t info_schema = writer->AddSchema(ros2::CameraInfo::kName, kSchemaEncoding,
                                                 ros2::Definition(ros2::CameraInfo{}));
  std::map<int, std::pair<uint16_t, uint16_t>> robot_channels;  // image, camera_info
  size_t total = 0;
  for (int robot : robots) {
    const std::string ns = "/robot" + std::to_string(robot);
    robot_channels[robot] = {
        writer->AddChannel(image_schema, ns + "/image_raw/compressed", kMessageEncoding),
        writer->AddChannel(info_schema, ns + "/camera_info", kMessageEncoding)};
    total += dataset->Frames(robot).size();
  }
  std::vector<GroundTruthSample> truth = dataset->GroundTruth();
  std::stable_sort(truth.begin(), truth.end(),
                   [](const auto& a, const auto& b) { return a.stamp < b.stamp; });
  std::map<std::string, uint16_t> truth_channels;
  if (!truth.empty()) {
    const uint16_t pose_schema = writer->AddSchema(ros2::PoseStamped::kName, kSchemaEncoding,
                                                   ros2::Definition(ros2::PoseStamped{}));
    for (const GroundTruthSample& g : truth) {
      if (!truth_channels.count(g.entity)) {
        truth_channels[g.entity] =
            writer->AddChannel(pose_schema, "/groundtruth/" + g.entity, kMessageEncoding);
      }
    }
  }

  size_t next_truth = 0;
  auto write_truth_until = [&](std::optional<Nanoseconds> t) {
    for (; next_truth < truth.size() && (!t || truth[next_truth].stamp <= *t); ++next_truth) {
      const GroundTruthSample& g = truth[next_truth];
      if (g.stamp.count() < 0) {
        return Refuse(error, (dataset_dir / "groundtruth.csv").string() + ": stamp " +
                                 std::to_string(g.stamp.count()) +
                                 " ns is negative (MCAP log times are unsigned)");
      }
      const auto t_ns = static_cast<uint64_t>(g.stamp.count());
      writer->AddMessage(truth_channels.at(g.entity), t_ns, t_ns, ros2::Encode(PoseOf(g)));
    }
    return true;
  };
  size_t done = 0;
  Dataset::Stream stream = dataset->MergedFrames();
  while (const auto frame = stream.Next()) {
    if (!write_truth_until(frame->stamp)) return false;
    if (frame->stamp.count() < 0) {
      return Refuse(error, frame->image.string() + ": stamp " +
                               std::to_string(frame->stamp.count()) +
                               " ns is negative (MCAP log times are unsigned)");
    }
    ros2::CompressedImage image;
    image.header.stamp = ros2::ToTime(frame->stamp);
    image.header.frame_id = "robot" + std::to_string(frame->robot) + "/cam0";
    image.format = "png";
    auto bytes = ReadBytes(frame->image);
    if (!bytes) return Refuse(error, frame->image.string() + ": cannot be read");
    image.data = std::move(*bytes);
    const auto t_ns = static_cast<uint64_t>(frame->stamp.count());
    const auto [image_channel, info_channel] = robot_channels.at(frame->robot);
    writer->AddMessage(image_channel, t_ns, t_ns, ros2::Encode(image));
    writer->AddMessage(info_channel, t_ns, t_ns,
                       ros2::Encode(CameraInfoOf(dataset->Sensor(frame->robot), image.header)));
    ++done;
    if (options.progress) options.progress(done, total);
  }
  if (!write_truth_until(std::nullopt)) return false;
  if (!writer->Finish(error)) return false;
  if (summary) {
    summary->frames = done;
    summary->ground_truth = truth.size();
    std::error_code ec;
    summary->bytes = fs::file_size(file, ec);
  }
  return true;
}

bool McapImportOptions::IsValid(std::string* error) const {
  for (const auto& [robot, sensor] : cameras) {
    if (robot < 0) return Refuse(error, "camera for robot " + std::to_string(robot) + ": bad id");
    if (sensor.width <= 0 || sensor.height <= 0) {
      return Refuse(error, "camera for robot " + std::to_string(robot) + ": no resolution");
    }
  }
  if (camera && (camera->width <= 0 || camera->height <= 0)) {
    return Refuse(error, "camera: no resolution");
  }
  return true;
}

namespace {

// What a channel of the topic map is.
struct TopicRole {
  enum Kind { kOther, kImage, kCompressed, kCameraInfo, kTruth } kind = kOther;
  int robot = 0;
  std::string entity;  // kTruth
};

TopicRole RoleOf(const std::string& topic) {
  static const std::regex kRobot(
      R"(^/robot(\d{1,9})/(image_raw|image_raw/compressed|camera_info)$)");
  static const std::regex kTruth(R"(^/groundtruth/(object|robot\d{1,9})$)");
  std::smatch m;
  TopicRole role;
  if (std::regex_match(topic, m, kRobot)) {
    role.robot = std::stoi(m[1]);
    role.kind = m[2] == "image_raw"     ? TopicRole::kImage
                : m[2] == "camera_info" ? TopicRole::kCameraInfo
                                        : TopicRole::kCompressed;
  } else if (std::regex_match(topic, m, kTruth)) {
    role.kind = TopicRole::kTruth;
    role.entity = m[1];
  }
  return role;
}

const char* TypeOf(TopicRole::Kind kind) {
  switch (kind) {
    case TopicRole::kImage:
      return ros2::Image::kName;
    case TopicRole::kCompressed:
      return ros2::CompressedImage::kName;
    case TopicRole::kCameraInfo:
      return ros2::CameraInfo::kName;
    case TopicRole::kTruth:
      return ros2::PoseStamped::kName;
    case TopicRole::kOther:
      break;
  }
  return "";
}

// The schema name without "msg/": rosbag2 writes pkg/msg/Name, ROS 1 era
// tools pkg/Name.
std::string Plain(const std::string& type) {
  const size_t at = type.find("/msg/");
  return at == std::string::npos ? type : type.substr(0, at) + type.substr(at + 4);
}

// An Image message as a cv::Mat the PNG writer takes (grey or BGR).
bool ImageToMat(const ros2::Image& m, cv::Mat* out, std::string* error) {
  const int channels = m.encoding == "mono8"                            ? 1
                       : (m.encoding == "rgb8" || m.encoding == "bgr8") ? 3
                                                                        : 0;
  if (channels == 0) {
    return Refuse(error, "encoding '" + m.encoding + "' is not read (mono8, rgb8 or bgr8)");
  }
  if (m.width == 0 || m.height == 0 || m.step < uint64_t{m.width} * channels ||
      m.data.size() < uint64_t{m.step} * m.height) {
    return Refuse(error, "image " + std::to_string(m.width) + "x" + std::to_string(m.height) +
                             " with step " + std::to_string(m.step) + " needs more than its " +
                             std::to_string(m.data.size()) + " bytes");
  }
  const cv::Mat view(static_cast<int>(m.height), static_cast<int>(m.width),
                     channels == 1 ? CV_8UC1 : CV_8UC3, const_cast<uint8_t*>(m.data.data()),
                     m.step);
  if (m.encoding == "rgb8") {
    out->create(view.size(), CV_8UC3);
    const int from_to[] = {0, 2, 1, 1, 2, 0};
    cv::mixChannels(&view, 1, out, 1, from_to, 3);
  } else {
    *out = view.clone();
  }
  return true;
}

bool StartsWith(const std::vector<uint8_t>& b, std::initializer_list<uint8_t> prefix) {
  return b.size() >= prefix.size() && std::equal(prefix.begin(), prefix.end(), b.begin());
}

}  // namespace

bool ImportMcap(const fs::path& file, const fs::path& out_dir, const McapImportOptions& options,
                McapTransferSummary* summary, std::string* error) {
  if (!options.IsValid(error)) return false;
  const std::string where = file.string() + ": ";

  // Pass 1: channels, attachments, camera infos, ground truth, frame counts.
  std::map<uint16_t, std::string> schema_names;
  std::map<uint16_t, TopicRole> roles;  // by channel id, topics of the map only
  std::map<int, std::string> image_topics;
  std::set<std::string> topics;
  std::map<std::string, std::vector<uint8_t>> attachments;
  std::map<int, ros2::CameraInfo> infos;
  struct Span {
    size_t frames = 0;
    uint64_t first = 0, last = 0;
  };
  std::map<int, Span> spans;
  std::vector<GroundTruthSample> truth;
  McapVisitor scan;
  scan.schema = [&](const McapSchema& s, std::string*) {
    schema_names[s.id] = s.name;
    return true;
  };
  scan.channel = [&](const McapChannel& c, std::string* why) {
    topics.insert(c.topic);
    const TopicRole role = RoleOf(c.topic);
    if (role.kind == TopicRole::kOther) return true;
    const std::string expected = TypeOf(role.kind);
    const auto schema = schema_names.find(c.schema_id);
    const std::string type = schema == schema_names.end() ? "" : schema->second;
    if (Plain(type) != Plain(expected)) {
      return Refuse(why, "schema '" + type + "' is not " + expected);
    }
    if (c.message_encoding != kMessageEncoding) {
      return Refuse(why, "message encoding '" + c.message_encoding + "' is not cdr");
    }
    if (role.kind == TopicRole::kImage || role.kind == TopicRole::kCompressed) {
      const auto [it, fresh] = image_topics.emplace(role.robot, c.topic);
      if (!fresh && it->second != c.topic) {
        return Refuse(why, "robot " + std::to_string(role.robot) + " has two image topics, " +
                               it->second + " and " + c.topic + " (one per robot)");
      }
    }
    roles[c.id] = role;
    return true;
  };
  scan.attachment = [&](const McapAttachment& a, std::string*) {
    attachments[a.name] = a.data;
    return true;
  };
  scan.message = [&](const McapMessage& m, const McapChannel& c, std::string* why) {
    const auto role = roles.find(c.id);
    if (role == roles.end()) return true;
    const TopicRole& r = role->second;
    if (r.kind == TopicRole::kImage || r.kind == TopicRole::kCompressed) {
      Span& s = spans[r.robot];
      if (s.frames++ == 0) s.first = m.log_time;
      s.last = m.log_time;
    } else if (r.kind == TopicRole::kCameraInfo && !infos.count(r.robot)) {
      ros2::CameraInfo info;
      if (!ros2::Decode(m.data, &info, why)) return false;
      infos[r.robot] = info;
    } else if (r.kind == TopicRole::kTruth) {
      ros2::PoseStamped p;
      if (!ros2::Decode(m.data, &p, why)) return false;
      truth.push_back({ros2::FromTime(p.header.stamp), r.entity,
                       Pose2(p.position[0], p.position[1], Yaw(p.orientation))});
    }
    return true;
  };
  McapSummary read;
  if (!ReadMcap(file, scan, &read, error)) return false;
  if (spans.empty()) {
    std::string list;
    for (const std::string& t : topics) list += (list.empty() ? "" : ", ") + t;
    return Refuse(error, where +
                             "no image topic /robot<ID>/image_raw or "
                             "/robot<ID>/image_raw/compressed with messages (its topics: " +
                             (list.empty() ? "none" : list) + ")");
  }
  for (const auto& [robot, sensor] : options.cameras) {
    if (!spans.count(robot)) {
      return Refuse(error, where + "--camera " + std::to_string(robot) + "=...: robot " +
                               std::to_string(robot) +
                               " has no image topic with messages in the file");
    }
  }
  std::string team;
  if (options.team_yaml) {
    team = *options.team_yaml;
  } else if (const auto a = attachments.find(kTeamAttachment); a != attachments.end()) {
    team.assign(a->second.begin(), a->second.end());
  } else {
    return Refuse(error, where + "no team: give --team team.yaml (the file has no " +
                             kTeamAttachment + " attachment)");
  }

  auto writer = DatasetWriter::Create(out_dir, team, error);
  if (!writer) return false;
  size_t total = 0;
  for (const auto& [robot, span] : spans) {
    std::optional<CameraSensor> sensor;
    if (const auto c = options.cameras.find(robot); c != options.cameras.end()) {
      sensor = c->second;
    } else if (options.camera) {
      sensor = options.camera;
    } else if (const auto a = attachments.find(SensorAttachment(robot)); a != attachments.end()) {
      // LoadSensor reads a file: the attachment goes through one in the
      // writer's temporary folder.
      const fs::path tmp = writer->temporary_dir() / (".sensor-" + std::to_string(robot) + ".yaml");
      {
        std::ofstream out(tmp, std::ios::binary);
        out.write(reinterpret_cast<const char*>(a->second.data()),
                  static_cast<std::streamsize>(a->second.size()));
      }
      std::vector<DatasetProblem> problems;
      sensor = LoadSensor(tmp, &problems);
      std::error_code ec;
      fs::remove(tmp, ec);
      if (!sensor) {
        std::string why = where + "Attachment '" + a->first + "': not a sensor.yaml";
        for (const DatasetProblem& p : problems) why += "; " + p.message;
        return Refuse(error, why);
      }
    } else if (const auto i = infos.find(robot); i != infos.end()) {
      sensor = SensorOf(i->second);
      if (!sensor) {
        return Refuse(error, where + "robot " + std::to_string(robot) +
                                 ": its CameraInfo's distortion model '" +
                                 i->second.distortion_model +
                                 "' is not plain pinhole; give --camera " + std::to_string(robot) +
                                 "=sensor.yaml");
      }
      // A CameraInfo says nothing of the mount: the team file's camera
      // (robots[].camera, down-looking at its height), as replay assumes for
      // a robot without T_BS.
      const std::vector<TeamDocument> teams = ParseTeams(team, "team.yaml");
      if (const RobotLook* look =
              !teams.empty() && teams[0].team ? teams[0].team->Robot(robot) : nullptr) {
        const Eigen::Isometry3d mount = DownLookingMount(look->camera_height, look->camera_yaw);
        Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(sensor->T_BS.data()) =
            mount.matrix();
      }
      sensor->rate_hz = span.frames > 1 && span.last > span.first
                            ? static_cast<double>(span.frames - 1) * 1e9 /
                                  static_cast<double>(span.last - span.first)
                            : 0.0;
    } else {
      return Refuse(error, where + "robot " + std::to_string(robot) +
                               ": no camera: give --camera " + std::to_string(robot) +
                               "=sensor.yaml (the file has neither a " + SensorAttachment(robot) +
                               " attachment nor a camera_info topic)");
    }
    if (!writer->AddRobot(robot, *sensor, error)) return false;
    total += span.frames;
  }

  // Pass 2: the frames.
  size_t done = 0;
  McapVisitor frames;
  frames.message = [&](const McapMessage& m, const McapChannel& c, std::string* why) {
    const auto role = roles.find(c.id);
    if (role == roles.end()) return true;
    const TopicRole& r = role->second;
    if (r.kind == TopicRole::kCompressed) {
      ros2::CompressedImage image;
      if (!ros2::Decode(m.data, &image, why)) return false;
      const Nanoseconds stamp = ros2::FromTime(image.header.stamp);
      if (StartsWith(image.data, {0x89, 'P', 'N', 'G'})) {
        if (!writer->AddPngFrame(r.robot, stamp, image.data, why)) return false;
      } else if (StartsWith(image.data, {0xFF, 0xD8, 0xFF})) {
        const cv::Mat decoded = cv::imdecode(image.data, cv::IMREAD_UNCHANGED);
        if (decoded.empty()) return Refuse(why, "format '" + image.format + "': bad JPEG data");
        if (!writer->AddFrame(r.robot, stamp, decoded, why)) return false;
      } else {
        return Refuse(why, "format '" + image.format + "': the data is neither PNG nor JPEG");
      }
    } else if (r.kind == TopicRole::kImage) {
      ros2::Image image;
      if (!ros2::Decode(m.data, &image, why)) return false;
      cv::Mat mat;
      if (!ImageToMat(image, &mat, why)) return false;
      if (!writer->AddFrame(r.robot, ros2::FromTime(image.header.stamp), mat, why)) return false;
    } else {
      return true;
    }
    ++done;
    if (options.progress) options.progress(done, total);
    return true;
  };
  if (!ReadMcap(file, frames, nullptr, error)) return false;
  for (const GroundTruthSample& g : truth) writer->AddGroundTruth(g);
  for (const auto& [name, data] : attachments) {
    if (name.rfind(kFilesPrefix, 0) != 0) continue;
    const std::string base = name.substr(std::string(kFilesPrefix).size());
    std::string why;
    if (!writer->AddTextFile(base, std::string(data.begin(), data.end()), &why)) {
      return Refuse(error, where + "Attachment '" + name + "': " + why);
    }
  }
  if (!writer->Finish(error)) return false;
  if (summary) {
    summary->frames = done;
    summary->ground_truth = truth.size();
    std::error_code ec;
    summary->bytes = fs::file_size(file, ec);
  }
  return true;
}

}  // namespace corral
