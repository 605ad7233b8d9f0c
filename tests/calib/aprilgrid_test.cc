// Aprilgrid targets: detection on synthetic images rendered from the
// AprilTag library's own tags and warped by a known homography (every corner
// within 0.3 px of its projection, ids mapped to Kalibr's target points), the
// target YAML round trip, bad input, and the library detector against the
// ground truth of the real photos in shared/data/apriltag-testdata.
#include <apriltag/apriltag.h>
#include <apriltag/common/image_u8.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>
#include <sstream>
#include <type_traits>

#include "corral/calib/target.h"
#include "shared_data.h"

namespace corral {
namespace {

namespace fs = std::filesystem;

static_assert(!std::is_copy_constructible_v<AprilgridDetector>);
static_assert(std::is_nothrow_move_constructible_v<AprilgridDetector>);

// A grid of the tests' own drawing: the AprilTag library's tag images, whose
// black border is one bit wide, unless border_bits says otherwise.
CalibrationTarget Grid(int cols, int rows, const std::string& family = "t36h11",
                       int border_bits = 1) {
  CalibrationTarget t;
  t.tag_border_bits = border_bits;
  t.type = CalibrationTarget::Type::kAprilgrid;
  t.cols = cols;
  t.rows = rows;
  t.tag_size = 0.04;
  t.tag_spacing = 0.3;
  t.tag_family = family;
  return t;
}

// The printed sheet of an aprilgrid: its grey level at a point (x, y) of the
// target frame [m]. Tags from apriltag_to_image, upright with y up the sheet,
// their black square widened by a black bit on each side per border bit
// beyond one (Kalibr's print has 2), and Kalibr's black squares in the gaps
// at the tag corners.
class Sheet {
 public:
  explicit Sheet(const CalibrationTarget& target) : target_(target) {
    const bool t25h9 = target.tag_family == "t25h9";
    const std::unique_ptr<apriltag_family_t, void (*)(apriltag_family_t*)> family(
        t25h9 ? tag25h9_create() : tag36h11_create(), t25h9 ? tag25h9_destroy : tag36h11_destroy);
    width_at_border_ = family->width_at_border;
    border_ = (family->total_width - family->width_at_border) / 2;
    for (int k = 0; k < target.cols * target.rows; ++k) {
      const std::unique_ptr<image_u8_t, void (*)(image_u8_t*)> im(
          apriltag_to_image(family.get(), k), image_u8_destroy);
      const cv::Mat tag(im->height, im->width, CV_8UC1, im->buf, im->stride);
      const int extra = target.tag_border_bits - 1;
      cv::Mat square;
      // Isolated: the black bits added, not the white ring around the square.
      cv::copyMakeBorder(tag(cv::Rect(border_, border_, width_at_border_, width_at_border_)),
                         square, extra, extra, extra, extra,
                         cv::BORDER_CONSTANT | cv::BORDER_ISOLATED, cv::Scalar(0));
      tags_.push_back(square);
    }
    width_at_border_ += 2 * (target.tag_border_bits - 1);
    border_ = 0;
  }

  double operator()(double x, double y) const {
    const double s = target_.tag_size, pitch = s * (1 + target_.tag_spacing);
    const double gap = pitch - s;
    const int col = static_cast<int>(std::floor(x / pitch));
    const int row = static_cast<int>(std::floor(y / pitch));
    const double lx = x - col * pitch, ly = y - row * pitch;
    if (col >= 0 && col < target_.cols && row >= 0 && row < target_.rows && lx < s && ly < s) {
      const int ix =
          border_ + std::min(static_cast<int>(lx / s * width_at_border_), width_at_border_ - 1);
      const int iy = border_ + std::min(static_cast<int>((s - ly) / s * width_at_border_),
                                        width_at_border_ - 1);
      return tags_[row * target_.cols + col].at<uint8_t>(iy, ix);
    }
    // Corner squares span [a pitch - gap, a pitch) for a = 0..cols, in x and y.
    const int a = static_cast<int>(std::floor((x + gap) / pitch));
    const int b = static_cast<int>(std::floor((y + gap) / pitch));
    if (a >= 0 && a <= target_.cols && b >= 0 && b <= target_.rows && x + gap - a * pitch < gap &&
        y + gap - b * pitch < gap) {
      return 0;
    }
    return 255;
  }

