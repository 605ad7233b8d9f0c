// Reading and checking recorded datasets.
#include "corral/datasets/dataset.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "corral/perception/camchain.h"
#include "corral/scene/scene.h"
#include "corral/scene/team.h"

namespace corral {
namespace fs = std::filesystem;
namespace {

const std::set<std::string> kModels = {"omni", "ds", "eucm", "pinhole"};

// T_BS's rotation may differ from an orthonormal one by this much per entry
// of R^T R - I, and its determinant from 1: the detectors' tolerance.
constexpr double kRigidTolerance = 1e-6;

// Collects problems for one file.
class Problems {
 public:
  Problems(std::vector<DatasetProblem>* out, fs::path file) : out_(out), file_(std::move(file)) {}
  void Add(int line, std::string message) { out_->push_back({file_, line, std::move(message)}); }

 private:
  std::vector<DatasetProblem>* out_;
  fs::path file_;
};

std::optional<int64_t> ParseInt64(std::string_view s) {
  int64_t v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || s.empty()) return std::nullopt;
  return v;
}

std::optional<double> ParseDouble(const std::string& s) {
  try {
    size_t used = 0;
    const double v = std::stod(s, &used);
    if (used != s.size() || !std::isfinite(v)) return std::nullopt;
    return v;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

std::string Trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const auto b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

// Splits a CSV line at commas and trims each field.
std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream in(line);
  std::string f;
  while (std::getline(in, f, ',')) fields.push_back(Trim(f));
  if (!line.empty() && line.back() == ',') fields.push_back("");
  return fields;
}

// Calls row(line_number, fields) for every non-comment, non-blank line.
template <typename Row>
void ReadCsv(const fs::path& path, Problems* problems, Row row) {
  std::ifstream in(path);
  if (!in) {
    problems->Add(0, "cannot be read");
    return;
  }
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    const std::string t = Trim(line);
    if (t.empty() || t[0] == '#') continue;
    row(n, SplitCsv(t));
  }
}

int Line(const YAML::Node& node) { return node.Mark().line >= 0 ? node.Mark().line + 1 : 0; }

// Why a row-major 4x4 is not a rigid transform [R t; 0 0 0 1] (R^T R = I and
// det R = 1 within kRigidTolerance, as the detectors require), or "".
std::string RigidProblem(const std::array<double, 16>& m) {
  const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> t(m.data());
  const Eigen::Matrix3d r = t.topLeftCorner<3, 3>();
  const double orthogonality =
      (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  char text[160];
  if ((t.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > kRigidTolerance) {
    return "the last row must be [0, 0, 0, 1]";
  }
  if (!(orthogonality <= kRigidTolerance)) {
    std::snprintf(text, sizeof(text),
                  "the rotation is not orthonormal (R^T R differs from I by %.3g, more than %g)",
                  orthogonality, kRigidTolerance);
    return text;
  }
  if (const double det = r.determinant(); !(std::abs(det - 1) <= kRigidTolerance)) {
    std::snprintf(text, sizeof(text),
                  "the rotation's determinant is %.6g, not 1 (a reflection, not a rotation)", det);
    return text;
  }
  return "";
}

std::optional<CameraSensor> ReadSensor(const fs::path& path, Problems* p) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path.string());
  } catch (const YAML::BadFile&) {
    p->Add(0, "cannot be read");
    return std::nullopt;
  } catch (const YAML::Exception& e) {
    p->Add(e.mark.line + 1, "malformed YAML: " + e.msg);
    return std::nullopt;
  }
  if (!root.IsMap()) {
    p->Add(0, "not a YAML map");
    return std::nullopt;
  }
  CameraSensor s;
  bool ok = true;
  auto fail = [&](const YAML::Node& at, const std::string& msg) {
    p->Add(at ? Line(at) : 0, msg);
    ok = false;
  };
  auto numbers = [&](const YAML::Node& n, const std::string& key, std::vector<double>* out) {
    if (!n || !n.IsSequence()) {
      fail(n ? n : root, key + ": missing or not a list");
      return false;
    }
    for (const YAML::Node& v : n) {
      double d = 0.0;
      if (!YAML::convert<double>::decode(v, d) || !std::isfinite(d)) {
        fail(v, key + ": not a finite number");
        return false;
      }
      out->push_back(d);
    }
    return true;
  };
  try {
    if (!root["sensor_type"] || root["sensor_type"].as<std::string>() != "camera") {
      fail(root["sensor_type"], "sensor_type: must be camera");
    }
    s.camera_model = root["camera_model"] ? root["camera_model"].as<std::string>() : "";
    if (!kModels.count(s.camera_model)) {
      fail(root["camera_model"],
           "camera_model: '" + s.camera_model + "' is not omni, ds, eucm or pinhole");
    } else if (numbers(root["intrinsics"], "intrinsics", &s.intrinsics) &&
               static_cast<int>(s.intrinsics.size()) != IntrinsicsCount(s.camera_model)) {
      fail(root["intrinsics"], "intrinsics: " + s.camera_model + " takes " +
                                   std::to_string(IntrinsicsCount(s.camera_model)) +
                                   " values, got " + std::to_string(s.intrinsics.size()));
    }
    s.distortion_model =
        root["distortion_model"] ? root["distortion_model"].as<std::string>() : "none";
    if (s.distortion_model == "radtan" || s.distortion_model == "equidistant") {
      // The key of docs/design.md, Formats, or Kalibr's own.
      const char* key =
          root["distortion_coefficients"] ? "distortion_coefficients" : "distortion_coeffs";
      if (numbers(root[key], key, &s.distortion_coefficients) &&
          s.distortion_coefficients.size() != 4) {
        fail(root[key], std::string(key) + ": " + s.distortion_model + " takes 4 values");
      }
    } else if (s.distortion_model != "none") {
      fail(root["distortion_model"],
           "distortion_model: '" + s.distortion_model + "' is not radtan, equidistant or none");
    }
    std::vector<double> res;
    if (numbers(root["resolution"], "resolution", &res)) {
      if (res.size() != 2 || res[0] < 1 || res[1] < 1 || res[0] != std::floor(res[0]) ||
          res[1] != std::floor(res[1])) {
        fail(root["resolution"], "resolution: must be [width, height] in whole pixels");
      } else {
        s.width = static_cast<int>(res[0]);
        s.height = static_cast<int>(res[1]);
      }
    }
    if (!root["rate_hz"]) {
      fail(root, "rate_hz: missing");
    } else if (!YAML::convert<double>::decode(root["rate_hz"], s.rate_hz) ||
               !std::isfinite(s.rate_hz) || !(s.rate_hz > 0.0)) {
      fail(root["rate_hz"], "rate_hz: must be a positive number [Hz]");
    }
    const YAML::Node t = root["T_BS"];
    std::vector<double> data;
    if (!t || !t.IsMap()) {
      fail(t ? t : root, "T_BS: missing (cols: 4, rows: 4, data: [16 numbers])");
    } else if (!t["cols"] || !t["rows"] || t["cols"].as<int>() != 4 || t["rows"].as<int>() != 4) {
      fail(t, "T_BS: must be 4 x 4");
    } else if (numbers(t["data"], "T_BS.data", &data)) {
      if (data.size() != 16) {
        fail(t["data"], "T_BS.data: needs 16 numbers, got " + std::to_string(data.size()));
      } else {
        std::copy(data.begin(), data.end(), s.T_BS.begin());
        if (const std::string why = RigidProblem(s.T_BS); !why.empty()) {
          fail(t["data"], "T_BS.data: " + why);
        }
      }
    }
  } catch (const YAML::Exception& e) {
    p->Add(e.mark.line + 1, "malformed value: " + e.msg);
    return std::nullopt;
  }
  if (!ok) return std::nullopt;
  return s;
}

