#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "certreg/so3.hpp"
#include "certreg/version.hpp"
#include "test_utils.hpp"

namespace {

struct CliRun {
  int exit_code;
  std::string out;
  std::string err;
};

// Runs the certreg executable with the given arguments, capturing stdout and stderr.
CliRun runCli(const std::string& arguments) {
  // One file per process and call: ctest runs tests in parallel processes.
  static int calls = 0;
  const std::string err_path = testing::TempDir() + "certreg_cli_stderr_" +
                               std::to_string(getpid()) + "_" + std::to_string(calls++) + ".txt";
  // A command that hangs fails the test (exit 124) instead of stalling it.
  const std::string command =
      "timeout 120 " + std::string(CERTREG_CLI) + " " + arguments + " 2>" + err_path;
  FILE* pipe = popen(command.c_str(), "r");
  std::string out;
  std::array<char, 4096> buffer{};
  for (std::size_t n; (n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0;)
    out.append(buffer.data(), n);
  const int status = pclose(pipe);
  std::stringstream err;
  err << std::ifstream(err_path).rdbuf();
  std::remove(err_path.c_str());
  return {WEXITSTATUS(status), out, err.str()};
}

std::string writeTemp(const std::string& name, const std::string& text) {
  std::string path = testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

TEST(Cli, SolveJsonCertifiesTheSpaceStationOptimum) {
  const std::string path = certreg::test::sharedDataPath("space_station.txt");
  CERTREG_SKIP_WITHOUT(path);
  const CliRun run = runCli("solve --json " + path);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json result = nlohmann::json::parse(run.out);
  EXPECT_EQ(result["status"], "certified");
  EXPECT_EQ(result["relaxation"], "strengthened");
  EXPECT_NEAR(result["cost"].get<double>(), 0.0147391206, 1e-8 * 0.0147391206);
  Eigen::Matrix3d R;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) R(i, j) = result["rotation"][i][j].get<double>();
  }
  Eigen::Matrix3d R_reference;
  R_reference << -0.99775967, 0.0668582, -0.00237206, -0.06687024, -0.99774695, 0.00542251,
      -0.00200417, 0.00556898, 0.99998248;
  EXPECT_LE(certreg::geodesicAngle(R, certreg::projectToSO3(R_reference)) * 180.0 / M_PI, 1e-6);
  for (const char* key : {"file", "translation", "lower_bound", "relative_gap", "min_eigenvalue",
                          "second_eigenvalue", "m_hat", "iterations", "solve_time_us"}) {
    EXPECT_TRUE(result.contains(key)) << key;
  }
  EXPECT_FALSE(result.contains("error"));
  // The proved gap covers the computed one, and is within 1e-8 of the cost (1.4e-9 measured:
  // the proof's resolution on this problem, above 1e-9, so that the absolute floor decides).
  const std::set<std::string> tests = {"relative", "absolute_floor"};
  EXPECT_EQ(tests.count(result["certified_by"].get<std::string>()), 1u) << result["certified_by"];
  const double absolute_gap = result["absolute_gap"].get<double>();
  EXPECT_GE(absolute_gap, result["cost"].get<double>() - result["lower_bound"].get<double>());
  EXPECT_LE(absolute_gap, 1e-8 * result["cost"].get<double>());
}

TEST(Cli, InvalidUtf8InAFileGetsItsJsonLineAndTheNextFileIsStillSolved) {
  const std::string good = writeTemp("utf8_good.txt", "");
  ASSERT_EQ(runCli("generate --mhat 12 --sigma 0.1 --seed 3 -o " + good).exit_code, 0);
  const std::string garbage = writeTemp("utf8_garbage.txt", "\xff\xfe\x01 1 2 3\n");
  const CliRun run = runCli("solve --json " + good + " " + garbage + " " + good);
  EXPECT_EQ(run.exit_code, 2);
  std::istringstream lines(run.out);
  std::vector<nlohmann::json> results;
  for (std::string line; std::getline(lines, line);) results.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(results.size(), 3u) << run.out << run.err;
  EXPECT_EQ(results[0]["status"], "certified");
  EXPECT_EQ(results[1]["status"], "invalid_input");
  EXPECT_EQ(results[2]["status"], "certified");
  // The bytes are escaped, in the JSON and on stderr alike.
  const std::string error = results[1]["error"].get<std::string>();
  EXPECT_NE(error.find("\\xff\\xfe\\x01"), std::string::npos) << error;
  EXPECT_NE(run.err.find("\\xff\\xfe\\x01"), std::string::npos) << run.err;
  EXPECT_EQ(run.err.find('\xff'), std::string::npos);
}

TEST(Cli, MalformedFileIsReportedAndTheOthersStillSolved) {
  const std::string good = writeTemp("good.txt", "");
  ASSERT_EQ(runCli("generate --mhat 12 --sigma 0.1 --seed 3 -o " + good).exit_code, 0);
  const std::string bad = writeTemp("bad.txt", "point 1 2 3 4 5 6\npoint 1 2 3 4 5\n");
  const std::string zero = writeTemp("zero.txt",
                                     "point 0 0 0 0 0 0\npoint 1 0 0 1 0 0\n\n"
                                     "plane 0 1 0 0 1 0 0 0 0\npoint 0 0 1 0 0 1\n");
  const CliRun run = runCli("solve --json " + bad + " " + good + " " + zero);
  EXPECT_EQ(run.exit_code, 2);
  std::istringstream lines(run.out);
  std::string line;
  std::getline(lines, line);
  nlohmann::json first = nlohmann::json::parse(line);
  EXPECT_EQ(first["status"], "invalid_input");
  EXPECT_EQ(first["error"], bad + ":2: 'point' takes 6 numbers and an optional weight, got 5");
  for (const char* key :
       {"cost", "lower_bound", "absolute_gap", "relative_gap", "min_eigenvalue"}) {
    EXPECT_TRUE(first[key].is_null()) << key << " of a file not solved: " << first[key];
  }
  EXPECT_EQ(first["certified_by"], "none");
  std::getline(lines, line);
  EXPECT_EQ(nlohmann::json::parse(line)["status"], "certified");
  std::getline(lines, line);
  nlohmann::json third = nlohmann::json::parse(line);
  EXPECT_EQ(third["status"], "invalid_input");
  EXPECT_EQ(third["error"], zero + ":4: zero plane normal");
  EXPECT_NE(run.err.find(bad + ":2: 'point' takes 6 numbers"), std::string::npos);
  EXPECT_NE(run.err.find(zero + ":4: zero plane normal"), std::string::npos);
}

TEST(Cli, GeneratedProblemRecordsTheTruePoseAndSolvesToIt) {
  const std::string path = writeTemp("noise_free.txt", "");
  ASSERT_EQ(
      runCli("generate --points 1 --lines 2 --planes 3 --sigma 0 --seed 9 -o " + path).exit_code,
      0);
  std::ifstream file(path);
  std::string header;
  std::getline(file, header);
  EXPECT_NE(header.find("1 points, 2 lines, 3 planes (m_hat 10)"), std::string::npos) << header;
  std::string rotation_line;
  std::getline(file, rotation_line);
  std::istringstream rotation_words(rotation_line.substr(rotation_line.find(':') + 1));
  Eigen::Matrix3d R_true;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) rotation_words >> R_true(i, j);
  }
  const CliRun run = runCli("solve --json " + path);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json result = nlohmann::json::parse(run.out);
  EXPECT_EQ(result["status"], "certified");
  Eigen::Matrix3d R;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) R(i, j) = result["rotation"][i][j].get<double>();
  }
  EXPECT_LE(certreg::geodesicAngle(R, R_true), 1e-9);
}

