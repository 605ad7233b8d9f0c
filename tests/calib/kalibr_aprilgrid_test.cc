// Kalibr's AprilGrid as printed, on real fisheye frames: the three TUM-VI
// frames of shared/data/tumvi-fisheye-aprilgrid (a ~195 deg lens, 16-bit,
// read as 8 bits), with the published Double Sphere intrinsics scaled to
// 1024 px (SOURCE.md: f doubled, c_1024 = 2 (c_512 + 0.5) - 0.5; which of
// the two cameras took a frame is not recorded, so each frame is judged with
// the one that explains it better). The tag detector, searching the
// camera's whole field of view with Kalibr's two-bit border, finds every tag
// OpenCV's ArUco (DICT_APRILTAG_36h11, markerBorderBits 2, an independent
// decoder run on the same frame) finds, at ArUco's centres, and no tag the
// grid does not explain: the grid's pose fitted to the corners' bearings
// leaves a small residual at every corner. `corral detect --family t36h11:2`
// and `corral calibrate --model ds` with a Kalibr target YAML (no border
// key) find the grid in every frame.
#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <opencv2/aruco.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>

#include "corral/apps/commands.h"
#include "corral/calib/target.h"
#include "corral/perception/camchain.h"
#include "corral/perception/tag_detector.h"
#include "shared_data.h"