// "robot<ID>" -> ID.
std::optional<int> RobotDirId(const std::string& name) {
  if (name.rfind("robot", 0) != 0 || name.size() == 5) return std::nullopt;
  const auto id = ParseInt64(std::string_view(name).substr(5));
  if (!id || *id < 0 || *id > (1 << 30)) return std::nullopt;
  return static_cast<int>(*id);
}

}  // namespace

std::optional<CameraSensor> LoadSensor(const fs::path& path,
                                       std::vector<DatasetProblem>* problems) {
  Problems p(problems, path);
  return ReadSensor(path, &p);
}

fs::path CameraFolder(const fs::path& dir, int robot) {
  return dir / ("robot" + std::to_string(robot)) / "mav0" / "cam0";
}

int IntrinsicsCount(const std::string& camera_model) {
  if (camera_model == "omni") return 5;
  if (camera_model == "ds" || camera_model == "eucm") return 6;
  if (camera_model == "pinhole") return 4;
  return 0;
}

std::string DatasetProblem::Message() const {
  if (file.empty()) return message;
  std::string m = file.string();
  if (line > 0) m.append(":").append(std::to_string(line));
  return m.append(": ").append(message);
}

std::optional<Dataset> Dataset::Open(const fs::path& dir, std::vector<DatasetProblem>* problems) {
  std::vector<DatasetProblem> local;
  std::vector<DatasetProblem>& out = problems ? *problems : local;
  const size_t before = out.size();
  Dataset d;
  d.dir_ = fs::absolute(dir);
  if (!fs::is_directory(d.dir_)) {
    out.push_back({d.dir_, 0, "is not a dataset folder"});
    return std::nullopt;
  }
  // team.yaml: the robots that belong here.
  std::set<int> team;
  bool team_refused = false;  // then robot ids cannot be checked against it
  const fs::path team_file = d.dir_ / "team.yaml";
  if (!fs::exists(team_file)) {
    out.push_back({team_file, 0, "missing"});
  } else {
    // Read as replay and node read it: the scene and the team's looks.
    const auto docs = LoadTeams(team_file);
    for (const TeamDocument& doc : docs) {
      if (doc.error) {
        std::string m = "document " + std::to_string(doc.error->document) + ": ";
        if (!doc.error->field.empty()) m.append(doc.error->field).append(": ");
        out.push_back({team_file, doc.error->line, m.append(doc.error->reason)});
        team_refused = true;
      } else if (doc.team) {
        for (const Robot& r : doc.team->scene.robots) team.insert(r.id);
      }
    }
    if (docs.size() > 1) {
      out.push_back({team_file, 0, "holds " + std::to_string(docs.size()) + " documents, not 1"});
    }
  }
  std::set<int> recorded;
  std::error_code ec;
  std::vector<fs::path> entries;
  for (const auto& entry : fs::directory_iterator(d.dir_, ec)) entries.push_back(entry.path());
  std::sort(entries.begin(), entries.end());
  for (const fs::path& entry : entries) {
    const auto id = RobotDirId(entry.filename().string());
    if (!id || !fs::is_directory(entry)) continue;
    recorded.insert(*id);
    if (!team_refused && !team.count(*id)) {
      out.push_back({entry, 0, "robot " + std::to_string(*id) + " is not in team.yaml"});
    }
    const fs::path cam = CameraFolder(d.dir_, *id);
    Problems sp(&out, cam / "sensor.yaml");
    if (!fs::exists(cam / "sensor.yaml")) {
      sp.Add(0, "missing");
    } else if (auto s = ReadSensor(cam / "sensor.yaml", &sp)) {
      d.sensors_[*id] = *s;
    }
    Problems cp(&out, cam / "data.csv");
    std::vector<CameraFrame>& frames = d.frames_[*id];
    if (!fs::exists(cam / "data.csv")) {
      cp.Add(0, "missing");
      continue;
    }
    const size_t csv_problems_before = out.size();
    std::map<int64_t, int> seen;  // stamp -> line
    int64_t last = std::numeric_limits<int64_t>::min();
    int last_line = 0;
    ReadCsv(cam / "data.csv", &cp, [&](int line, const std::vector<std::string>& f) {
      if (f.size() != 2 || f[1].empty()) {
        cp.Add(line,
               "expected 'timestamp [ns],filename', got " + std::to_string(f.size()) + " fields");
        return;
      }
      const auto t = ParseInt64(f[0]);
      if (!t || *t < 0) {
        cp.Add(line, "timestamp '" + f[0] + "' is not a non-negative integer [ns]");
        return;
      }
      if (const auto it = seen.find(*t); it != seen.end()) {
        cp.Add(line, "duplicate timestamp " + f[0] + " (first on line " +
                         std::to_string(it->second) + ")");
        return;
      }
      if (*t < last) {
        cp.Add(line,
               "timestamp " + f[0] + " is earlier than line " + std::to_string(last_line) + "'s");
      }
      // A frame's name is relative to data/ and stays under it.
      const fs::path name = fs::path(f[1]).lexically_normal();
      if (fs::path(f[1]).is_absolute() || name.empty() || name == "." || *name.begin() == "..") {
        cp.Add(line, "frame '" + f[1] + "' leads out of the dataset (a frame is a file under " +
                         (cam / "data").string() + ")");
        return;
      }
      seen[*t] = line;
      last = std::max(last, *t);
      last_line = line;
      frames.push_back({*id, Nanoseconds(*t), cam / "data" / f[1]});
    });
    std::sort(frames.begin(), frames.end(),
              [](const CameraFrame& a, const CameraFrame& b) { return a.stamp < b.stamp; });
    if (frames.empty() && csv_problems_before == out.size()) cp.Add(0, "lists no frames");
  }
  for (int id : team) {
    if (!recorded.count(id)) {
      out.push_back({d.dir_, 0,
                     "robot " + std::to_string(id) + " of team.yaml has no recording (robot" +
                         std::to_string(id) + "/)"});
    }
  }
  // groundtruth.csv (optional).
  const fs::path gt = d.dir_ / "groundtruth.csv";
  if (fs::exists(gt)) {
    Problems gp(&out, gt);
    std::map<std::string, std::pair<int64_t, int>> last_of;
    ReadCsv(gt, &gp, [&](int line, const std::vector<std::string>& f) {
      if (f.size() != 5) {
        gp.Add(line, "expected 'timestamp [ns],entity,x,y,theta', got " + std::to_string(f.size()) +
                         " fields");
        return;
      }
      const auto t = ParseInt64(f[0]);
      const auto x = ParseDouble(f[2]);
      const auto y = ParseDouble(f[3]);
      const auto th = ParseDouble(f[4]);
      if (!t || *t < 0) return gp.Add(line, "timestamp '" + f[0] + "' is not an integer [ns]");
      if (!x || !y || !th) return gp.Add(line, "x, y and theta must be finite numbers");
      const auto rid = RobotDirId(f[1]);
      if (f[1] != "object" && !(rid && team.count(*rid))) {
        return gp.Add(line, "unknown entity '" + f[1] + "' (object or robot<ID> of team.yaml)");
      }
      if (const auto it = last_of.find(f[1]); it != last_of.end() && *t <= it->second.first) {
        gp.Add(line, "timestamp of " + f[1] + " not after line " +
                         std::to_string(it->second.second) + "'s");
      }
      last_of[f[1]] = {*t, line};
      d.ground_truth_.push_back({Nanoseconds(*t), f[1], Pose2(*x, *y, *th)});
    });
    std::stable_sort(d.ground_truth_.begin(), d.ground_truth_.end(),
                     [](const GroundTruthSample& a, const GroundTruthSample& b) {
                       return a.entity != b.entity ? a.entity < b.entity : a.stamp < b.stamp;
                     });
  }
  if (out.size() > before) return std::nullopt;
  return d;
}