// A generated problem with 60% outliers: solve --robust finds exactly the generator's inliers,
// certified, at the true pose; plain solve does not get there.
TEST(Cli, RobustSolveFindsTheGeneratedInliers) {
  const std::string path = testing::TempDir() + "robust_problem.txt";
  ASSERT_EQ(
      runCli("generate --points 60 --planes 40 --sigma 0.01 --outliers 0.6 --seed 3 -o " + path)
          .exit_code,
      0);
  std::ifstream file(path);
  std::string line;
  Eigen::Matrix3d R_true = Eigen::Matrix3d::Zero();
  std::set<std::size_t> outliers;
  while (std::getline(file, line) && line.rfind('#', 0) == 0) {
    std::istringstream words(line.substr(line.find(':') + 1));
    if (line.find("true R_target_source") != std::string::npos) {
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) words >> R_true(i, j);
      }
    }
    if (line.find("# outliers") == 0) {
      for (std::size_t i; words >> i;) outliers.insert(i);
    }
  }
  ASSERT_EQ(outliers.size(), 60u);
  const CliRun run = runCli("solve --robust --noise-bound 0.06 --json " + path);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json result = nlohmann::json::parse(run.out);
  EXPECT_EQ(result["status"], "certified");
  std::vector<std::size_t> expected;
  for (std::size_t i = 0; i < 100; ++i) {
    if (outliers.count(i) == 0) expected.push_back(i);
  }
  EXPECT_EQ(result["inliers"].get<std::vector<std::size_t>>(), expected);
  EXPECT_GE(result["tls_cost"].get<double>(), result["cost"].get<double>());
  EXPECT_EQ(result["noise_bound"].get<double>(), 0.06);
  EXPECT_EQ(result["anchor_bound"].get<double>(), 0.0);
  const auto rotationOf = [](const nlohmann::json& json) {
    Eigen::Matrix3d R;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) R(i, j) = json["rotation"][i][j].get<double>();
    }
    return R;
  };
  EXPECT_LE(certreg::geodesicAngle(rotationOf(result), R_true), 0.5 * M_PI / 180.0);
  const CliRun plain = runCli("solve --json " + path);
  EXPECT_GT(certreg::geodesicAngle(rotationOf(nlohmann::json::parse(plain.out)), R_true),
            2.0 * M_PI / 180.0);
}