namespace corral {
namespace {

namespace fs = std::filesystem;

const fs::path kFrames = fs::path(CORRAL_DATA_DIR) / "tumvi-fisheye-aprilgrid";
const fs::path kCalib =
    fs::path(CORRAL_DATA_DIR) / "basalt-camera-calib" / "tumvi_512_ds_calib.json";
constexpr const char* kNames[] = {"tumvi_a.png", "tumvi_b.png", "tumvi_c.png"};
constexpr double kDegree = std::numbers::pi / 180;

bool HaveData() { return fs::exists(kFrames / kNames[0]) && fs::exists(kCalib); }

#define REQUIRE_DATA() \
  CORRAL_SKIP_WITHOUT_DATA(HaveData(), kFrames.string() + " or " + kCalib.string())

// The 6x6 grid TUM-VI was calibrated with (basalt-camera-calib's
// aprilgrid_6x6.json), as Kalibr prints it.
CalibrationTarget TumviGrid() {
  CalibrationTarget t;
  t.type = CalibrationTarget::Type::kAprilgrid;
  t.cols = t.rows = 6;
  t.tag_size = 0.088;
  t.tag_spacing = 0.3;
  return t;
}

// Camera i of the published 512 px calibration at 1024 px: Kalibr's ds
// order xi, alpha, fu, fv, cu, cv.
std::array<double, 6> TumviIntrinsics(int i) {
  const YAML::Node c = YAML::LoadFile(kCalib.string())["value0"]["intrinsics"][i]["intrinsics"];
  auto centre = [](double c512) { return 2 * (c512 + 0.5) - 0.5; };
  return {c["xi"].as<double>(),     c["alpha"].as<double>(),      2 * c["fx"].as<double>(),
          2 * c["fy"].as<double>(), centre(c["cx"].as<double>()), centre(c["cy"].as<double>())};
}

Camera TumviCamera(int i) {
  const std::array<double, 6> v = TumviIntrinsics(i);
  Camera camera;
  camera.model =
      DoubleSphereCamera<double>(Eigen::Map<const DoubleSphereCamera<double>::Params>(v.data()));
  camera.width = camera.height = 1024;
  return camera;
}

cv::Mat Frame(const char* name) {
  return cv::imread((kFrames / name).string(), cv::IMREAD_GRAYSCALE);
}

// ArUco's tag centres (the mean of its four corners) by id.
std::map<int, Eigen::Vector2d> ArucoTags(const cv::Mat& gray) {
  const cv::Ptr<cv::aruco::Dictionary> dictionary =
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11);
  const cv::Ptr<cv::aruco::DetectorParameters> parameters = cv::aruco::DetectorParameters::create();
  parameters->markerBorderBits = 2;
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::aruco::detectMarkers(gray, dictionary, corners, ids, parameters);
  std::map<int, Eigen::Vector2d> centres;
  for (size_t k = 0; k < ids.size(); ++k) {
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (const cv::Point2f& p : corners[k]) c += Eigen::Vector2d(p.x, p.y) / 4;
    centres[ids[k]] = c;
  }
  return centres;
}

std::vector<Detection> DetectGrid(const Camera& camera, const cv::Mat& gray) {
  TagDetector::Options options;
  options.library.border_bits = 2;
  options.library.part_squares = true;
  options.rings = TagDetector::Options::FieldOfViewRings(camera);
  std::string error;
  std::optional<TagDetector> detector = TagDetector::Create(camera, options, &error);
  EXPECT_TRUE(detector) << error;
  if (!detector) return {};
  const std::optional<std::vector<Detection>> tags = detector->Detect(gray, &error);
  EXPECT_TRUE(tags) << error;
  return tags.value_or(std::vector<Detection>{});
}

// The grid point of the library's corner m of tag id (target.h: (i, j) =
// (0, 0), (0, 1), (1, 1), (1, 0) for m = 0..3).
Eigen::Vector3d GridPoint(const CalibrationTarget& grid, int id, int m) {
  constexpr int kRow[4] = {0, 0, 1, 1};
  constexpr int kCol[4] = {0, 1, 1, 0};
  const int row = id / grid.cols, col = id % grid.cols;
  return grid.Points()[(2 * row + kRow[m]) * 2 * grid.cols + 2 * col + kCol[m]];
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

// The rotation and translation of the plane z = 0 into the camera that best
// explain unit bearings of its points: the homography H ~ [r1 r2 t] from
// b x H (x, y, 1) = 0 (least squares over all points), then Gauss-Newton on
// the bearings' angular residuals.
struct PlanePose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

// The 2 angular residual components [rad] of bearing b against point p in
// the camera (b's tangent plane).
Eigen::Vector2d AngularResidual(const Eigen::Vector3d& b, const Eigen::Vector3d& p) {
  const Eigen::Vector3d helper =
      std::abs(b.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d t0 = b.cross(helper).normalized(), t1 = b.cross(t0);
  const Eigen::Vector3d d = p.normalized();
  return {t0.dot(d), t1.dot(d)};
}

PlanePose FitPlanePose(const std::vector<Eigen::Vector3d>& points,
                       const std::vector<Eigen::Vector3d>& bearings) {
  Eigen::MatrixXd a(3 * points.size(), 9);
  for (size_t i = 0; i < points.size(); ++i) {
    Eigen::Matrix<double, 3, 9> q = Eigen::Matrix<double, 3, 9>::Zero();
    const Eigen::Vector3d x(points[i].x(), points[i].y(), 1);
    for (int r = 0; r < 3; ++r) q.block<1, 3>(r, 3 * r) = x.transpose();
    a.middleRows<3>(3 * i) = Skew(bearings[i]) * q;
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::Matrix<double, 9, 1> h = svd.matrixV().col(8);
  Eigen::Matrix3d H;
  H << h.segment<3>(0).transpose(), h.segment<3>(3).transpose(), h.segment<3>(6).transpose();
  double scale = 2 / (H.col(0).norm() + H.col(1).norm());
  double front = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    front += bearings[i].dot(H * Eigen::Vector3d(points[i].x(), points[i].y(), 1));
  }
  if (front < 0) scale = -scale;
  H *= scale;
  Eigen::Matrix3d r;
  r << H.col(0), H.col(1), H.col(0).cross(H.col(1));
  const Eigen::JacobiSVD<Eigen::Matrix3d> polar(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  PlanePose pose;
  pose.R = polar.matrixU() * polar.matrixV().transpose();
  if (pose.R.determinant() < 0) pose.R = -pose.R;
  pose.t = H.col(2);
  // Gauss-Newton with central differences on (rotation increment, t).
  auto residuals = [&](const PlanePose& p) {
    Eigen::VectorXd e(2 * points.size());
    for (size_t i = 0; i < points.size(); ++i) {
      e.segment<2>(2 * i) = AngularResidual(bearings[i], p.R * points[i] + p.t);
    }
    return e;
  };
  auto moved = [](const PlanePose& p, const Eigen::Matrix<double, 6, 1>& d) {
    PlanePose q;
    const Eigen::Vector3d w = d.head<3>();
    q.R = (w.norm() > 0 ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix()
                        : Eigen::Matrix3d::Identity()) *
          p.R;
    q.t = p.t + d.tail<3>();
    return q;
  };
  for (int iteration = 0; iteration < 30; ++iteration) {
    const Eigen::VectorXd e = residuals(pose);
    Eigen::MatrixXd j(e.size(), 6);
    for (int k = 0; k < 6; ++k) {
      Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
      d[k] = 1e-6;
      j.col(k) = (residuals(moved(pose, d)) - residuals(moved(pose, -d))) / 2e-6;
    }
    const Eigen::Matrix<double, 6, 1> step = -(j.transpose() * j).ldlt().solve(j.transpose() * e);
    pose = moved(pose, step);
    if (step.norm() < 1e-12) break;
  }
  return pose;
}

struct GridFit {
  int tags = 0;
  double rms_deg = 0, worst_deg = 0;  // angle between bearing and the fitted point's ray
  double rms_px = 0, worst_px = 0;    // the fitted point's pixel against the detected corner
};

// The grid's pose fitted to every corner of the tags, and its residuals.
GridFit FitGrid(const Camera& camera, const CalibrationTarget& grid,
                const std::vector<Detection>& tags) {
  std::vector<Eigen::Vector3d> points, bearings;
  std::vector<Eigen::Vector2d> pixels;
  for (const Detection& d : tags) {
    for (int m = 0; m < 4; ++m) {
      points.push_back(GridPoint(grid, d.target, m));
      bearings.push_back(d.bearings[m]);
      pixels.push_back(d.pixels[m]);
    }
  }
  GridFit fit;
  fit.tags = static_cast<int>(tags.size());
  if (points.size() < 8) return fit;
  const PlanePose pose = FitPlanePose(points, bearings);
  double sum_deg = 0, sum_px = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d p = pose.R * points[i] + pose.t;
    const double angle =
        std::acos(std::clamp(p.normalized().dot(bearings[i]), -1.0, 1.0)) / kDegree;
    Eigen::Vector2d px;
    const double px_error =
        camera.Project(p, &px) ? (px - pixels[i]).norm() : std::numeric_limits<double>::infinity();
    sum_deg += angle * angle;
    sum_px += px_error * px_error;
    fit.worst_deg = std::max(fit.worst_deg, angle);
    fit.worst_px = std::max(fit.worst_px, px_error);
  }
  fit.rms_deg = std::sqrt(sum_deg / points.size());
  fit.rms_px = std::sqrt(sum_px / points.size());
  return fit;
}

// Every frame: the tags ArUco finds are found at its centres, every tag
// found is one of the grid's, once, and the grid's pose explains every
// corner.
TEST(KalibrAprilgrid, TumviFramesAgainstArucoAndTheGridsGeometry) {
  REQUIRE_DATA();
  const CalibrationTarget grid = TumviGrid();
  for (const char* name : kNames) {
    SCOPED_TRACE(name);
    const cv::Mat gray = Frame(name);
    ASSERT_EQ(gray.cols, 1024);
    const std::map<int, Eigen::Vector2d> aruco = ArucoTags(gray);
    // The camera that explains the frame better.
    std::optional<GridFit> best;
    std::vector<Detection> best_tags;
    int best_camera = 0;
    for (int c = 0; c < 2; ++c) {
      const Camera camera = TumviCamera(c);
      std::vector<Detection> tags = DetectGrid(camera, gray);
      const GridFit fit = FitGrid(camera, grid, tags);
      if (!best || fit.rms_deg < best->rms_deg) {
        best = fit;
        best_tags = std::move(tags);
        best_camera = c;
      }
    }
    std::set<int> ids;
    for (const Detection& d : best_tags) {
      EXPECT_LT(d.target, 36) << "not a tag of the grid";
      EXPECT_TRUE(ids.insert(d.target).second) << "tag " << d.target << " twice";
    }
    for (const auto& [id, centre] : aruco) {
      const auto it = std::find_if(best_tags.begin(), best_tags.end(),
                                   [id = id](const Detection& d) { return d.target == id; });
      if (it == best_tags.end()) {
        ADD_FAILURE() << "ArUco's tag " << id << " not found";
        continue;
      }
      Eigen::Vector2d c = Eigen::Vector2d::Zero();
      for (const Eigen::Vector2d& p : it->pixels) c += p / 4;
      EXPECT_LT((c - centre).norm(), 1.0)
          << "tag " << id << " at " << c.transpose() << ", ArUco's at " << centre.transpose();
    }
    EXPECT_GE(best_tags.size(), aruco.size());
    // Corner noise, the print's flatness and the published intrinsics leave
    // a fraction of a pixel (0.20..0.29 px RMS, 0.03..0.04 deg, seen on the
    // three frames); a wrong id or corner order leaves degrees.
    EXPECT_LT(best->rms_px, 0.5);
    EXPECT_LT(best->worst_px, 1.5);
    EXPECT_LT(best->rms_deg, 0.1);
    std::printf(
        "%s: %zu tags (ArUco %zu), camera %d, grid pose residual RMS %.3f deg %.3f px, "
        "worst %.3f deg %.3f px\n",
        name, best_tags.size(), aruco.size(), best_camera, best->rms_deg, best->rms_px,
        best->worst_deg, best->worst_px);
    RecordProperty(std::string(name) + "_tags", static_cast<int>(best_tags.size()));
    RecordProperty(std::string(name) + "_aruco_tags", static_cast<int>(aruco.size()));
    RecordProperty(std::string(name) + "_rms_deg", std::to_string(best->rms_deg));
    RecordProperty(std::string(name) + "_rms_px", std::to_string(best->rms_px));
  }
}

// With the library's one-bit layout the same views find none of the grid.
TEST(KalibrAprilgrid, TheOneBitLayoutReadsNoneOfTheTumviTags) {
  REQUIRE_DATA();
  const Camera camera = TumviCamera(0);
  TagDetector::Options options;
  options.rings = TagDetector::Options::FieldOfViewRings(camera);
  std::string error;
  std::optional<TagDetector> detector = TagDetector::Create(camera, options, &error);
  ASSERT_TRUE(detector) << error;
  const auto tags = detector->Detect(Frame(kNames[0]), &error);
  ASSERT_TRUE(tags) << error;
  EXPECT_TRUE(tags->empty()) << tags->size() << " tags";
}

class KalibrAprilgridCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("corral_kalibr_aprilgrid_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  int Run(std::vector<std::string> args) {
    args.insert(args.begin(), "corral");
    std::vector<const char*> argv;
    for (const auto& a : args) argv.push_back(a.c_str());
    out_.str("");
    err_.str("");
    return RunMain(static_cast<int>(argv.size()), argv.data(), out_, err_);
  }

  // A Kalibr camchain of camera i at 1024 px.
  fs::path Camchain(int i) {
    const std::array<double, 6> v = TumviIntrinsics(i);
    const fs::path path = dir_ / ("camchain" + std::to_string(i) + ".yaml");
    std::ofstream out(path);
    out.precision(17);
    out << "cam0:\n  camera_model: ds\n  intrinsics: [" << v[0] << ", " << v[1] << ", " << v[2]
        << ", " << v[3] << ", " << v[4] << ", " << v[5]
        << "]\n  distortion_model: none\n  distortion_coeffs: []\n  resolution: [1024, 1024]\n";
    return path;
  }

  fs::path dir_;
  std::ostringstream out_, err_;
};

// The tags `corral detect` reports on one line ("IMAGE: N tag(s) (ids)").
std::set<int> LineIds(const std::string& line) {
  std::set<int> ids;
  const std::string head = "tag(s) (";
  const size_t open = line.find(head);
  if (open == std::string::npos) return ids;
  const size_t first = open + head.size(), close = line.find(')', first);
  if (close == std::string::npos) return ids;
  std::istringstream in(line.substr(first, close - first));
  std::string item;
  while (std::getline(in, item, ',')) ids.insert(std::stoi(item));
  return ids;
}

TEST_F(KalibrAprilgridCli, DetectFindsArucosTagsOnTumviA) {
  REQUIRE_DATA();
  const fs::path image = kFrames / kNames[0];
  ASSERT_EQ(
      Run({"detect", "--camera", Camchain(0).string(), "--family", "t36h11:2", image.string()}),
      kExitOk)
      << err_.str();
  const std::set<int> ids = LineIds(out_.str());
  for (const auto& [id, centre] : ArucoTags(Frame(kNames[0]))) {
    EXPECT_TRUE(ids.count(id)) << "ArUco's tag " << id << " missing from " << out_.str();
  }
  for (int id : ids) EXPECT_LT(id, 36) << out_.str();
  EXPECT_GE(ids.size(), 29u) << out_.str();
}

TEST_F(KalibrAprilgridCli, BadFamiliesAreRefused) {
  REQUIRE_DATA();
  const fs::path image = kFrames / kNames[0];
  const std::pair<const char*, const char*> cases[] = {
      {"t36h11:3", "unsupported border '3'"},
      {"tag99h1", "unsupported family 'tag99h1'"},
      {"t36h11:", "unsupported border ''"},
  };
  for (const auto& [family, message] : cases) {
    EXPECT_EQ(Run({"detect", "--camera", Camchain(0).string(), "--family", family, image.string()}),
              kExitRefused);
    EXPECT_NE(err_.str().find(std::string("--family: '") + family + "': " + message),
              std::string::npos)
        << err_.str();
    EXPECT_TRUE(out_.str().empty()) << out_.str();
  }
}

// Kalibr's target YAML without a border key: the grid as Kalibr prints it,
// found in every frame, and the double sphere fitted from those three
// views: 6 intrinsics and 18 pose parameters against 2 x (144 + 65 + 96)
// corner coordinates spread from the centre to the edge of the ~195 deg
// lens, so the fit is well posed. It agrees with the published TUM-VI
// calibration (camera 0 or 1: these frames may be either), and the
// camchain carries the fit's RMS and the intrinsics' covariance.
TEST_F(KalibrAprilgridCli, CalibrateFindsTheGridInEveryFrame) {
  REQUIRE_DATA();
  std::ofstream(dir_ / "aprilgrid.yaml")
      << "target_type: aprilgrid\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\ntagSpacing: 0.3\n";
  std::vector<std::string> args = {"calibrate",
                                   "--model",
                                   "ds",
                                   "--target",
                                   (dir_ / "aprilgrid.yaml").string(),
                                   "--out",
                                   (dir_ / "camchain.yaml").string()};
  for (const char* name : kNames) args.push_back((kFrames / name).string());
  const int status = Run(args);
  for (size_t k = 0; k < 3; ++k) {
    std::ostringstream line;
    line << "[" << k + 1 << "/3] " << (kFrames / kNames[k]).string() << ": ";
    const std::string prefix = line.str();
    const size_t at = err_.str().find(prefix);
    ASSERT_NE(at, std::string::npos) << err_.str();
    const int corners = std::atoi(err_.str().c_str() + at + prefix.size());
    EXPECT_GE(corners, 4 * 10) << err_.str();
  }
  std::printf("corral calibrate --model ds on the three frames: exit %d\n%s", status,
              err_.str().c_str());
  ASSERT_EQ(status, kExitOk) << err_.str();
  std::vector<NamedCamera> cams;
  std::string error;
  ASSERT_TRUE(LoadCamchain(dir_ / "camchain.yaml", &cams, &error)) << error;
  ASSERT_EQ(cams.size(), 1u);
  const Camera& fit = cams[0].camera;
  const CameraCalibration& cal = fit.calibration;
  EXPECT_GT(cal.rms_px, 0.0);
  EXPECT_LT(cal.rms_px, 0.5);
  ASSERT_EQ(cal.covariance.rows(), 6);
  const Eigen::VectorXd p = fit.Params();
  const char* names[] = {"xi", "alpha", "fu", "fv", "pu", "pv"};
  // The fitted pixel of every published ray within 97.5 deg of the axis.
  double worst[2] = {0, 0};
  for (int i = 0; i < 2; ++i) {
    const Camera published = TumviCamera(i);
    for (int u = 16; u < 1024; u += 32) {
      for (int v = 16; v < 1024; v += 32) {
        Eigen::Vector3d b;
        Eigen::Vector2d px;
        if (!published.Unproject({u, v}, &b) || b.z() < std::cos(97.5 * kDegree)) continue;
        if (fit.Project(b, &px)) worst[i] = std::max(worst[i], (px - Eigen::Vector2d(u, v)).norm());
      }
    }
    const std::array<double, 6> ref = TumviIntrinsics(i);
    for (int k = 0; k < 6; ++k) {
      std::printf("  %-5s fitted %10.4f +- %.4f, published camera %d %10.4f\n", names[k], p[k],
                  std::sqrt(cal.covariance(k, k)), i, ref[k]);
    }
    std::printf("  RMS %.3f px; largest pixel difference from camera %d's: %.2f px\n", cal.rms_px,
                i, worst[i]);
  }
  // The published camera 0 (whose principal point the fit shares) describes the fit to a
  // few pixels over the field: xi and f trade along a ridge (f / (1 + xi)
  // within 0.6%).
  EXPECT_LT(worst[0], 4.0);
}

// The AprilTag project's real photos with a plain pinhole sensor.yaml (f =
// 600 px, principal point at the image centre, no distortion: the library
// runs on the image itself): `corral detect` matches every ground-truth tag,
// and its worst corner is no worse than the library's own on the same
// photos. The ground truth is in the library's pixel convention (a pixel's
// centre at +0.5), corral's at integers.
TEST_F(KalibrAprilgridCli, PlainPinholeCornersAreTheLibrarys) {
  const fs::path set = fs::path(CORRAL_DATA_DIR) / "apriltag-testdata";
  const char* const names[] = {"33369213973_9d9bb4cc96_c", "34085369442_304b6bafd9_c",
                               "34139872896_defdb2f8d9_c"};
  CORRAL_SKIP_WITHOUT_DATA(fs::exists(set / (std::string(names[0]) + ".txt")), set);
  std::ofstream(dir_ / "sensor.yaml")
      << "camera_model: pinhole\nintrinsics: [600, 600, 399, 266]\ndistortion_model: none\n"
         "distortion_coefficients: []\nresolution: [799, 533]\n";
  CalibrationTarget one;
  one.type = CalibrationTarget::Type::kAprilgrid;
  one.cols = one.rows = 1;
  one.tag_size = 0.1;
  one.tag_spacing = 0.3;
  one.tag_border_bits = 1;
  AprilgridDetector::Options reference;  // the library's own test settings
  reference.refine_edges = false;
  reference.deglitch = false;
  std::string error;
  std::optional<AprilgridDetector> library = AprilgridDetector::Create(one, reference, &error);
  ASSERT_TRUE(library) << error;
  double worst = 0, library_worst = 0;  // per coordinate [pixel]
  int truths = 0, matched = 0;
  for (const char* name : names) {
    SCOPED_TRACE(name);
    const fs::path image = set / (std::string(name) + ".jpg");
    ASSERT_EQ(
        Run({"detect", "--camera", (dir_ / "sensor.yaml").string(), "--json", image.string()}),
        kExitOk)
        << err_.str();
    const YAML::Node line = YAML::Load(out_.str());
    const std::vector<AprilTag> own =
        library->DetectTags(cv::imread(image.string(), cv::IMREAD_GRAYSCALE));
    std::ifstream in(set / (std::string(name) + ".txt"));
    std::string text;
    while (std::getline(in, text)) {
      if (text.empty()) continue;
      for (char& ch : text) {
        if (ch == ',' || ch == '(' || ch == ')') ch = ' ';
      }
      std::istringstream fields(text);
      int id = 0;
      std::array<Eigen::Vector2d, 4> truth;
      fields >> id;
      for (auto& c : truth) fields >> c.x() >> c.y();
      ASSERT_TRUE(fields) << text;
      ++truths;
      // The nearest detection of the id, by its worst corner coordinate.
      auto nearest = [&](auto corner_of, size_t n) {
        double best = std::numeric_limits<double>::infinity();
        for (size_t k = 0; k < n; ++k) {
          std::optional<double> e = corner_of(k, id, truth);
          if (e) best = std::min(best, *e);
        }
        return best;
      };
      const double corral = nearest(
          [&](size_t k, int want,
              const std::array<Eigen::Vector2d, 4>& t) -> std::optional<double> {
            const YAML::Node tag = line["tags"][k];
            if (tag["id"].as<int>() != want) return std::nullopt;
            double e = 0;
            for (int m = 0; m < 4; ++m) {
              const Eigen::Vector2d p(tag["corners_px"][m][0].as<double>() + 0.5,
                                      tag["corners_px"][m][1].as<double>() + 0.5);
              e = std::max(e, (p - t[m]).cwiseAbs().maxCoeff());
            }
            return e;
          },
          line["tags"].size());
      const double lib = nearest(
          [&](size_t k, int want,
              const std::array<Eigen::Vector2d, 4>& t) -> std::optional<double> {
            if (own[k].id != want) return std::nullopt;
            double e = 0;
            for (int m = 0; m < 4; ++m) {
              e = std::max(e, (own[k].corners_px[m] - t[m]).cwiseAbs().maxCoeff());
            }
            return e;
          },
          own.size());
      EXPECT_LT(corral, 1.0) << "tag " << id << " of " << text << " not matched";
      if (corral < 1.0) ++matched;
      worst = std::max(worst, corral);
      library_worst = std::max(library_worst, lib);
    }
  }
  EXPECT_EQ(truths, 47);
  EXPECT_EQ(matched, truths);
  // corral's JSON gives pixels to 1e-4 px.
  EXPECT_LE(worst, library_worst + 1e-4) << "the library alone: " << library_worst;
  std::printf("apriltag-testdata: %d of %d tags, worst corner %.4f px (the library %.4f px)\n",
              matched, truths, worst, library_worst);
}

}  // namespace
}  // namespace corral
