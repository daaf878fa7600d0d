// The report's plots (app/plot.h): pixels checked against the stated axis ranges. The mapping is
// recomputed here from the layout's plot area and the range (row = top + (y_max - y) /
// (y_max - y_min) x (height - 1)), so a wrong mapping, a band in the wrong rows or a line drawn
// at the wrong height fails. Tolerances: 1 px, the rounding of a data value to a pixel row.

#include "plot.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <clocale>
#include <cmath>
#include <filesystem>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

namespace pliant::test {
namespace {

using app::PlotColor;
using app::PlotLayout;
using app::PlotSpec;

// Row and column of a data value inside the layout's area (the closed form the renderer promises).
double RowOf(const PlotLayout& l, double y) {
  return l.area.y + (l.y_max - y) / (l.y_max - l.y_min) * (l.area.height - 1);
}
double ColOf(const PlotLayout& l, double x) {
  return l.area.x + (x - l.x_min) / (l.x_max - l.x_min) * (l.area.width - 1);
}

bool Is(const cv::Mat& img, int row, int col, const PlotColor& c) {
  const cv::Vec3b p = img.at<cv::Vec3b>(row, col);
  return p[0] == c.b && p[1] == c.g && p[2] == c.r;
}

// Rows of column `col` with colour `c`.
std::vector<int> RowsWith(const cv::Mat& img, int col, const PlotColor& c) {
  std::vector<int> rows;
  for (int r = 0; r < img.rows; ++r)
    if (Is(img, r, col, c)) rows.push_back(r);
  return rows;
}

int CountColor(const cv::Mat& img, const PlotColor& c) {
  int n = 0;
  for (int r = 0; r < img.rows; ++r)
    for (int col = 0; col < img.cols; ++col) n += Is(img, r, col, c);
  return n;
}

PlotSpec FixedRanges() {
  PlotSpec spec;
  spec.title = "test";
  spec.fixed_x = true;
  spec.x_min = 0.0;
  spec.x_max = 10.0;
  spec.fixed_y = true;
  spec.y_min = 0.0;
  spec.y_max = 10.0;
  return spec;
}

const PlotColor kBand{10, 200, 90};
const PlotColor kLine{200, 20, 150};

TEST(Plot, BandShadingFillsExactlyTheRowsOfItsRange) {
  PlotSpec spec = FixedRanges();
  spec.bands.push_back({2.0, 4.0, kBand, "band"});
  cv::Mat img;
  PlotLayout l;
  ASSERT_TRUE(app::RenderPlot(spec, &img, &l).ok());
  ASSERT_EQ(img.cols, spec.width);
  ASSERT_EQ(img.rows, spec.height);
  const double top = RowOf(l, 4.0), bottom = RowOf(l, 2.0);
  // A column at x = 1 (between grid lines at 0 and 2 of the 0..10 ticks).
  const int col = static_cast<int>(std::lround(ColOf(l, 1.0)));
  const std::vector<int> rows = RowsWith(img, col, kBand);
  ASSERT_FALSE(rows.empty());
  EXPECT_NEAR(rows.front(), top, 1.0);
  EXPECT_NEAR(rows.back(), bottom, 1.0);
  // Contiguous: every row between is shaded.
  EXPECT_EQ(static_cast<int>(rows.size()), rows.back() - rows.front() + 1);
  // Across the whole area's width.
  const int mid_row = static_cast<int>(std::lround(RowOf(l, 3.0)));
  EXPECT_TRUE(Is(img, mid_row, l.area.x + 1, kBand));
  EXPECT_TRUE(Is(img, mid_row, l.area.x + l.area.width - 2, kBand));
  EXPECT_FALSE(Is(img, mid_row, l.area.x - 3, kBand));  // not in the margin
}

TEST(Plot, ConstantSeriesDrawsAtItsRow) {
  PlotSpec spec = FixedRanges();
  app::PlotSeries s;
  s.color = kLine;
  s.thickness = 1;
  for (int i = 0; i <= 100; ++i) {
    s.x.push_back(0.1 * i);
    s.y.push_back(3.0);
  }
  spec.series.push_back(s);
  cv::Mat img;
  PlotLayout l;
  ASSERT_TRUE(app::RenderPlot(spec, &img, &l).ok());
  EXPECT_FALSE(l.empty);
  for (double x : {0.5, 5.3, 9.7}) {
    const std::vector<int> rows = RowsWith(img, static_cast<int>(std::lround(ColOf(l, x))), kLine);
    ASSERT_FALSE(rows.empty()) << "x " << x;
    for (int r : rows) EXPECT_NEAR(r, RowOf(l, 3.0), 1.0) << "x " << x;
  }
}

TEST(Plot, AutomaticRangeEnclosesTheDataOnNiceTicks) {
  PlotSpec spec;
  app::PlotSeries s;
  s.x = {0.0, 1.0, 2.0};
  s.y = {0.3, 12.3, 7.0};
  spec.series.push_back(s);
  spec.y_from_zero = true;
  cv::Mat img;
  PlotLayout l;
  ASSERT_TRUE(app::RenderPlot(spec, &img, &l).ok());
  EXPECT_LE(l.y_min, 0.0);
  EXPECT_GE(l.y_max, 12.3);
  EXPECT_EQ(l.y_ticks.front(), l.y_min);
  EXPECT_EQ(l.y_ticks.back(), l.y_max);
}

TEST(Plot, NiceTicksFollowHeckbert) {
  // Heckbert 1990 by hand: (0, 12.3, 6 ticks): raw step 2.46, nicenum(2.46, round) = 2 (2.46 < 3),
  // ends floor(0 / 2) x 2 = 0 and ceil(12.3 / 2) x 2 = 14.
  std::vector<double> t = app::NiceTicks(0.0, 12.3, 6, false);
  ASSERT_EQ(t.size(), 8u);
  for (int i = 0; i < 8; ++i) EXPECT_DOUBLE_EQ(t[i], 2.0 * i);
  // (-3.7, 41, 5 ticks): raw step 11.175 -> 10 (1.1175 < 1.5); ends -10 and 50.
  t = app::NiceTicks(-3.7, 41.0, 5, false);
  ASSERT_EQ(t.size(), 7u);
  for (int i = 0; i < 7; ++i) EXPECT_DOUBLE_EQ(t[i], -10.0 + 10.0 * i);
  // (0, 1, 5 ticks): range 1, step nicenum(0.25, round) = 0.2: 0, 0.2, ..., 1.
  t = app::NiceTicks(0.0, 1.0, 5, false);
  ASSERT_EQ(t.size(), 6u);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(t[i], 0.2 * i, 1e-12);
  // (1, 3 attempts, integer steps): a step of 0.5 would be nice, integers force 1.
  t = app::NiceTicks(1.0, 3.0, 5, true);
  for (size_t i = 1; i < t.size(); ++i) EXPECT_DOUBLE_EQ(t[i] - t[i - 1], 1.0);
  // A degenerate range is widened, not a division by zero.
  t = app::NiceTicks(5.0, 5.0, 5, false);
  ASSERT_GE(t.size(), 2u);
  EXPECT_LT(t.front(), 5.0);
  EXPECT_GT(t.back(), 5.0);
}

TEST(Plot, TickLabelsAreLocaleIndependent) {
  // Under a locale with a decimal comma (when installed) the labels keep the point.
  const std::string old = std::setlocale(LC_NUMERIC, nullptr);
  std::setlocale(LC_NUMERIC, "de_DE.UTF-8");
  EXPECT_EQ(app::FormatTick(0.25, 0.05), "0.25");
  EXPECT_EQ(app::FormatTick(1500.0, 500.0), "1500");
  EXPECT_EQ(app::FormatTick(-1e-17, 0.2), "0.0");  // no "-0.0" from rounding
  EXPECT_EQ(app::FormatTick(-2.5, 0.5), "-2.5");
  std::setlocale(LC_NUMERIC, old.c_str());
}

TEST(Plot, EmptySeriesShowsTheEmptyMessage) {
  PlotSpec spec;
  spec.series.emplace_back();  // no points
  spec.empty_message = "no data";
  cv::Mat img;
  PlotLayout l;
  ASSERT_TRUE(app::RenderPlot(spec, &img, &l).ok());
  EXPECT_TRUE(l.empty);
  // The message is drawn in the middle of the area: some pixels there are not white.
  const cv::Mat middle = img(cv::Rect(l.area.x + l.area.width / 3, l.area.y + l.area.height / 3,
                                      l.area.width / 3, l.area.height / 3));
  int ink = 0;
  for (int r = 0; r < middle.rows; ++r)
    for (int c = 0; c < middle.cols; ++c) ink += middle.at<cv::Vec3b>(r, c) != cv::Vec3b(255, 255, 255) &&
                                                middle.at<cv::Vec3b>(r, c) != cv::Vec3b(232, 232, 232);
  EXPECT_GT(ink, 50);
}

TEST(Plot, NonFiniteValuesAreSkippedAndBreakTheLine) {
  PlotSpec spec = FixedRanges();
  app::PlotSeries s;
  s.color = kLine;
  s.thickness = 1;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i <= 10; ++i) {
    s.x.push_back(i);
    s.y.push_back(i == 5 ? nan : 6.0);
  }
  s.x.push_back(std::numeric_limits<double>::infinity());
  s.y.push_back(6.0);
  spec.series.push_back(s);
  spec.fixed_x = false;  // the automatic range must ignore the NaN and the infinity
  cv::Mat img;
  PlotLayout l;
  ASSERT_TRUE(app::RenderPlot(spec, &img, &l).ok());
  EXPECT_TRUE(std::isfinite(l.x_min) && std::isfinite(l.x_max));
  // The finite x span 0..10 with 3 % of room, on nice ticks: 0..12 (step 2); never the infinity.
  EXPECT_EQ(l.x_min, 0.0);
  EXPECT_GE(l.x_max, 10.0);
  EXPECT_LE(l.x_max, 12.0);
  // Drawn on both sides of the gap, not across it (x 4..6 are not joined).
  EXPECT_FALSE(RowsWith(img, static_cast<int>(std::lround(ColOf(l, 2.0))), kLine).empty());
  EXPECT_FALSE(RowsWith(img, static_cast<int>(std::lround(ColOf(l, 8.0))), kLine).empty());
  EXPECT_TRUE(RowsWith(img, static_cast<int>(std::lround(ColOf(l, 5.0))), kLine).empty());
}

TEST(Plot, HugeValuesOutsideAFixedRangeAreClippedNotWrapped) {
  PlotSpec spec = FixedRanges();
  app::PlotSeries s;
  s.color = kLine;
  s.x = {0.0, 5.0, 10.0};
  s.y = {1e300, -1e300, 1e300};
  spec.series.push_back(s);
  cv::Mat img;
  PlotLayout l;
  ASSERT_TRUE(app::RenderPlot(spec, &img, &l).ok());
  // Nothing of the series outside the plot area.
  int outside = 0;
  for (int r = 0; r < img.rows; ++r)
    for (int c = 0; c < img.cols; ++c)
      if (!l.area.contains({c, r})) outside += Is(img, r, c, kLine);
  EXPECT_EQ(outside, 0);
}

TEST(Plot, BadSpecsAreErrorsNamingTheField) {
  PlotSpec spec;
  app::PlotSeries bad;
  bad.x = {0.0, 1.0};
  bad.y = {0.0};
  spec.series.push_back(bad);
  cv::Mat img;
  PlotLayout l;
  core::Status st = app::RenderPlot(spec, &img, &l);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("series[0]"), std::string::npos) << st.message();
  spec = PlotSpec();
  spec.width = 10;
  st = app::RenderPlot(spec, &img, &l);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("size"), std::string::npos) << st.message();
  spec = PlotSpec();
  spec.fixed_y = true;
  spec.y_min = 1.0;
  spec.y_max = 1.0;
  st = app::RenderPlot(spec, &img, &l);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("y range"), std::string::npos) << st.message();
}