TEST(Cli, RobustSolveNeedsAPositiveFiniteNoiseBoundAndAFiniteAnchorBound) {
  const std::string path = writeTemp("robust_options.txt", "point 0 0 0 1 1 1\n");
  for (const char* options : {"--robust", "--noise-bound 0.1", "--robust --noise-bound 0",
                              "--robust --noise-bound nan", "--robust --noise-bound -1",
                              "--anchor-bound 0.1", "--robust --noise-bound 0.1 --anchor-bound -1",
                              "--robust --noise-bound 0.1 --anchor-bound inf"}) {
    const CliRun run = runCli(std::string("solve ") + options + " " + path);
    EXPECT_EQ(run.exit_code, 2) << options << ": " << run.err;
  }
}

TEST(Cli, UnreadableFileAndBadOptions) {
  CliRun run = runCli("solve /nonexistent/x.txt");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("/nonexistent/x.txt: cannot open file: No such file or directory"),
            std::string::npos)
      << run.err;
  run = runCli("solve --relaxation nonsense /nonexistent/x.txt");
  EXPECT_EQ(run.exit_code, 2);
  run = runCli("");
  EXPECT_EQ(run.exit_code, 2);
}

// Splits one CSV line (no quoting in certreg's CSV).
std::vector<std::string> csvFields(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream stream(line);
  for (std::string field; std::getline(stream, field, ',');) fields.push_back(field);
  return fields;
}

TEST(Cli, EvalSyntheticWritesTheCsvContractAndStrengthenedIsAlwaysOptimal) {
  const std::string csv = testing::TempDir() + "eval.csv";
  const CliRun run =
      runCli("eval synthetic --mhat 7 --sigma 1.0 --trials 30 --threads 2 --csv " + csv);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::ifstream file(csv);
  std::string line;
  std::getline(file, line);
  EXPECT_EQ(line, "experiment,mhat,sigma,trial,method,cost,optimal,certified,gap,time_us,status");
  std::map<std::string, int> rows, optimal, certified;
  std::set<std::string> trials;
  while (std::getline(file, line)) {
    const std::vector<std::string> fields = csvFields(line);
    ASSERT_EQ(fields.size(), 11u) << line;
    EXPECT_EQ(fields[0], "synthetic");
    EXPECT_EQ(fields[1], "7");
    EXPECT_EQ(std::stod(fields[2]), 1.0);
    trials.insert(fields[3]);
    ASSERT_TRUE(fields[6] == "0" || fields[6] == "1") << line;
    ASSERT_TRUE(fields[7] == "0" || fields[7] == "1") << line;
    // No method beats the certified optimum by more than its certificate's gap: 1e-9 of the
    // cost, or the absolute floor, 1e-10 ||Q||_F with ||Q||_F below 10 on these problems.
    EXPECT_GE(std::stod(fields[8]), -1e-9 * std::stod(fields[5]) - 1e-9) << line;
    ++rows[fields[4]];
    optimal[fields[4]] += fields[6] == "1";
    certified[fields[4]] += fields[7] == "1";
  }
  EXPECT_EQ(trials.size(), 30u);
  EXPECT_EQ(rows,
            (std::map<std::string, int>{{"local", 30}, {"olsson", 30}, {"strengthened", 30}}));
  EXPECT_EQ(optimal["strengthened"], 30);
  EXPECT_EQ(certified["strengthened"], 30);
  EXPECT_LT(certified["olsson"], 15);  // about 5% at m_hat 7, sigma 1
  EXPECT_EQ(certified["local"], 0);
  EXPECT_NE(run.out.find("strengthened"), std::string::npos);
  EXPECT_NE(run.out.find("median_us"), std::string::npos);
}

TEST(Cli, EvalRangesMakeOneCellPerValue) {
  const std::string csv = testing::TempDir() + "eval_ranges.csv";
  const CliRun run = runCli(
      "eval synthetic --mhat 7:9 --sigma 0:0.2:0.1 --trials 2 --methods local --label sweep "
      "--csv " +
      csv);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::ifstream file(csv);
  std::string line;
  std::getline(file, line);
  std::set<std::pair<std::string, double>> cells;
  int count = 0;
  while (std::getline(file, line)) {
    const std::vector<std::string> fields = csvFields(line);
    EXPECT_EQ(fields[0], "sweep");
    cells.insert({fields[1], std::stod(fields[2])});
    ++count;
  }
  EXPECT_EQ(count, 3 * 3 * 2);
  EXPECT_EQ(cells.size(), 9u);
}

TEST(Cli, EvalSubsetsDrawFromTheFile) {
  const std::string path = certreg::test::sharedDataPath("space_station.txt");
  CERTREG_SKIP_WITHOUT(path);
  const std::string csv = testing::TempDir() + "eval_subsets.csv";
  const CliRun run = runCli("eval subsets " + path + " --mhat 7,12 --trials 10 --csv " + csv);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::ifstream file(csv);
  std::string line;
  std::getline(file, line);
  int strengthened_certified = 0;
  int rows = 0;
  while (std::getline(file, line)) {
    const std::vector<std::string> fields = csvFields(line);
    EXPECT_EQ(fields[0], "subsets");
    EXPECT_TRUE(fields[1] == "7" || fields[1] == "12") << line;
    ++rows;
    if (fields[4] != "strengthened") continue;
    if (fields[7] == "1") {
      ++strengthened_certified;
    } else {
      // Reported, not hidden: without a certificate there is no f*, so no gap.
      EXPECT_EQ(fields[8], "nan") << line;
    }
  }
  EXPECT_EQ(rows, 2 * 10 * 3);
  // One m_hat = 7 subset of the Space Station (trial 8 of seed 1, two parallel planes) has a
  // dual without strict complementarity, which leaves a relative gap of 2e-6.
  EXPECT_GE(strengthened_certified, 19);
}