std::vector<int> Dataset::Robots() const {
  std::vector<int> ids;
  for (const auto& [id, f] : frames_) ids.push_back(id);
  return ids;
}

std::optional<CameraFrame> Dataset::FrameAt(int robot, Nanoseconds t) const {
  const auto it = frames_.find(robot);
  if (it == frames_.end()) return std::nullopt;
  const auto& f = it->second;
  const auto after = std::upper_bound(
      f.begin(), f.end(), t, [](Nanoseconds s, const CameraFrame& fr) { return s < fr.stamp; });
  if (after == f.begin()) return std::nullopt;
  return *(after - 1);
}

std::optional<Pose2> Dataset::GroundTruthAt(const std::string& entity, Nanoseconds t) const {
  const auto lo = std::lower_bound(
      ground_truth_.begin(), ground_truth_.end(), std::make_pair(entity, t),
      [](const GroundTruthSample& s, const std::pair<std::string, Nanoseconds>& k) {
        return s.entity != k.first ? s.entity < k.first : s.stamp < k.second;
      });
  if (lo == ground_truth_.end() || lo->entity != entity) return std::nullopt;
  if (lo->stamp == t) return lo->pose;
  if (lo == ground_truth_.begin() || (lo - 1)->entity != entity) return std::nullopt;
  const GroundTruthSample& a = *(lo - 1);
  const GroundTruthSample& b = *lo;
  const double w = static_cast<double>((t - a.stamp).count()) / (b.stamp - a.stamp).count();
  return Pose2(a.pose.t + w * (b.pose.t - a.pose.t),
               a.pose.theta + w * WrapAngle(b.pose.theta - a.pose.theta));
}

