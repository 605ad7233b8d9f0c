// Writing datasets into a temporary folder renamed into place at the end.
#include <unistd.h>

#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "corral/datasets/dataset.h"

namespace corral {
namespace fs = std::filesystem;
namespace {

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

std::string List(const std::vector<double>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + Number(v[i]);
  return s + "]";
}

bool WriteText(const fs::path& path, const std::string& text, std::string* error) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) {
    if (error) *error = path.string() + ": cannot be written";
    return false;
  }
  return true;
}

}  // namespace

std::optional<DatasetWriter> DatasetWriter::Create(const fs::path& dir,
                                                   const std::string& team_yaml, std::string* error,
                                                   int png_compression) {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return std::nullopt;
  };
  const fs::path target = fs::absolute(dir);
  if (target.filename().empty()) return fail(dir.string() + ": not a folder name");
  if (fs::exists(target)) return fail(target.string() + ": exists; a dataset is never overwritten");
  std::error_code ec;
  fs::create_directories(target.parent_path(), ec);
  // Hidden, beside the target (same file system, so the rename is atomic),
  // and named for this process so concurrent writers never share one.
  std::string hidden(".");
  hidden.append(target.filename().string()).append(".partial-").append(std::to_string(::getpid()));
  const fs::path tmp = target.parent_path() / hidden;
  fs::remove_all(tmp, ec);
  if (!fs::create_directories(tmp, ec)) return fail(tmp.string() + ": " + ec.message());
  DatasetWriter w(target, tmp);
  w.png_compression_ = std::clamp(png_compression, 0, 9);
  if (!WriteText(tmp / "team.yaml", team_yaml, error)) return std::nullopt;
  return w;
}

DatasetWriter::DatasetWriter(DatasetWriter&& other) noexcept
    : dir_(std::move(other.dir_)),
      tmp_(std::move(other.tmp_)),
      stamps_(std::move(other.stamps_)),
      sensors_(std::move(other.sensors_)),
      ground_truth_(std::move(other.ground_truth_)),
      png_compression_(other.png_compression_),
      finished_(other.finished_) {
  other.finished_ = true;  // the moved-from writer owns nothing to clean up
}

DatasetWriter::~DatasetWriter() {
  if (finished_) return;
  std::error_code ec;
  fs::remove_all(tmp_, ec);
}

bool PngSize(const std::vector<uint8_t>& png, int* width, int* height) {
  static constexpr uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (png.size() < 24 || !std::equal(kSignature, kSignature + 8, png.begin()) ||
      !std::equal(png.begin() + 12, png.begin() + 16, "IHDR")) {
    return false;
  }
  auto be32 = [&](size_t at) {
    return uint32_t{png[at]} << 24 | uint32_t{png[at + 1]} << 16 | uint32_t{png[at + 2]} << 8 |
           uint32_t{png[at + 3]};
  };
  const uint32_t w = be32(16), h = be32(20);
  if (w == 0 || h == 0 || w > (1u << 30) || h > (1u << 30)) return false;
  *width = static_cast<int>(w);
  *height = static_cast<int>(h);
  return true;
}

bool DatasetWriter::AddRobot(int robot, const CameraSensor& s, std::string* error) {
  if (stamps_.count(robot)) {
    if (error) *error = "robot " + std::to_string(robot) + " added twice";
    return false;
  }
  const fs::path cam = CameraFolder(tmp_, robot);
  std::error_code ec;
  if (!fs::create_directories(cam / "data", ec)) {
    if (error) *error = (cam / "data").string() + ": " + ec.message();
    return false;
  }
  std::ostringstream y;
  y << "# Camera of robot " << robot << " (EuRoC sensor.yaml with Kalibr's model keys)\n"
    << "sensor_type: camera\n"
    << "comment: robot" << robot << " cam0\n"
    << "T_BS:\n  cols: 4\n  rows: 4\n  data: "
    << List(std::vector<double>(s.T_BS.begin(), s.T_BS.end())) << "\n"
    << "rate_hz: " << Number(s.rate_hz) << "\n"
    << "resolution: [" << s.width << ", " << s.height << "]\n"
    << "camera_model: " << s.camera_model << "\n"
    << "intrinsics: " << List(s.intrinsics) << "\n"
    << "distortion_model: " << s.distortion_model << "\n"
    << "distortion_coefficients: " << List(s.distortion_coefficients) << "\n";
  if (!WriteText(cam / "sensor.yaml", y.str(), error)) return false;
  stamps_[robot];
  sensors_[robot] = s;
  return true;
}