TEST(Cli, EvalRejectsBadOptionsWithExitCode2) {
  for (const std::string arguments :
       {"eval synthetic --mhat 6", "eval synthetic --mhat 7:x", "eval synthetic --sigma -1",
        "eval synthetic --methods strengthened,bnb", "eval subsets /nonexistent/file.txt",
        "eval synthetic --trials 0", "eval"}) {
    const CliRun run = runCli(arguments);
    EXPECT_EQ(run.exit_code, 2) << arguments;
    EXPECT_FALSE(run.err.empty()) << arguments;
  }
  const CliRun run = runCli("eval subsets /nonexistent/file.txt");
  EXPECT_NE(run.err.find("/nonexistent/file.txt: cannot open file: No such file or directory"),
            std::string::npos);
}

#ifdef CERTREG_CLI_HAS_ICP
std::string lastLine(const std::string& text) {
  std::istringstream lines(text);
  std::string line, last;
  while (std::getline(lines, line)) {
    if (!line.empty()) last = line;
  }
  return last;
}

// certreg lists the PCL commands and hands them, with their arguments, to certreg-pcl.
TEST(CliIcp, PclCommandsAreListedAndHandedOver) {
  const CliRun help = runCli("--help");
  ASSERT_EQ(help.exit_code, 0) << help.err;
  EXPECT_NE(help.out.find("icp "), std::string::npos) << help.out;
  EXPECT_NE(help.out.find("scene "), std::string::npos) << help.out;
  const CliRun icp_help = runCli("icp --help");
  ASSERT_EQ(icp_help.exit_code, 0) << icp_help.err;
  EXPECT_NE(icp_help.out.find("Usage: certreg icp"), std::string::npos) << icp_help.out;
  EXPECT_NE(icp_help.out.find("--max-distance"), std::string::npos) << icp_help.out;
  const CliRun missing = runCli("icp");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("source is required"), std::string::npos) << missing.err;
}

// align with default settings on two scans of the blocks scene 120 degrees apart (no initial
// guess): the known pose within 2 degrees and 2% of the size, a rigid 4x4, each stage timed.
TEST(CliAlign, ScansFarApartRegisterToTheKnownPoseWithoutAGuess) {
  const std::string prefix = testing::TempDir() + "align_scene";
  ASSERT_EQ(runCli("scene --rotation 120 --seed 4 -o " + prefix).exit_code, 0);
  const CliRun run = runCli("align " + prefix + "_source.pcd " + prefix + "_target.pcd --truth " +
                            prefix + "_pose.txt --json");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  for (const char* stage :
       {"load", "downsample", "normals", "features", "matching", "robust", "icp"}) {
    EXPECT_NE(("\n" + run.out).find(std::string("\n") + stage + " "), std::string::npos) << stage;
  }
  const nlohmann::json result = nlohmann::json::parse(lastLine(run.out));
  EXPECT_TRUE(result["converged"].get<bool>());
  EXPECT_LE(result["rotation_error_deg"].get<double>(), 2.0);
  EXPECT_LE(result["translation_error"].get<double>(), 0.02 * 31.0);  // the scene's diagonal
  Eigen::Matrix4d T;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) T(i, j) = result["transformation"][i][j].get<double>();
  }
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  EXPECT_LE((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT(R.determinant(), 0.0);
  EXPECT_EQ(T.row(3), Eigen::RowVector4d(0.0, 0.0, 0.0, 1.0));
  EXPECT_GE(result["inliers"].get<int>(), 3);
  EXPECT_GE(result["correspondences"].get<int>(), result["inliers"].get<int>());
  EXPECT_EQ(result["robust_certificate"]["status"], "certified");
  EXPECT_EQ(result["final_certificate"]["status"], "certified");
  EXPECT_EQ(result["stage_times_ms"].size(), 7u);
}

// multiview on three scans of the blocks scene (target, source at 20 and at 40 degrees, one
// seed: the same target): each aligned onto the one before with no guess, then the certified
// joint solve; both poses within 0.5 degrees and 1% of the scene's size of the known ones.
TEST(CliMultiView, ThreeScansRegisterToTheKnownPosesCertified) {
  const std::string a = testing::TempDir() + "multiview_a", b = testing::TempDir() + "multiview_b";
  ASSERT_EQ(runCli("scene --rotation 20 --seed 4 -o " + a).exit_code, 0);
  ASSERT_EQ(runCli("scene --rotation 40 --seed 4 -o " + b).exit_code, 0);
  const CliRun run =
      runCli("multiview " + a + "_target.pcd " + a + "_source.pcd " + b + "_source.pcd --json");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json result = nlohmann::json::parse(lastLine(run.out));
  EXPECT_EQ(result["status"], "converged");
  EXPECT_TRUE(result["certified"].get<bool>());
  EXPECT_LE(result["relative_gap"].get<double>(), 1e-6);
  EXPECT_EQ(result["links"].size(), 3u);
  ASSERT_EQ(result["poses"].size(), 3u);
  for (const auto& [index, prefix] : {std::pair<int, std::string>{1, a}, {2, b}}) {
    std::ifstream pose_file(prefix + "_pose.txt");
    std::string line;
    Eigen::Matrix4d truth;
    int row = 0;
    while (row < 4 && std::getline(pose_file, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream numbers(line);
      for (int col = 0; col < 4; ++col) numbers >> truth(row, col);
      ++row;
    }
    ASSERT_EQ(row, 4);
    Eigen::Matrix4d T;
    for (int i = 0; i < 4; ++i) {
      for (int j = 0; j < 4; ++j) {
        T(i, j) = result["poses"][index]["transformation"][i][j].get<double>();
      }
    }
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>(), R_truth = truth.topLeftCorner<3, 3>();
    EXPECT_LE(Eigen::AngleAxisd(R.transpose() * R_truth).angle() * 180.0 / M_PI, 0.5) << index;
    EXPECT_LE((T.topRightCorner<3, 1>() - truth.topRightCorner<3, 1>()).norm(), 0.01 * 31.0)
        << index;
  }
  EXPECT_EQ(result["alignments"].size(), 2u);
  CliRun bad = runCli("multiview " + a + "_target.pcd");
  EXPECT_EQ(bad.exit_code, 2);
  bad = runCli("multiview " + a + "_target.pcd " + a + "_source.pcd --no-align");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--distance is required with --no-align"), std::string::npos) << bad.err;
  bad = runCli("multiview " + a + "_target.pcd /nonexistent.pcd");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("/nonexistent.pcd: "), std::string::npos) << bad.err;
}

TEST(CliAlign, MissingCloudsAndBadOptionsAreErrors) {
  const std::string data = CERTREG_PROJECT_DATA_DIR;
  CliRun run = runCli("align " + data + "/scene_source.pcd /nonexistent/target.pcd");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("/nonexistent/target.pcd: "), std::string::npos) << run.err;
  const std::string clouds = "align " + data + "/scene_source.pcd " + data + "/scene_target.pcd ";
  for (const char* options : {"--voxel 0", "--voxel nan", "--noise-bound -1", "--matching best",
                              "--k 0", "--icp-iterations -1"}) {
    run = runCli(clouds + options);
    EXPECT_EQ(run.exit_code, 2) << options << ": " << run.err;
  }
}