Dataset::Stream::Stream(const Dataset* d) : dataset_(d) {
  for (const auto& [id, frames] : d->frames_) next_[id] = 0;
}

std::optional<CameraFrame> Dataset::Stream::Next() {
  const CameraFrame* best = nullptr;
  int best_id = 0;
  for (const auto& [id, i] : next_) {
    const auto& frames = dataset_->frames_.at(id);
    if (i < frames.size() && (!best || frames[i].stamp < best->stamp)) {
      best = &frames[i];
      best_id = id;
    }
  }
  if (!best) return std::nullopt;
  ++next_[best_id];
  return *best;
}

std::string FrameFileProblem(const fs::path& image) {
  std::error_code ec;
  const fs::file_status status = fs::status(image, ec);
  if (status.type() == fs::file_type::not_found) return "is missing";
  if (ec) return "cannot be resolved: " + ec.message();
  if (status.type() == fs::file_type::directory) return "is a directory";
  if (status.type() != fs::file_type::regular) return "is not a regular file";
  return "";
}

std::vector<DatasetProblem> CheckDataset(const fs::path& dir) {
  std::vector<DatasetProblem> problems;
  const auto d = Dataset::Open(dir, &problems);
  if (!d) return problems;
  std::error_code ec;
  const fs::path root = fs::canonical(d->dir(), ec);
  for (int id : d->Robots()) {
    const CameraSensor& s = d->Sensor(id);
    // The camera as replay and detect read it, with their rules.
    const fs::path sensor = CameraFolder(d->dir(), id) / "sensor.yaml";
    std::vector<NamedCamera> cameras;
    if (std::string why; !LoadCamchain(sensor, &cameras, &why)) {
      const std::string prefix = sensor.string() + ": ";
      if (why.rfind(prefix, 0) == 0) why.erase(0, prefix.size());
      problems.push_back({sensor, 0, why});
    }
    const fs::path csv = CameraFolder(d->dir(), id) / "data.csv";
    const fs::path data = CameraFolder(d->dir(), id) / "data";
    // The line of each frame in data.csv, for the report.
    std::map<std::string, int> line_of;
    std::ifstream in(csv);
    std::string text;
    for (int line = 1; std::getline(in, text); ++line) {
      const auto f = SplitCsv(Trim(text));
      if (f.size() == 2) line_of[f[1]] = line;
    }
    // The collar detector of every robot's eyes measures ranges from the
    // camera's height above the floor.
    if (const double height = s.RobotFromCamera().translation().z(); !(height > 0)) {
      char text[160];
      std::snprintf(text, sizeof(text),
                    "T_BS: the camera is at z = %g m, not above the floor (robot frame z up "
                    "from the floor; replay and node need z > 0)",
                    height);
      problems.push_back({sensor, 0, text});
    }
    for (const CameraFrame& f : d->Frames(id)) {
      const std::string name = f.image.lexically_relative(data).string();
      const int at = line_of[name];
      if (const std::string why = FrameFileProblem(f.image); !why.empty()) {
        problems.push_back({csv, at, "frame " + name + " " + why});
        continue;
      }
      // Symbolic links may not lead out of the dataset either.
      const fs::path target = fs::canonical(f.image, ec);
      const auto [end, _] = std::mismatch(root.begin(), root.end(), target.begin(), target.end());
      if (ec || end != root.end()) {
        problems.push_back(
            {csv, at, "frame " + name + " leads out of the dataset (to " + target.string() + ")"});
        continue;
      }
      const cv::Mat img = cv::imread(f.image.string(), cv::IMREAD_UNCHANGED);
      if (img.empty()) {
        problems.push_back({csv, at, "frame " + name + " cannot be decoded"});
      } else if (img.cols != s.width || img.rows != s.height) {
        problems.push_back({csv, at,
                            "frame " + name + " is " + std::to_string(img.cols) + "x" +
                                std::to_string(img.rows) + ", sensor.yaml says " +
                                std::to_string(s.width) + "x" + std::to_string(s.height)});
      }
    }
  }
  return problems;
}