TEST(Plot, WritesAPngOfTheStatedSize) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("pliant_plot_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  PlotSpec spec = FixedRanges();
  spec.width = 640;
  spec.height = 300;
  app::PlotSeries diagonal;
  diagonal.x = {0.0, 10.0};
  diagonal.y = {0.0, 10.0};
  diagonal.color = kLine;
  spec.series.push_back(diagonal);
  spec.markers.push_back({5.0, {90, 90, 90}, "event"});
  spec.hlines.push_back({8.0, {214, 39, 40}, 1, "limit"});
  spec.x_label = "time (s)";
  spec.y_label = "|F| (N)";
  const std::string path = (dir / "plot.png").string();
  ASSERT_TRUE(app::WritePlotPng(spec, path, nullptr).ok());
  const cv::Mat back = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_FALSE(back.empty());
  EXPECT_EQ(back.cols, 640);
  EXPECT_EQ(back.rows, 300);
  EXPECT_GT(CountColor(back, kLine), 100);  // a diagonal across a ~500 px area (lossless PNG)
  // Not a PNG name, and a directory that does not exist: errors naming the file.
  core::Status st = app::WritePlotPng(spec, (dir / "plot.jpg").string(), nullptr);
  EXPECT_FALSE(st.ok());
  st = app::WritePlotPng(spec, (dir / "missing" / "plot.png").string(), nullptr);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("missing"), std::string::npos) << st.message();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace pliant::test