 private:
  CalibrationTarget target_;
  std::vector<cv::Mat> tags_;
  int width_at_border_ = 0, border_ = 0;
};

// A pinhole view of the sheet (f = 700 px, 800x600): the homography from the
// target plane [m] to pixels (pixel centres at integers), the sheet's centre
// at 0.6 m, turned by roll about the optical axis and tilted by tilt [rad].
// The camera faces the printed side: the target's z points towards it.
Eigen::Matrix3d ViewHomography(const CalibrationTarget& target, double roll, double tilt) {
  Eigen::Matrix3d K;
  K << 700, 0, 399.5, 0, 700, 299.5, 0, 0, 1;
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(0.5 * tilt, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  const double pitch = target.tag_size * (1 + target.tag_spacing);
  const Eigen::Vector3d centre(0.5 * (target.cols * pitch - pitch + target.tag_size),
                               0.5 * (target.rows * pitch - pitch + target.tag_size), 0);
  const Eigen::Vector3d t = Eigen::Vector3d(0, 0, 0.6) - R * centre;
  Eigen::Matrix3d Rt;
  Rt << R.col(0), R.col(1), t;
  return K * Rt;
}

// Renders the sheet through H with 8x8 samples per pixel and Gaussian noise
// of 2 grey levels.
cv::Mat Render(const Sheet& sheet, const Eigen::Matrix3d& H, uint32_t seed) {
  constexpr int kSamples = 8;
  const Eigen::Matrix3d H_inv = H.inverse();
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 2);
  cv::Mat image(600, 800, CV_8UC1);
  for (int v = 0; v < image.rows; ++v) {
    for (int u = 0; u < image.cols; ++u) {
      double sum = 0;
      for (int i = 0; i < kSamples; ++i) {
        for (int j = 0; j < kSamples; ++j) {
          const Eigen::Vector3d p = H_inv * Eigen::Vector3d(u - 0.5 + (j + 0.5) / kSamples,
                                                            v - 0.5 + (i + 0.5) / kSamples, 1);
          sum += sheet(p.x() / p.z(), p.y() / p.z());
        }
      }
      image.at<uint8_t>(v, u) =
          cv::saturate_cast<uint8_t>(sum / (kSamples * kSamples) + noise(rng));
    }
  }
  return image;
}

Eigen::Vector2d Project(const Eigen::Matrix3d& H, const Eigen::Vector3d& point) {
  return (H * Eigen::Vector3d(point.x(), point.y(), 1)).hnormalized();
}

AprilgridDetector MakeDetector(const CalibrationTarget& target,
                               const AprilgridDetector::Options& options = {}) {
  std::string error;
  auto detector = AprilgridDetector::Create(target, options, &error);
  EXPECT_TRUE(detector) << error;
  return std::move(*detector);
}

struct ViewCase {
  const char* family;
  double roll;          // [rad]
  double tilt;          // [rad]
  int min_found;        // of the 30 tags
  int border_bits = 1;  // of the printed tags
};

void PrintTo(const ViewCase& c, std::ostream* os) {
  *os << c.family << " roll " << c.roll << " tilt " << c.tilt << " border " << c.border_bits;
}

// The distinct tags behind the corners.
int TagsFound(const TargetCorners& corners, int cols) {
  std::set<int> tags;
  for (int index : corners.point_indices) {
    const int corner_row = index / (2 * cols), corner_col = index % (2 * cols);
    tags.insert(corner_row / 2 * cols + corner_col / 2);
  }
  return static_cast<int>(tags.size());
}

class SyntheticAprilgridTest : public ::testing::TestWithParam<ViewCase> {};

TEST_P(SyntheticAprilgridTest, EveryCornerLandsOnItsProjection) {
  const ViewCase c = GetParam();
  const CalibrationTarget target = Grid(6, 5, c.family, c.border_bits);
  const Eigen::Matrix3d H = ViewHomography(target, c.roll, c.tilt);
  const cv::Mat image = Render(Sheet(target), H, 7);
  const auto corners = MakeDetector(target).Detect(image);
  ASSERT_TRUE(corners);
  const auto points = target.Points();
  ASSERT_EQ(corners->points_in_target.size(), corners->corners_px.size());
  ASSERT_EQ(corners->point_indices.size(), corners->corners_px.size());
  const int found = TagsFound(*corners, target.cols);
  EXPECT_GE(found, c.min_found);
  EXPECT_EQ(corners->corners_px.size(), 4u * found) << "every corner of a found tag";
  double worst = 0;
  for (size_t i = 0; i < corners->corners_px.size(); ++i) {
    const int index = corners->point_indices[i];
    EXPECT_EQ(corners->points_in_target[i], points[index]);
    const double error = (corners->corners_px[i] - Project(H, points[index])).norm();
    worst = std::max(worst, error);
    EXPECT_LT(error, 0.3) << "point " << index << " at " << corners->corners_px[i].transpose();
  }
  RecordProperty("tags_found", found);
  RecordProperty("worst_corner_error_px", std::to_string(worst));
}

INSTANTIATE_TEST_SUITE_P(
    Views, SyntheticAprilgridTest,
    ::testing::Values(ViewCase{"t36h11", 0, 0, 30}, ViewCase{"t36h11", 0.5, 0.5, 30},
                      ViewCase{"t36h11", std::numbers::pi, 0.3, 27},
                      ViewCase{"t25h9", -2.0, 0.6, 30}, ViewCase{"t36h11", 0, 0, 30, 2},
                      ViewCase{"t36h11", 0.5, 0.5, 30, 2}, ViewCase{"t25h9", -2.0, 0.6, 30, 2}));

// A decoder for one border finds no grid printed with the other: the codes'
// bits sit a bit off, and of the 30 tags fewer than the 4 a view needs
// decode by chance.
TEST(AprilgridDetection, TheBorderMustMatchThePrint) {
  for (const int printed : {1, 2}) {
    SCOPED_TRACE(printed);
    const CalibrationTarget sheet = Grid(6, 5, "t36h11", printed);
    const cv::Mat image = Render(Sheet(sheet), ViewHomography(sheet, 0.5, 0.5), 11);
    ASSERT_TRUE(MakeDetector(sheet).Detect(image));
    const CalibrationTarget other = Grid(6, 5, "t36h11", 3 - printed);
    int confident = 0;
    for (const AprilTag& tag : MakeDetector(other).DetectTags(image)) {
      confident += tag.hamming == 0 && tag.decision_margin >= 40;
    }
    EXPECT_LT(confident, 4);
    EXPECT_FALSE(MakeDetector(other).Detect(image));
  }
}

TEST(AprilgridPoints, FollowKalibrsLayout) {
  const CalibrationTarget t = Grid(6, 5);
  const auto points = t.Points();
  ASSERT_EQ(points.size(), 4u * 30u);
  const double s = 0.04, p = 0.052;
  // Tag 7 is in row 1, column 1: its corners at rows 2, 3 and columns 2, 3
  // of the 12-wide corner grid.
  EXPECT_TRUE(points[2 * 12 + 2].isApprox(Eigen::Vector3d(p, p, 0)));
  EXPECT_TRUE(points[2 * 12 + 3].isApprox(Eigen::Vector3d(p + s, p, 0)));
  EXPECT_TRUE(points[3 * 12 + 2].isApprox(Eigen::Vector3d(p, p + s, 0)));
  EXPECT_TRUE(points[3 * 12 + 3].isApprox(Eigen::Vector3d(p + s, p + s, 0)));
  EXPECT_EQ(points[0], Eigen::Vector3d::Zero());
}

TEST(AprilgridDetection, IgnoresIdsBeyondTheGridAndNeedsEnoughTags) {
  // The sheet has tags 0..29; a 6x4 target owns only 0..23.
  const CalibrationTarget sheet = Grid(6, 5);
  const Eigen::Matrix3d H = ViewHomography(sheet, 0.2, 0.3);
  const cv::Mat image = Render(Sheet(sheet), H, 3);
  const CalibrationTarget smaller = Grid(6, 4);
  const auto corners = MakeDetector(smaller).Detect(image);
  ASSERT_TRUE(corners);
  EXPECT_GE(TagsFound(*corners, smaller.cols), 20);
  for (size_t i = 0; i < corners->corners_px.size(); ++i) {
    EXPECT_LT(corners->point_indices[i], 4 * 24);
    EXPECT_LT((corners->corners_px[i] - Project(H, corners->points_in_target[i])).norm(), 0.3);
  }
  // Three tags (0..2) are too few for the default min_tags = 4.
  const CalibrationTarget three = Grid(3, 1);
  const cv::Mat sparse = Render(Sheet(three), ViewHomography(three, 0.1, 0.2), 5);
  EXPECT_FALSE(MakeDetector(three).Detect(sparse));
  AprilgridDetector::Options options;
  options.min_tags = 3;
  const auto found = MakeDetector(three, options).Detect(sparse);
  ASSERT_TRUE(found);
  EXPECT_EQ(found->corners_px.size(), 12u);
  EXPECT_FALSE(MakeDetector(three, options).Detect(cv::Mat(600, 800, CV_8UC1, cv::Scalar(255))));
}

TEST(AprilgridDetection, RefusesBadTargetsAndOptions) {
  std::string error;
  CalibrationTarget t = Grid(6, 6, "tagCircle21h7");
  EXPECT_FALSE(AprilgridDetector::Create(t, {}, &error));
  EXPECT_NE(error.find("unsupported tag family 'tagCircle21h7'"), std::string::npos) << error;
  t = Grid(6, 6);
  t.type = CalibrationTarget::Type::kCheckerboard;
  EXPECT_FALSE(AprilgridDetector::Create(t, {}, &error));
  EXPECT_NE(error.find("not an aprilgrid"), std::string::npos) << error;
  EXPECT_FALSE(AprilgridDetector::Create(Grid(6, 6, "t16h5"), {}, &error));
  EXPECT_NE(error.find("more tags than family t16h5 has codes (30)"), std::string::npos) << error;
  AprilgridDetector::Options options;
  options.quad_decimate = 0.5;
  EXPECT_FALSE(AprilgridDetector::Create(Grid(6, 6), options, &error));
  EXPECT_NE(error.find("quad_decimate >= 1"), std::string::npos) << error;
  EXPECT_FALSE(AprilgridDetector::Create(Grid(6, 6, "t36h11", 3), {}, &error));
  EXPECT_NE(error.find("unsupported tag border of 3 bits"), std::string::npos) << error;
}

bool SameCorners(const std::optional<TargetCorners>& a, const std::optional<TargetCorners>& b) {
  if (!a || !b) return !a && !b;
  return a->point_indices == b->point_indices && a->corners_px == b->corners_px &&
         a->points_in_target == b->points_in_target;
}

// DetectInImages on three rendered grid views, a blank image and a file that
// is no image: on any number of threads (each with a detector of its own;
// the library's detector is not shared) the results, in the files' order,
// are those of one detector run over the images in turn, and done sees every
// image once, in order. A refusal stops it there.
TEST(DetectInImages, AnyNumberOfThreadsGivesTheOneDetectorsResultsInOrder) {
  const CalibrationTarget target = Grid(6, 5);
  const fs::path dir =
      fs::temp_directory_path() / ("corral_detect_in_images_" + std::to_string(getpid()));
  fs::create_directories(dir);
  std::vector<fs::path> images;
  const std::pair<double, double> views[] = {{0.2, 0.3}, {0.5, 0.5}, {std::numbers::pi, 0.3}};
  for (size_t k = 0; k < std::size(views); ++k) {
    images.push_back(dir / ("view" + std::to_string(k) + ".png"));
    cv::imwrite(images.back().string(),
                Render(Sheet(target), ViewHomography(target, views[k].first, views[k].second),
                       static_cast<uint32_t>(20 + k)));
  }
  images.insert(images.begin() + 1, dir / "blank.png");
  cv::imwrite(images[1].string(), cv::Mat(600, 800, CV_8UC1, cv::Scalar(200)));
  images.push_back(dir / "notes.txt");
  std::ofstream(images.back()) << "not an image\n";

  // The oracle: one detector over the images in turn.
  std::string error;
  auto oracle = TargetDetector::Create(target, &error);
  ASSERT_TRUE(oracle) << error;
  std::vector<std::optional<TargetCorners>> expected;
  for (const fs::path& image : images) {
    const cv::Mat gray = cv::imread(image.string(), cv::IMREAD_GRAYSCALE);
    expected.push_back(gray.empty() ? std::nullopt : oracle->Detect(gray));
  }
  ASSERT_TRUE(expected[0] && expected[2] && expected[3]);
  ASSERT_FALSE(expected[1] || expected[4]);

  for (const int threads : {1, 2, 3, 8}) {
    SCOPED_TRACE(threads);
    std::vector<size_t> order;
    const auto results = DetectInImages(
        target, images, threads,
        [&](size_t k, const ImageTarget&) {
          order.push_back(k);
          return true;
        },
        &error);
    ASSERT_TRUE(results) << error;
    ASSERT_EQ(results->size(), images.size());
    EXPECT_EQ(order, (std::vector<size_t>{0, 1, 2, 3, 4}));
    for (size_t k = 0; k < images.size(); ++k) {
      const ImageTarget& r = (*results)[k];
      EXPECT_EQ(r.read, k != 4) << images[k];
      EXPECT_EQ(r.width, k != 4 ? 800 : 0) << images[k];
      EXPECT_EQ(r.height, k != 4 ? 600 : 0) << images[k];
      EXPECT_TRUE(SameCorners(r.corners, expected[k])) << images[k];
    }
    // Refused at the second image: nothing after it is reported or kept.
    order.clear();
    const auto stopped = DetectInImages(
        target, images, threads,
        [&](size_t k, const ImageTarget&) {
          order.push_back(k);
          return k < 1;
        },
        &error);
    ASSERT_TRUE(stopped) << error;
    EXPECT_EQ(order, (std::vector<size_t>{0, 1}));
    EXPECT_TRUE(SameCorners((*stopped)[0].corners, expected[0]));
    for (size_t k = 2; k < images.size(); ++k) {
      EXPECT_FALSE((*stopped)[k].read) << images[k];
      EXPECT_FALSE((*stopped)[k].corners) << images[k];
    }
  }
  // A detector that cannot be made: nothing, with the reason.
  EXPECT_FALSE(DetectInImages(
      Grid(6, 6, "t16h5"), images, 2, [](size_t, const ImageTarget&) { return true; }, &error));
  EXPECT_NE(error.find("more tags than family t16h5 has codes (30)"), std::string::npos) << error;
  fs::remove_all(dir);
}

class AprilgridFileTest : public ::testing::Test {
 protected:
  fs::path Write(const std::string& text) {
    const fs::path p = fs::temp_directory_path() / ("corral_aprilgrid_" + std::to_string(getpid()) +
                                                    "_" + std::to_string(paths_.size()) + ".yaml");
    std::ofstream(p) << text;
    paths_.push_back(p);
    return p;
  }
  void TearDown() override {
    for (const auto& p : paths_) fs::remove(p);
  }
  std::vector<fs::path> paths_;
};

TEST_F(AprilgridFileTest, YamlRoundTrip) {
  CalibrationTarget board;
  board.cols = 7;
  board.rows = 5;
  board.col_spacing = 0.03;
  board.row_spacing = 0.025;
  CalibrationTarget grid = Grid(6, 6, "t25h9");
  grid.tag_size = 0.088;
  grid.tag_spacing = 0.3;
  for (const CalibrationTarget& t : {board, grid, Grid(4, 3), Grid(4, 3, "t36h11", 2)}) {
    CalibrationTarget read;
    std::string error;
    ASSERT_TRUE(LoadTarget(Write(TargetYaml(t)), &read, &error)) << error;
    EXPECT_EQ(read, t) << TargetYaml(t);
  }
  CalibrationTarget read;
  std::string error;
  ASSERT_TRUE(LoadTarget(Write("target_type: aprilgrid\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\n"
                               "tagSpacing: 0.3\n"),
                         &read, &error))
      << error;
  EXPECT_EQ(read.tag_family, "t36h11");
  EXPECT_EQ(read.tag_border_bits, 2) << "Kalibr's print without a border key";
  ASSERT_TRUE(LoadTarget(Write("target_type: aprilgrid\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\n"
                               "tagSpacing: 0.3\nblackTagBorder: 1\n"),
                         &read, &error))
      << error;
  EXPECT_EQ(read.tag_border_bits, 1);
}

TEST_F(AprilgridFileTest, BadFamiliesNameFileFieldAndReason) {
  const std::string grid = "target_type: aprilgrid\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\n";
  const std::pair<std::string, std::string> cases[] = {
      {grid + "tagSpacing: 0.3\ntagFamily: t99h1\n", "tagFamily: unsupported 't99h1'"},
      {grid + "tagSpacing: 0.3\ntagFamily: [t36h11]\n", "tagFamily: expected a name"},
      {grid, "tagSpacing: missing"},
      {grid + "tagSpacing: 0.3\nblackTagBorder: 3\n", "blackTagBorder: unsupported 3"},
      {grid + "tagSpacing: 0.3\nblackTagBorder: wide\n", "blackTagBorder: expected an integer"},
  };
  for (const auto& [text, message] : cases) {
    CalibrationTarget t;
    std::string error;
    const fs::path p = Write(text);
    EXPECT_FALSE(LoadTarget(p, &t, &error));
    EXPECT_NE(error.find(p.string() + ": " + message), std::string::npos) << error;
  }
}

const fs::path kSet = fs::path(CORRAL_DATA_DIR) / "apriltag-testdata";

// The library detector with the reference test's settings (quad_decimate 1,
// refine_edges and deglitch off) finds the tags of the ground truth files, every corner
// within 0.2 px per coordinate (SOURCE.md: OpenCV's JPEG decoding moves
// them by up to 0.14 px).
TEST(AprilTagRealData, DetectorMatchesTheGroundTruth) {
  const char* const images[] = {"33369213973_9d9bb4cc96_c", "34085369442_304b6bafd9_c",
                                "34139872896_defdb2f8d9_c"};
  CORRAL_SKIP_WITHOUT_DATA(fs::exists(kSet / (std::string(images[0]) + ".txt")), kSet);
  AprilgridDetector::Options options;
  options.refine_edges = false;
  options.deglitch = false;
  AprilgridDetector detector = MakeDetector(Grid(1, 1), options);
  for (const char* name : images) {
    SCOPED_TRACE(name);
    const cv::Mat gray =
        cv::imread((kSet / (std::string(name) + ".jpg")).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(gray.empty());
    const std::vector<AprilTag> tags = detector.DetectTags(gray);
    std::ifstream in(kSet / (std::string(name) + ".txt"));
    std::string line;
    size_t expected = 0;
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      ++expected;
      for (char& ch : line) {
        if (ch == ',' || ch == '(' || ch == ')') ch = ' ';
      }
      std::istringstream fields(line);
      AprilTag truth;
      fields >> truth.id;
      for (auto& corner : truth.corners_px) fields >> corner.x() >> corner.y();
      ASSERT_TRUE(fields) << line;
      const bool found = std::any_of(tags.begin(), tags.end(), [&](const AprilTag& tag) {
        if (tag.id != truth.id) return false;
        for (int m = 0; m < 4; ++m) {
          if ((tag.corners_px[m] - truth.corners_px[m]).cwiseAbs().maxCoeff() > 0.2) return false;
        }
        return true;
      });
      EXPECT_TRUE(found) << "no detection within 0.2 px of " << line;
    }
    EXPECT_EQ(tags.size(), expected);
  }
}

}  // namespace
}  // namespace corral