DatasetSummary Summarize(const Dataset& dataset) {
  DatasetSummary s;
  Nanoseconds first = Nanoseconds::max();
  Nanoseconds last = Nanoseconds::min();
  for (int id : dataset.Robots()) {
    const auto& frames = dataset.Frames(id);
    const CameraSensor& sensor = dataset.Sensor(id);
    DatasetSummary::Robot r;
    r.id = id;
    r.frames = frames.size();
    r.camera_model = sensor.camera_model;
    r.width = sensor.width;
    r.height = sensor.height;
    if (!frames.empty()) {
      first = std::min(first, frames.front().stamp);
      last = std::max(last, frames.back().stamp);
      r.duration_s = ToSeconds(frames.back().stamp - frames.front().stamp);
      if (frames.size() > 1 && r.duration_s > 0.0) r.rate_hz = (frames.size() - 1) / r.duration_s;
      for (size_t i = 1; i < frames.size(); ++i) {
        const double gap = ToSeconds(frames[i].stamp - frames[i - 1].stamp);
        r.largest_gap_s = std::max(r.largest_gap_s, gap);
        if (gap > 1.5 / sensor.rate_hz) ++r.gaps;
      }
    }
    s.robots.push_back(r);
  }
  if (first <= last) {
    s.start_s = ToSeconds(first);
    s.duration_s = ToSeconds(last - first);
  }
  s.ground_truth_samples = dataset.GroundTruth().size();
  return s;
}

}  // namespace corral