TEST(CliIcp, DemoScansRegisterToTheKnownPoseWithCertifiedSteps) {
  const std::string data = CERTREG_PROJECT_DATA_DIR;
  const std::string output = testing::TempDir() + "moved.pcd";
  const CliRun run = runCli("icp " + data + "/scene_source.pcd " + data +
                            "/scene_target.pcd --metric plane --max-distance 0.5 --truth " + data +
                            "/scene_pose.txt --json --output " + output);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("iteration   1:"), std::string::npos) << run.out;
  // Every step's line names the test that certified it, with the gap that test compared.
  std::istringstream lines(run.out);
  int certified_lines = 0;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("iteration", 0) != 0 || line.find(", certified, ") == std::string::npos)
      continue;
    ++certified_lines;
    const std::size_t relative = line.find("certified, relative gap ");
    if (relative != std::string::npos) {
      EXPECT_LE(std::stod(line.substr(relative + 24)), 1e-9) << line;
    } else {
      EXPECT_NE(line.find("certified, absolute gap "), std::string::npos) << line;
      EXPECT_NE(line.find(" (floor)"), std::string::npos) << line;
    }
  }
  EXPECT_GT(certified_lines, 1) << run.out;
  const nlohmann::json result = nlohmann::json::parse(lastLine(run.out));
  EXPECT_TRUE(result["converged"].get<bool>());
  EXPECT_GT(result["iterations"].get<int>(), 1);
  EXPECT_EQ(result["certified_steps"], result["iterations"]);
  EXPECT_LT(result["rotation_error_deg"].get<double>(), 0.05);
  EXPECT_LT(result["translation_error"].get<double>(), 0.01);
  EXPECT_LT(result["fitness"].get<double>(), 0.01);
  ASSERT_EQ(result["transformation"].size(), 4u);
  EXPECT_EQ(result["transformation"][3], nlohmann::json({0.0, 0.0, 0.0, 1.0}));
  const nlohmann::json& certificate = result["final_certificate"];
  EXPECT_EQ(certificate["status"], "certified");
  for (const char* key : {"rotation", "translation", "cost", "lower_bound", "absolute_gap",
                          "relative_gap", "certified_by", "min_eigenvalue", "second_eigenvalue",
                          "m_hat", "iterations", "solve_time_us", "relaxation"}) {
    EXPECT_TRUE(certificate.contains(key)) << key;
  }
  std::ifstream moved(output);
  EXPECT_TRUE(moved.good()) << output;
}

