// The collar detector's colour test of a pixel (perception/src/colour_classify.h):
// the scalar labels against a direct reading of HsvBounds::Contains and the
// nearest hue centre, and the AVX2 form against the scalar bit for bit, on
// random target sets (hue ranges through 360 and bounds on float hues among
// them), every channel triple of a 4-level grid with its neighbours, random
// pixels and rows of every length from 0 to past two vector widths.
#include "colour_classify.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace corral::internal {
namespace {

// Targets with random bounds: ranges through 360, a bound on a hue a pixel
// has (60 deg: pure yellow) or a float's neighbour of one, whole ranges,
// twins, and centres at 0 and 360.
std::vector<HueTarget> RandomTargets(std::mt19937* rng) {
  std::uniform_real_distribution<double> hue(0, 360), unit(0, 1);
  std::uniform_int_distribution<int> count(1, 6), kind(0, 5);
  std::vector<HueTarget> targets;
  const int n = count(*rng);
  for (int k = 0; k < n; ++k) {
    HsvBounds b;
    b.h_min = hue(*rng);
    b.h_max = hue(*rng);  // below h_min: through 360
    switch (kind(*rng)) {
      case 0:
        b.h_min = 60;
        break;
      case 1:
        b.h_max = std::nextafter(static_cast<double>(std::nextafter(120.f, 0.f)), 1e3);
        break;
      case 2:
        b.h_min = 0;
        b.h_max = 360;
        break;
      default:
        break;
    }
    b.s_min = 0.6 * unit(*rng);
    b.s_max = b.s_min + (1 - b.s_min) * unit(*rng);
    b.v_min = 0.6 * unit(*rng);
    b.v_max = b.v_min + (1 - b.v_min) * unit(*rng);
    targets.emplace_back(2 * k + 1, b, b.HueCentre());
    // A twin: the same bounds and centre, so ties go to the first.
    if (kind(*rng) == 0) targets.emplace_back(2 * k + 2, b, b.HueCentre());
  }
  // A centre at 360 and at 0, whose differences from hues 0 and 360 wrap.
  if (kind(*rng) == 0) targets.emplace_back(40, HsvBounds{}, 360.0);
  if (kind(*rng) == 0) targets.emplace_back(41, HsvBounds{}, 0.0);
  return targets;
}

// Every (b, g, r) of levels 0, 85, 170, 255 and their neighbours +-1, then
// random pixels: 3 bytes a pixel.
std::vector<uint8_t> Pixels(std::mt19937* rng) {
  std::vector<int> levels;
  for (const int l : {0, 85, 170, 255}) {
    for (int d = -1; d <= 1; ++d) {
      if (l + d >= 0 && l + d <= 255) levels.push_back(l + d);
    }
  }
  std::vector<uint8_t> bgr;
  for (const int b : levels) {
    for (const int g : levels) {
      for (const int r : levels) bgr.insert(bgr.end(), {uint8_t(b), uint8_t(g), uint8_t(r)});
    }
  }
  std::uniform_int_distribution<int> byte(0, 255);
  for (int i = 0; i < 20000; ++i) bgr.push_back(static_cast<uint8_t>(byte(*rng)));
  return bgr;
}

TEST(ColourClassifier, ScalarIsTheNearestCentreWhoseBoundsHoldThePixel) {
  std::mt19937 rng(3);
  int labelled = 0;
  for (int set = 0; set < 20; ++set) {
    const std::vector<HueTarget> targets = RandomTargets(&rng);
    const ColourClassifier classifier(targets, 0.1f, 20.f);
    const std::vector<uint8_t> bgr = Pixels(&rng);
    for (size_t i = 0; i + 3 <= bgr.size(); i += 3) {
      const int b = bgr[i], g = bgr[i + 1], r = bgr[i + 2];
      const int mx = std::max({r, g, b}), mn = std::min({r, g, b});
      int want = -1;
      if (mx > mn && mx >= 20 && (mx - mn) >= 0.1f * static_cast<float>(mx)) {
        const float hue = Hue(r, g, b, mx, mn);
        double best = 1e9;
        for (const HueTarget& t : targets) {
          if (!t.bounds.Contains(hue, static_cast<double>(mx - mn) / mx, mx / 255.0)) continue;
          const double d = std::abs(HueDiff(hue, t.centre));
          if (d < best) {
            best = d;
            want = t.label;
          }
        }
      }
      ASSERT_EQ(classifier.Label(b, g, r), want) << b << " " << g << " " << r;
      labelled += want >= 0;
    }
  }
  EXPECT_GT(labelled, 10000);  // the sets label a good share of the pixels
}

#if defined(__x86_64__) && defined(__GNUC__)
TEST(ColourClassifier, Avx2IsScalarBitForBit) {
  if (!HasAvx2()) GTEST_SKIP() << "the CPU has no AVX2";
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> unit(0, 1);
  for (int set = 0; set < 20; ++set) {
    const ColourClassifier classifier(RandomTargets(&rng), 0.3f * unit(rng), 100 * unit(rng));
    const std::vector<uint8_t> bgr = Pixels(&rng);
    const int n = static_cast<int>(bgr.size() / 3);
    std::vector<int8_t> want(n), got(n);
    classifier.ClassifyScalar(bgr.data(), n, want.data());
    classifier.ClassifyAvx2(bgr.data(), n, got.data());
    ASSERT_EQ(got, want) << "set " << set;
    // Rows of every length, from every offset of a vector, none written past.
    for (int len = 0; len <= 40; ++len) {
      for (int from = 0; from < 8; ++from) {
        std::vector<int8_t> row(len + 16, 99);
        classifier.ClassifyAvx2(bgr.data() + 3 * from, len, row.data());
        for (int i = 0; i < len; ++i) ASSERT_EQ(row[i], want[from + i]) << len << " " << i;
        for (int i = len; i < len + 16; ++i) ASSERT_EQ(row[i], 99) << len << " " << i;
      }
    }
  }
}
#endif

TEST(ColourClassifier, DispatchIsScalar) {
  std::mt19937 rng(11);
  const ColourClassifier classifier(RandomTargets(&rng), 0.2f, 30.f);
  const std::vector<uint8_t> bgr = Pixels(&rng);
  const int n = static_cast<int>(bgr.size() / 3);
  std::vector<int8_t> want(n), got(n);
  classifier.ClassifyScalar(bgr.data(), n, want.data());
  classifier.Classify(bgr.data(), n, got.data());
  EXPECT_EQ(got, want);
}

TEST(ColourClassifier, NoTargetsOrFloorsThatNothingPassesLabelNothing) {
  std::mt19937 rng(13);
  const std::vector<uint8_t> bgr = Pixels(&rng);
  const int n = static_cast<int>(bgr.size() / 3);
  std::vector<int8_t> got(n, 5);
  ColourClassifier({}, 0.f, 0.f).Classify(bgr.data(), n, got.data());
  EXPECT_EQ(got, std::vector<int8_t>(n, -1));
  std::fill(got.begin(), got.end(), 5);
  ColourClassifier(RandomTargets(&rng), 0.f, 256.f).Classify(bgr.data(), n, got.data());
  EXPECT_EQ(got, std::vector<int8_t>(n, -1));
}

}  // namespace
}  // namespace corral::internal
