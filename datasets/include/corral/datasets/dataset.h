// Recorded camera datasets (docs/design.md, Formats): an EuRoC/ASL-like folder with a
// team file, one EuRoC sequence per robot and optional ground truth. Read
// with streaming iteration and random access by time, written atomically,
// and checked with a report of every problem by file and line.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "corral/base/time.h"
#include "corral/control/geometry.h"

namespace corral {

// robot<ID>/mav0/cam0/sensor.yaml: EuRoC's keys plus Kalibr's model keys.
struct CameraSensor {
  std::string camera_model = "omni";      // omni | ds | eucm | pinhole
  std::vector<double> intrinsics;         // Kalibr's order for the model
  std::string distortion_model = "none";  // radtan | equidistant (pinhole only) | none
  std::vector<double> distortion_coefficients;
  int width = 0;  // [px]
  int height = 0;
  double rate_hz = 0.0;
  // robot_from_camera (T_BS), 4x4 row-major.
  std::array<double, 16> T_BS{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};

  Eigen::Isometry3d RobotFromCamera() const {
    Eigen::Isometry3d t;
    t.matrix() = Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(T_BS.data());
    return t;
  }
};

// DIR/robot<ID>/mav0/cam0: one robot's EuRoC camera folder.
std::filesystem::path CameraFolder(const std::filesystem::path& dir, int robot);

// The intrinsics count each model takes: omni 5, ds 6, pinhole 4; 0 unknown.
int IntrinsicsCount(const std::string& camera_model);

// One image: whose camera, when, and where it is.
struct CameraFrame {
  int robot = 0;
  Nanoseconds stamp{0};
  std::filesystem::path image;  // absolute
};

// groundtruth.csv rows: entity is "object" or "robot<ID>".
struct GroundTruthSample {
  Nanoseconds stamp{0};
  std::string entity;
  Pose2 pose;
};

// A problem found in a dataset: the file, the 1-based line (0 for the whole
// file) and what is wrong. A problem without a file names its files in the
// message.
struct DatasetProblem {
  std::filesystem::path file;
  int line = 0;
  std::string message;

  std::string Message() const;  // "FILE:LINE: MESSAGE"; MESSAGE alone without a file
};

// Reads one sensor.yaml; nothing, with every problem by file and line, when
// it is unreadable or incomplete, or its T_BS is not a rigid transform
// (rotation orthonormal with determinant 1 within 1e-6, last row 0 0 0 1).
std::optional<CameraSensor> LoadSensor(const std::filesystem::path& path,
                                       std::vector<DatasetProblem>* problems);

class Dataset {
 public:
  // Reads the folder's index (team.yaml, every sensor.yaml and data.csv,
  // groundtruth.csv), not the images. nullopt with every problem when the
  // index is unusable; CheckDataset also opens the images.
  static std::optional<Dataset> Open(const std::filesystem::path& dir,
                                     std::vector<DatasetProblem>* problems);

  const std::filesystem::path& dir() const { return dir_; }
  std::vector<int> Robots() const;
  const CameraSensor& Sensor(int robot) const { return sensors_.at(robot); }
  const std::vector<CameraFrame>& Frames(int robot) const { return frames_.at(robot); }
  const std::vector<GroundTruthSample>& GroundTruth() const { return ground_truth_; }

  // The robot's newest frame at or before t.
  std::optional<CameraFrame> FrameAt(int robot, Nanoseconds t) const;
  // An entity's ground truth at t, linearly interpolated (angles the short
  // way), nullopt outside its recorded span.
  std::optional<Pose2> GroundTruthAt(const std::string& entity, Nanoseconds t) const;

  // All robots' frames in timestamp order (ties by robot id), merged on the
  // fly: Next() until it returns nullopt.
  class Stream {
   public:
    std::optional<CameraFrame> Next();

   private:
    friend class Dataset;
    explicit Stream(const Dataset* d);
    const Dataset* dataset_;
    std::map<int, size_t> next_;  // per robot, the index of its next frame
  };
  Stream MergedFrames() const { return Stream(this); }