TEST(CliIcp, MixedMetricMatchesLikeToLikeByDefaultAndNearestOnRequest) {
  const std::string data = CERTREG_PROJECT_DATA_DIR;
  const std::string scans = "icp " + data + "/scene_source.pcd " + data +
                            "/scene_target.pcd --metric mixed --max-distance 0.5 --truth " + data +
                            "/scene_pose.txt --json";
  for (const std::string matching : {"", " --matching like", " --matching nearest"}) {
    const CliRun run = runCli(scans + matching);
    ASSERT_EQ(run.exit_code, 0) << run.err;
    const bool like = matching.find("nearest") == std::string::npos;
    EXPECT_NE(run.out.find(like ? "like-to-like correspondences" : "nearest correspondences"),
              std::string::npos)
        << run.out;
    EXPECT_EQ(run.out.find("source primitives:") != std::string::npos, like) << run.out;
    EXPECT_NE(run.out.find("target primitives:"), std::string::npos) << run.out;
    const nlohmann::json result = nlohmann::json::parse(lastLine(run.out));
    EXPECT_EQ(result["matching"], like ? "like" : "nearest");
    EXPECT_EQ(result["certified_steps"], result["iterations"]) << matching;
    EXPECT_LT(result["rotation_error_deg"].get<double>(), 0.05) << matching;
    EXPECT_LT(result["translation_error"].get<double>(), 0.01) << matching;
  }
  const CliRun wrong = runCli(scans + " --matching any");
  EXPECT_EQ(wrong.exit_code, 2) << wrong.err;
  EXPECT_NE(wrong.err.find("--matching"), std::string::npos) << wrong.err;
}

TEST(CliIcp, UnreadableEmptyAndNonFiniteCloudsExitWith2) {
  const std::string data = CERTREG_PROJECT_DATA_DIR;
  const std::string target = data + "/scene_target.pcd";
  const std::string header =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nVIEWPOINT 0 0 0 1 0 0 0\n";
  const std::string empty =
      writeTemp("empty.pcd", header + "WIDTH 0\nHEIGHT 1\nPOINTS 0\nDATA ascii\n");
  const std::string nan =
      writeTemp("nan.pcd", header +
                               "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\nnan nan nan\n"
                               "nan 1 2\n");
  const std::string garbage = writeTemp("garbage.pcd", "this is not a point cloud\n");
  const std::string garbage_ply = writeTemp("garbage.ply", "this is not a point cloud\n");
  const std::pair<std::string, std::string> cases[] = {
      {"icp /nonexistent/a.pcd " + target, "/nonexistent/a.pcd: cannot open file"},
      {"icp " + target + " /nonexistent/b.ply", "/nonexistent/b.ply: cannot open file"},
      {"icp " + empty + " " + target, empty + ": empty cloud"},
      {"icp " + nan + " " + target, nan + ": no finite point"},
      {"icp " + garbage + " " + target, garbage + ": cannot read file"},
      {"icp " + target + " " + garbage_ply, garbage_ply + ": cannot read file"},
      {"icp " + target + " " + target + " --init /nonexistent/init.txt",
       "/nonexistent/init.txt: cannot open file"},
  };
  for (const auto& [arguments, message] : cases) {
    const CliRun run = runCli(arguments);
    EXPECT_EQ(run.exit_code, 2) << arguments;
    EXPECT_NE(run.err.find(message), std::string::npos) << arguments << "\n" << run.err;
  }
}

