// The gnuplot figure writer: a real PNG and its script; histogram density.
#include <gtest/gtest.h>

#include <cmath>

#include "figures.h"
#include "study_test_util.h"

namespace rig::rigcal {
namespace {

TEST(Figures, WritesPngAndScript) {
  if (!gnuplot_available()) GTEST_SKIP() << "gnuplot not installed";
  // GIVEN two panels of a sine and a histogram WHEN written
  // THEN a PNG (signature, > 4 kB) and its .gp script exist
  const auto dir = study_test::fresh_dir("figures");
  Figure f;
  f.title = "test";
  f.columns = 2;
  Panel a;
  a.title = "sine";
  Series s;
  s.title = "sin";
  for (int i = 0; i < 200; ++i) {
    s.x.push_back(i * 0.05);
    s.y.push_back(std::sin(i * 0.05));
  }
  a.series.push_back(s);
  Panel b;
  b.title = "hist";
  std::vector<double> v;
  for (int i = 0; i < 100; ++i) v.push_back(std::sin(i * 1.7));
  b.series = histogram_with_normal(v, 0.7, 12);
  f.panels = {a, b};
  write_figure(dir / "f.png", f);
  EXPECT_TRUE(study_test::is_png(dir / "f.png"));
  EXPECT_TRUE(std::filesystem::exists(dir / "f.gp"));
}

TEST(Figures, HistogramIsADensity) {
  // GIVEN 1000 values WHEN binned THEN the boxes integrate to 1 and the
  // normal curve peaks at 1 / (sigma sqrt(2 pi))
  std::vector<double> v;
  for (int i = 0; i < 1000; ++i) v.push_back(std::sin(i * 0.37));
  const auto s = histogram_with_normal(v, 0.5, 20);
  ASSERT_EQ(s.size(), 2u);
  const double w = s[0].x[1] - s[0].x[0];
  double area = 0;
  for (double y : s[0].y) area += y * w;
  EXPECT_NEAR(area, 1.0, 1e-9);
  double peak = 0;
  for (double y : s[1].y) peak = std::max(peak, y);
  EXPECT_NEAR(peak, 1.0 / (0.5 * std::sqrt(2.0 * kPi)), 1e-3);
}

}  // namespace
}  // namespace rig::rigcal