 private:
  std::filesystem::path dir_;
  std::map<int, CameraSensor> sensors_;
  std::map<int, std::vector<CameraFrame>> frames_;
  std::vector<GroundTruthSample> ground_truth_;  // sorted by entity, then stamp
};

// Why `image` cannot be a frame, or "" when it can: a frame is a regular
// file (symbolic links followed). Otherwise "is missing", "is a directory",
// "is not a regular file" (a FIFO, socket or device, which is never opened,
// so nothing blocks) or "cannot be resolved: REASON" (a symbolic link loop).
std::string FrameFileProblem(const std::filesystem::path& image);

// Every problem: unreadable or missing frames, frames that are not regular
// files or lead out of the dataset, unsorted or duplicate stamps,
// images whose size differs from sensor.yaml, robots that team.yaml does not
// list (and listed robots without a recording), malformed CSV or YAML, a
// team file the team reader refuses, a camera file LoadCamchain refuses
// (intrinsics out of range, a principal point off the image), a T_BS that
// is not rigid or puts the camera at or below the floor.
std::vector<DatasetProblem> CheckDataset(const std::filesystem::path& dir);

// What `corral dataset info` prints.
struct DatasetSummary {
  struct Robot {
    int id = 0;
    size_t frames = 0;
    double duration_s = 0.0;
    double rate_hz = 0.0;  // measured: (frames - 1) / duration
    double largest_gap_s = 0.0;
    int gaps = 0;  // intervals longer than 1.5 nominal periods
    std::string camera_model;
    int width = 0;
    int height = 0;
  };
  std::vector<Robot> robots;
  double start_s = 0.0;
  double duration_s = 0.0;
  size_t ground_truth_samples = 0;
};

DatasetSummary Summarize(const Dataset& dataset);

// Writes a dataset into a hidden temporary folder beside `dir` and renames it
// into place on Finish(): an interrupted write never leaves a half dataset.
// A writer destroyed without Finish() removes its temporary folder.
// A PNG's width and height from its IHDR chunk, which must come first (PNG
// spec 5.2); false for bytes that are not a PNG.
bool PngSize(const std::vector<uint8_t>& png, int* width, int* height);

class DatasetWriter {
 public:
  // team_yaml: the team file's text (a scene document, docs/design.md, Formats).
  // Fails when dir exists (nothing is overwritten). png_compression: zlib's
  // level 0-9 for the frames (9 smallest; 1 several times faster, for
  // writers that must keep up with a live run).
  static std::optional<DatasetWriter> Create(const std::filesystem::path& dir,
                                             const std::string& team_yaml, std::string* error,
                                             int png_compression = 9);
  DatasetWriter(DatasetWriter&& other) noexcept;
  DatasetWriter& operator=(DatasetWriter&&) = delete;
  ~DatasetWriter();

  bool AddRobot(int robot, const CameraSensor& sensor, std::string* error);
  // Frames of one robot must come in increasing stamp order.
  bool AddFrame(int robot, Nanoseconds stamp, const cv::Mat& image, std::string* error);
  // A frame already encoded as PNG (a live camera's, as recorded), written
  // as it is; its size must be the sensor's.
  bool AddPngFrame(int robot, Nanoseconds stamp, const std::vector<uint8_t>& png,
                   std::string* error);
  void AddGroundTruth(const GroundTruthSample& sample);
  // Another file at the dataset's top level (for example annotations.csv).
  bool AddTextFile(const std::string& name, const std::string& text, std::string* error);
  // Writes the CSV indexes and renames the folder into place.
  bool Finish(std::string* error);

  const std::filesystem::path& temporary_dir() const { return tmp_; }

 private:
  DatasetWriter(std::filesystem::path dir, std::filesystem::path tmp)
      : dir_(std::move(dir)), tmp_(std::move(tmp)) {}
  std::optional<std::filesystem::path> NextFrame(int robot, Nanoseconds stamp, int width,
                                                 int height, std::string* error);
  std::filesystem::path dir_;
  std::filesystem::path tmp_;
  std::map<int, std::vector<Nanoseconds>> stamps_;
  std::map<int, CameraSensor> sensors_;
  std::vector<GroundTruthSample> ground_truth_;
  int png_compression_ = 9;
  bool finished_ = false;
};

}  // namespace corral