TEST(CliIcp, BadArgumentsAreRejectedBeforeRegistering) {
  const std::string data = CERTREG_PROJECT_DATA_DIR;
  const std::string target = data + "/scene_target.pcd";
  const std::string folder = testing::TempDir();
  const auto matrix = [](const std::string& name, const std::string& rows) {
    return writeTemp(name, rows);
  };
  const std::string scaled = matrix("scaled.txt", "2 0 0 0\n0 2 0 0\n0 0 2 0\n0 0 0 1\n");
  const std::string reflection = matrix("reflection.txt", "1 0 0 0\n0 1 0 0\n0 0 -1 0\n0 0 0 1\n");
  const std::string zeros = matrix("zeros.txt", "0 0 0 0\n0 0 0 0\n0 0 0 0\n0 0 0 0\n");
  const std::string shear = matrix("shear.txt", "1 0.5 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  const std::string last_row = matrix("last_row.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 1 1\n");
  const std::string no_y = writeTemp("no_y.pcd",
                                     "VERSION 0.7\nFIELDS x z\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\n"
                                     "WIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\n"
                                     "DATA ascii\n1 2\n3 4\n");
  const std::string icp = "icp " + target + " " + target;
  const std::pair<std::string, std::string> cases[] = {
      {"icp " + folder + " " + target, folder + ": is a directory"},
      {"icp " + target + " " + folder, folder + ": is a directory"},
      {icp + " --init " + folder, folder + ": is a directory"},
      {icp + " --init " + scaled, scaled + ": not a rigid transform: R^T R differs"},
      {icp + " --init " + reflection, reflection + ": not a rigid transform: det R = -1"},
      {icp + " --init " + zeros, zeros + ": not a rigid transform: R^T R differs"},
      {icp + " --init " + shear, shear + ": not a rigid transform: R^T R differs"},
      {icp + " --init " + last_row, last_row + ": not a rigid transform: the last row"},
      {icp + " --max-distance nan", "--max-distance: Value nan is not a positive finite number"},
      {icp + " --max-distance inf", "--max-distance: Value inf is not a positive finite number"},
      {icp + " --max-distance -1", "--max-distance: Value -1 is not a positive finite number"},
      {icp + " --epsilon nan", "--epsilon: Value nan is not a finite number >= 0"},
      {icp + " --plane-ratio nan", "--plane-ratio: Value nan is not a number in [0, 1]"},
      {"icp " + target + " " + no_y, no_y + ": the file has no y field"},
      {icp + " --output /nonexistent/folder/out.pcd",
       "/nonexistent/folder/out.pcd: cannot write file"},
      {icp + " --output " + folder, folder + ": is a directory"},
  };
  for (const auto& [arguments, message] : cases) {
    const CliRun run = runCli(arguments);
    EXPECT_EQ(run.exit_code, 2) << arguments;
    EXPECT_NE(run.err.find(message), std::string::npos) << arguments << "\n" << run.err;
    EXPECT_EQ(run.out.find("iteration"), std::string::npos) << arguments << ": registered first";
    EXPECT_EQ(run.err.find("17976931348623157"), std::string::npos) << "DBL_MAX in full";
  }
}

TEST(CliIcp, ReportsWhyItStoppedAndTheFinalPoseInDoubleExactlyRigid) {
  const std::string data = CERTREG_PROJECT_DATA_DIR;
  const std::string scans =
      "icp " + data + "/scene_source.pcd " + data + "/scene_target.pcd --max-distance 0.5 --json";
  const CliRun capped = runCli(scans + " --max-iterations 2");
  ASSERT_EQ(capped.exit_code, 0) << capped.err;
  EXPECT_EQ(nlohmann::json::parse(lastLine(capped.out))["converged_reason"], "iteration_cap");
  EXPECT_NE(capped.out.find("(iteration_cap)"), std::string::npos) << capped.out;
  const CliRun run = runCli(scans + " --truth " + data + "/scene_pose.txt");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json result = nlohmann::json::parse(lastLine(run.out));
  EXPECT_EQ(result["converged_reason"], "transformation_epsilon");
  Eigen::Matrix4d T;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) T(i, j) = result["transformation"][i][j].get<double>();
  }
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  // A float Matrix4f is orthonormal to about 1e-7 only.
  EXPECT_LE((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-13);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-13);
  // Every step's line gives its whole estimate time, the solve's part of it beside.
  std::istringstream lines(run.out);
  int steps = 0;
  for (std::string line; std::getline(lines, line);) {
    const std::size_t at = line.find("(estimate ");
    if (line.rfind("iteration", 0) != 0 || at == std::string::npos) continue;
    ++steps;
    double estimate_us = 0.0, solve_us = 0.0;
    ASSERT_EQ(std::sscanf(line.c_str() + at, "(estimate %lf us, of which solve %lf us)",
                          &estimate_us, &solve_us),
              2)
        << line;
    EXPECT_GE(estimate_us, solve_us) << line;
  }
  EXPECT_EQ(steps, result["iterations"].get<int>());
}

TEST(Cli, VersionIsPrinted) {
  const CliRun run = runCli("--version");
  EXPECT_EQ(run.exit_code, 0);
  EXPECT_EQ(run.out, std::string("certreg ") + CERTREG_VERSION + "\n");
}

TEST(CliIcp, ASinglePointAndAnOrganisedCloudWithHolesGetSensibleAnswers) {
  const std::string header =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nVIEWPOINT 0 0 0 1 0 0 0\n";
  const std::string one =
      writeTemp("one.pcd", header + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  CliRun run = runCli("icp " + one + " " + one + " --metric point --json");
  EXPECT_EQ(run.exit_code, 0) << run.err;
  nlohmann::json result = nlohmann::json::parse(lastLine(run.out));
  EXPECT_FALSE(result["converged"].get<bool>());  // PCL's ICP needs 3 correspondences
  EXPECT_EQ(result["transformation"],
            nlohmann::json::parse("[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]"));
  // An organised 20 x 10 grid on a curved surface with a row of holes, registered onto itself.
  std::string organised = header + "WIDTH 20\nHEIGHT 10\nPOINTS 200\nDATA ascii\n";
  for (int v = 0; v < 10; ++v) {
    for (int u = 0; u < 20; ++u) {
      if (v == 4) {
        organised += "nan nan nan\n";
        continue;
      }
      const double x = 0.1 * u;
      const double y = 0.1 * v;
      organised += std::to_string(x) + " " + std::to_string(y) + " " +
                   std::to_string(0.2 * std::sin(3 * x) * std::cos(2 * y) + 0.1 * x * x) + "\n";
    }
  }
  const std::string path = writeTemp("organised.pcd", organised);
  run = runCli("icp " + path + " " + path + " --metric point --json");
  EXPECT_EQ(run.exit_code, 0) << run.err;
  result = nlohmann::json::parse(lastLine(run.out));
  EXPECT_TRUE(result["converged"].get<bool>());
  EXPECT_EQ(result["final_certificate"]["status"], "certified");
  EXPECT_NE(run.out.find("180 points"), std::string::npos) << run.out;
}

TEST(CliIcp, SceneWritesTwoScansAndTheirPose) {
  const std::string prefix = testing::TempDir() + "scene_test";
  const CliRun run = runCli("scene -o " + prefix + " --seed 4 --rotation 30");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::ifstream pose(prefix + "_pose.txt");
  std::string comment;
  std::getline(pose, comment);
  Eigen::Matrix4d T;
  for (int i = 0; i < 16; ++i) pose >> T(i / 4, i % 4);
  ASSERT_TRUE(pose) << "16 numbers expected";
  EXPECT_NEAR(Eigen::AngleAxisd(Eigen::Matrix3d(T.topLeftCorner<3, 3>())).angle(), M_PI / 6.0,
              1e-12);
  EXPECT_TRUE(std::ifstream(prefix + "_source.pcd").good());
  EXPECT_TRUE(std::ifstream(prefix + "_target.pcd").good());
  EXPECT_NE(comment.find("certreg scene, blocks, seed 4"), std::string::npos) << comment;
}

TEST(CliIcp, SceneLayoutIsChosenAndValidated) {
  const std::string prefix = testing::TempDir() + "street_test";
  CliRun run = runCli("scene -o " + prefix + " --layout street --spacing 1");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::ifstream pose(prefix + "_pose.txt");
  std::string comment;
  std::getline(pose, comment);
  EXPECT_NE(comment.find("certreg scene, street, seed 1"), std::string::npos) << comment;
  run = runCli("scene -o " + prefix + " --layout park");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--layout"), std::string::npos) << run.err;
}
#endif

}  // namespace