// The frame's file, after the checks every frame passes: robot added, stamps
// increasing, the sensor's size.
std::optional<fs::path> DatasetWriter::NextFrame(int robot, Nanoseconds stamp, int width,
                                                 int height, std::string* error) {
  auto fail = [&](const std::string& why) -> std::optional<fs::path> {
    if (error) *error = "robot " + std::to_string(robot) + ": " + why;
    return std::nullopt;
  };
  const auto it = stamps_.find(robot);
  if (it == stamps_.end()) return fail("AddRobot first");
  if (!it->second.empty() && stamp <= it->second.back()) return fail("stamps must increase");
  const CameraSensor& s = sensors_.at(robot);
  if (width != s.width || height != s.height) {
    return fail("image is " + std::to_string(width) + "x" + std::to_string(height) +
                ", the sensor " + std::to_string(s.width) + "x" + std::to_string(s.height));
  }
  return CameraFolder(tmp_, robot) / "data" / (std::to_string(stamp.count()) + ".png");
}

bool DatasetWriter::AddFrame(int robot, Nanoseconds stamp, const cv::Mat& image,
                             std::string* error) {
  const std::optional<fs::path> png = NextFrame(robot, stamp, image.cols, image.rows, error);
  if (!png) return false;
  // Level 9: datasets are written once and read many times (the shipped
  // sample lives in git).
  if (!cv::imwrite(png->string(), image, {cv::IMWRITE_PNG_COMPRESSION, png_compression_})) {
    if (error)
      *error = "robot " + std::to_string(robot) + ": " + png->string() + ": cannot be written";
    return false;
  }
  stamps_.at(robot).push_back(stamp);
  return true;
}

bool DatasetWriter::AddPngFrame(int robot, Nanoseconds stamp, const std::vector<uint8_t>& bytes,
                                std::string* error) {
  int width = 0, height = 0;
  if (!PngSize(bytes, &width, &height)) {
    if (error) *error = "robot " + std::to_string(robot) + ": frame is not a PNG";
    return false;
  }
  const std::optional<fs::path> png = NextFrame(robot, stamp, width, height, error);
  if (!png) return false;
  std::ofstream out(*png, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  if (!out.flush()) {
    if (error)
      *error = "robot " + std::to_string(robot) + ": " + png->string() + ": cannot be written";
    return false;
  }
  stamps_.at(robot).push_back(stamp);
  return true;
}

void DatasetWriter::AddGroundTruth(const GroundTruthSample& sample) {
  ground_truth_.push_back(sample);
}

bool DatasetWriter::AddTextFile(const std::string& name, const std::string& text,
                                std::string* error) {
  if (name.empty() || name.find('/') != std::string::npos || name == "team.yaml" ||
      name == "groundtruth.csv") {
    if (error) *error = "'" + name + "' is not a free top-level file name";
    return false;
  }
  return WriteText(tmp_ / name, text, error);
}

bool DatasetWriter::Finish(std::string* error) {
  for (const auto& [robot, stamps] : stamps_) {
    std::string csv = "#timestamp [ns],filename\n";
    for (Nanoseconds t : stamps) {
      csv += std::to_string(t.count()) + "," + std::to_string(t.count()) + ".png\n";
    }
    if (!WriteText(CameraFolder(tmp_, robot) / "data.csv", csv, error)) return false;
  }
  if (!ground_truth_.empty()) {
    std::string csv = "#timestamp [ns],entity,x,y,theta\n";
    for (const GroundTruthSample& g : ground_truth_) {
      csv += std::to_string(g.stamp.count()) + "," + g.entity + "," + Number(g.pose.t.x()) + "," +
             Number(g.pose.t.y()) + "," + Number(g.pose.theta) + "\n";
    }
    if (!WriteText(tmp_ / "groundtruth.csv", csv, error)) return false;
  }
  std::error_code ec;
  fs::rename(tmp_, dir_, ec);
  if (ec) {
    if (error) *error = dir_.string() + ": " + ec.message();
    return false;
  }
  finished_ = true;
  return true;
}

}  // namespace corral
