#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "certreg/tools/correspondence_file.hpp"
#include "certreg/tools/synthetic.hpp"

namespace certreg {
namespace {

CorrespondenceFile parse(const std::string& text) {
  std::istringstream stream(text);
  return parseCorrespondences(stream);
}

TEST(CorrespondenceFile, ParsesAllKindsWithCommentsBlankLinesAndCrlf) {
  const CorrespondenceFile file = parse(
      "# header\r\n"
      "\r\n"
      "point 1 2 3 4 5 6\r\n"
      "  line 1 2 3 4 5 6 0 0 1 2.5   # trailing comment\n"
      "plane 1e-3 -2 3 4 5 6 0 1 0\n");
  ASSERT_TRUE(file.ok()) << file.error;
  ASSERT_EQ(file.correspondences.size(), 3u);
  EXPECT_EQ(file.line_numbers, (std::vector<int>{3, 4, 5}));
  EXPECT_EQ(file.correspondences[0].type, PrimitiveType::kPoint);
  EXPECT_EQ(file.correspondences[1].type, PrimitiveType::kLine);
  EXPECT_EQ(file.correspondences[1].weight, 2.5);
  EXPECT_EQ(file.correspondences[1].target_direction, Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(file.correspondences[2].type, PrimitiveType::kPlane);
  EXPECT_EQ(file.correspondences[2].source_point.x(), 1e-3);
  EXPECT_EQ(file.correspondences[2].weight, 1.0);
}

TEST(CorrespondenceFile, ReportsTheLineOfEachError) {
  CorrespondenceFile file = parse("point 1 2 3 4 5 6\nsphere 1 2 3\n");
  EXPECT_EQ(file.error_line, 2);
  EXPECT_EQ(file.error, "unknown correspondence type 'sphere' (expected point, line or plane)");
  file = parse("\n\nplane 1 2 3 4 5 6 0 0\n");
  EXPECT_EQ(file.error_line, 3);
  EXPECT_EQ(file.error, "'plane' takes 9 numbers and an optional weight, got 8");
  file = parse("point 1 2 3 4 5 6x\n");
  EXPECT_EQ(file.error_line, 1);
  EXPECT_EQ(file.error, "not a number: '6x'");
  EXPECT_EQ(describeError("f.txt", file), "f.txt:1: not a number: '6x'");
}

// Every number reads as strtod reads it: random doubles in 17 and 9 significant digits, and the
// spellings beyond plain decimals (a leading '+', hexadecimal, infinity, out of range).
TEST(CorrespondenceFile, NumbersReadAsStrtodReadsThem) {
  std::mt19937_64 rng(32);
  std::uniform_real_distribution<double> mantissa(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-300, 300);
  std::vector<std::string> tokens = {"+1.5",     "0x1.8p1", "-inf", "INF", "1e400", "-1e-400",
                                     "4.9e-324", "1e-310",  ".5",   "5.",  "-0"};
  for (int i = 0; i < 2000; ++i) {
    const double value = std::ldexp(mantissa(rng), exponent(rng));
    char text[64];
    std::snprintf(text, sizeof text, i % 2 == 0 ? "%.17g" : "%.9g", value);
    tokens.emplace_back(text);
  }
  for (const std::string& token : tokens) {
    const CorrespondenceFile file = parse("point " + token + " 0 0 0 0 0\n");
    ASSERT_TRUE(file.ok()) << token << ": " << file.error;
    const double read = file.correspondences[0].source_point.x();
    const double expected = std::strtod(token.c_str(), nullptr);
    // Bit for bit (so -0 and 0 differ).
    EXPECT_EQ(std::signbit(read), std::signbit(expected)) << token;
    EXPECT_TRUE(read == expected || (std::isnan(read) && std::isnan(expected))) << token;
  }
}

TEST(CorrespondenceFile, ReportsAFileThatCannotBeReadWithoutALine) {
  CorrespondenceFile file = readCorrespondenceFile("/nonexistent/file.txt");
  EXPECT_FALSE(file.ok());
  EXPECT_FALSE(file.error_line);
  EXPECT_EQ(describeError("/nonexistent/file.txt", file),
            "/nonexistent/file.txt: cannot open file: No such file or directory");
  file = readCorrespondenceFile(CERTREG_TEST_DATA_DIR);
  EXPECT_FALSE(file.error_line);
  EXPECT_EQ(file.error, "cannot read file: it is a directory");
}

TEST(CorrespondenceFile, WriteThenReadRoundTripsExactly) {
  std::mt19937_64 rng(31);
  SyntheticSettings settings;
  settings.mix = {3, 3, 3};
  settings.sigma = 0.7;
  std::vector<Correspondence> written = generateProblem(settings, rng).correspondences;
  written[4].weight = 0.125;
  std::stringstream stream;
  writeCorrespondences(stream, written);
  const CorrespondenceFile file = parseCorrespondences(stream);
  ASSERT_TRUE(file.ok()) << file.error;
  ASSERT_EQ(file.correspondences.size(), written.size());
  for (std::size_t i = 0; i < written.size(); ++i) {
    EXPECT_EQ(file.correspondences[i].type, written[i].type);
    EXPECT_EQ(file.correspondences[i].source_point, written[i].source_point);
    EXPECT_EQ(file.correspondences[i].target_point, written[i].target_point);
    if (written[i].type != PrimitiveType::kPoint) {
      EXPECT_EQ(file.correspondences[i].target_direction, written[i].target_direction);
    }
    EXPECT_EQ(file.correspondences[i].weight, written[i].weight);
  }
}

}  // namespace
}  // namespace certreg