namespace {

// A square loop of four poses with a chord, measured without noise, in g2o's format.
constexpr const char* kSquareGraph =
    "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n"
    "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0.7071067811865476 0.7071067811865476 "
    "4 0 0 0 0 0 4 0 0 0 0 4 0 0 0 9 0 0 9 0 9\n"
    "EDGE_SE3:QUAT 1 2 1 0 0 0 0 0.7071067811865476 0.7071067811865476 "
    "4 0 0 0 0 0 4 0 0 0 0 4 0 0 0 9 0 0 9 0 9\n"
    "EDGE_SE3:QUAT 2 3 1 0 0 0 0 0.7071067811865476 0.7071067811865476 "
    "4 0 0 0 0 0 4 0 0 0 0 4 0 0 0 9 0 0 9 0 9\n"
    "EDGE_SE3:QUAT 3 0 1 0 0 0 0 0.7071067811865476 0.7071067811865476 "
    "4 0 0 0 0 0 4 0 0 0 0 4 0 0 0 9 0 0 9 0 9\n"
    "EDGE_SE3:QUAT 0 2 1 1 0 0 0 1 0 "
    "4 0 0 0 0 0 4 0 0 0 0 4 0 0 0 9 0 0 9 0 9\n";

}  // namespace

TEST(Cli, PoseGraphCertifiesAndWritesTheOptimalPoses) {
  const std::string input = writeTemp("square.g2o", kSquareGraph);
  const std::string output = testing::TempDir() + "square_solved.g2o";
  const CliRun run = runCli("posegraph --json " + input + " -o " + output);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json result = nlohmann::json::parse(run.out);
  EXPECT_EQ(result["status"], "certified");
  EXPECT_EQ(result["pose_count"], 4);
  EXPECT_EQ(result["edge_count"], 5);
  EXPECT_LT(result["cost"].get<double>(), 1e-18);  // noise-free
  EXPECT_LE(result["lower_bound"].get<double>(), result["cost"].get<double>());
  ASSERT_EQ(result["poses"].size(), 4u);
  ASSERT_EQ(result["edges"].size(), 5u);
  // Pose 2: two quarter turns about z from the origin and along the square, (1, 1, 0) and
  // a half turn, q = (0, 0, 1, 0) up to sign.
  const nlohmann::json& pose = result["poses"][2];
  EXPECT_NEAR(pose["t"][0].get<double>(), 1.0, 1e-9);
  EXPECT_NEAR(pose["t"][1].get<double>(), 1.0, 1e-9);
  EXPECT_NEAR(std::abs(pose["q"][2].get<double>()), 1.0, 1e-9);
  EXPECT_GE(result["time_ms"].get<double>(), 0.0);
  // The written file has the solved poses and the edges as read.
  std::ifstream written(output);
  std::string line;
  int vertices = 0, edges = 0;
  while (std::getline(written, line)) {
    vertices += line.rfind("VERTEX_SE3:QUAT", 0) == 0;
    edges += line.rfind("EDGE_SE3:QUAT", 0) == 0;
  }
  EXPECT_EQ(vertices, 4);
  EXPECT_EQ(edges, 5);
  std::remove(output.c_str());
}

TEST(Cli, PoseGraphReportsAMalformedFileWithItsLine) {
  const std::string input =
      writeTemp("bad.g2o", "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nEDGE_SE3:QUAT 0 1 1 0 0\n");
  const CliRun run = runCli("posegraph " + input);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_EQ(run.err, input + ":2: EDGE_SE3:QUAT needs 30 numbers, got 5\n");
}
