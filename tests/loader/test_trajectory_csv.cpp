// Waypoint CSV loading: every malformed file is rejected with a message that
// names the file, the line (where one applies) and what is wrong; valid files
// (header, comments, blank lines, CRLF) load into the expected spline.
#include "loader/trajectory_csv.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "control/rig_model.hpp"
#include "loader/config.hpp"
#include "tests/eigen_testing.hpp"

namespace cdpr {
namespace {

using cdpr::testing::CompareMatrices;

TrajectoryLimits paper_limits() {
  const RigModel m = paper_rig();
  return {m.workspace_min_m, m.workspace_max_m, m.max_speed_mps, m.max_accel_mps2};
}

// Message of the ConfigError thrown by parsing `text` as "traj.csv" (empty if none).
std::string error_of(const std::string& text) {
  try {
    (void)parse_waypoints_csv(text, "traj.csv", paper_limits());
  } catch (const ConfigError& e) {
    return e.what();
  }
  return {};
}

struct BadCsv {
  const char* label;
  const char* text;
  int line;            // 0: the error is about the whole file
  const char* phrase;  // must appear in the message
};

const BadCsv kBadFiles[] = {
    // Fields: count, separators, numbers.
    {"missing field", "0,0,0,1\n1,0,0\n", 2, "expected 4 fields, got 3"},
    {"row with one field", "0,0,0,1\n1\n", 2, "expected 4 fields, got 1"},
    {"extra field", "0,0,0,1\n1,0,0,1,7\n", 2, "expected 4 fields, got 5"},
    {"trailing comma", "t_s,x_m,y_m,z_m\n0,0,0,1,\n1,0,0,1\n", 2, "expected 4 fields, got 5"},
    {"semicolon separated", "0;0;0;1\n1;0;0;1\n", 1,
     "expected 4 comma-separated fields, got 1 ('0;0;0;1'); separate the fields with commas"},
    {"tab separated row", "0,0,0,1\n1\t0\t0\t1\n", 2, "expected 4 comma-separated fields, got 1"},
    {"space separated header", "t_s x_m y_m z_m\n0,0,0,1\n1,0,0,1\n", 1, "expected 4 comma-separated fields"},
    {"non-number", "t_s,x_m,y_m,z_m\n0,0,0,1\n1,0,abc,1\n", 3, "field 3 (y_m): 'abc' is not a number"},
    {"text in the time field", "0,0,0,1\nlater,0,0,1\n", 2, "field 1 (t_s): 'later' is not a number"},
    {"unit suffix", "0,0,0,1\n1 s,0,0,1\n", 2, "field 1 (t_s): '1 s' is not a number"},
    {"trailing garbage", "0,0,0,1\n1.0abc,0,0,1\n", 2, "field 1 (t_s): '1.0abc' is not a number"},
    {"empty field", "0,0,0,1\n1, ,0,1\n", 2, "field 2 (x_m): '' is not a number"},
    {"row of empty fields", "0,0,0,1\n,,,\n", 2, "field 1 (t_s): '' is not a number"},
    {"two numbers in a field", "0,0,0,1\n1,0,0,1 2\n", 2, "field 4 (z_m): '1 2' is not a number"},
    {"hex number", "0,0,0,1\n1,0x1,0,1\n", 2, "field 2 (x_m): '0x1' is not a number"},
    {"overflowing number", "0,0,0,1\n1e999,0,0,1\n", 2, "field 1 (t_s): '1e999' is out of range"},
    // NaN and infinity, however spelled.
    {"nan", "0,0,0,1\n1,nan,0,1\n", 2, "field 2 (x_m): nan is not finite"},
    {"NaN capitalised", "0,0,0,1\n1,0,NaN,1\n", 2, "field 3 (y_m): NaN is not finite"},
    {"negative nan", "0,0,0,1\n1,-nan,0,1\n", 2, "field 2 (x_m): -nan is not finite"},
    {"nan time", "0,0,0,1\nnan,0,0,1\n", 2, "field 1 (t_s): nan is not finite"},
    {"inf", "0,0,0,1\n1,0,0,inf\n", 2, "field 4 (z_m): inf is not finite"},
    {"infinity spelled out", "0,0,0,1\n1,0,0,infinity\n", 2, "field 4 (z_m): infinity is not finite"},
    {"plus inf time", "0,0,0,1\n+inf,0,0,1\n", 2, "field 1 (t_s): +inf is not finite"},
    {"negative inf time", "-inf,0,0,1\n1,0,0,1\n", 1, "field 1 (t_s): -inf is not finite"},
    // Time.
    {"non-monotonic time", "0,0,0,1\n2,0,0,1\n1.5,0,0,1\n", 3, "time 1.5 s is not after the previous row's 2 s"},
    {"equal time", "0,0,0,1\n1.5,0,0,1\n1.5,0,0,1\n", 3, "time 1.5 s is not after the previous row's 1.5 s"},
    {"repeated first time", "0,0,0,1\n0,0,0,1.5\n", 2, "time 0 s is not after the previous row's 0 s (line 1)"},
    {"time slightly backwards after comments", "0,0,0,1\n2,0,0,1\n# back\n1.9999,0,0,1\n", 4,
     "time 1.9999 s is not after the previous row's 2 s (line 2)"},
    {"negative first time", "-0.5,0,0,1\n1,0,0,1\n", 1,
     "the first row's time -0.5 s is negative; times start at 0 s or later"},
    {"negative first time after the header", "t_s,x_m,y_m,z_m\n-1,0,0,1\n1,0,0,1\n", 2,
     "the first row's time -1 s is negative"},
    // Workspace, at the rows.
    {"outside workspace x", "0,0,0,1\n2,5.2,0,1\n", 2,
     "position (5.2, 0, 1) m is outside the workspace (x in [-4, 4])"},
    {"outside workspace y", "0,0,0,1\n2,0,-2.5,1\n", 2,
     "position (0, -2.5, 1) m is outside the workspace (y in [-2, 2])"},
    {"outside workspace z low", "0,0,0,-0.1\n2,0,0,1\n", 1,
     "position (0, 0, -0.1) m is outside the workspace (z in [0, 4])"},
    {"outside workspace z high", "0,0,0,1\n2,0,0,4.5\n", 2, "outside the workspace (z in [0, 4])"},
    // The spline through the rows: the two rows around the first offending
    // time are named, the line is the later one's.
    // Diagonal of the box in 1.2 s: smoothstep peak 1.5 D / T = 11.8 m/s, accel 6 D / T^2 = 39.5 m/s^2.
    {"too fast", "0,-3.9,-1.9,0.1\n1.2,3.9,1.9,3.9\n", 2,
     "(between the rows at lines 1 and 2) exceeds max_speed_mps 10 (peak 11.84 m/s"},
    // 7 m in 0.8 s between two holds.
    {"too fast between interior rows",
     "0,-3,-1.5,1\n0.5,-3,-1.5,1\n1,-3,-1.5,1\n1.8,3,1.5,3\n2.3,3,1.5,3\n2.8,3,1.5,3\n", 4,
     "(between the rows at lines 3 and 4) exceeds max_speed_mps 10"},
    // 1 m in 0.3 s: speed 5 m/s, but a(0) = 6 D / T^2 = 66.7 m/s^2.
    {"too much acceleration", "0,0,0,1\n0.3,1,0,1\n", 2,
     "acceleration 66.67 m/s^2 at t = 0.000 s (between the rows at lines 1 and 2) exceeds max_accel_mps2 50"},
    // A 0.8 m spike and back in 0.4 s: the spline's acceleration peaks (70 m/s^2) at the spike's row.
    {"too much acceleration at an interior row", "0,0,0,1\n1,0,0,1\n1.2,0.8,0,1\n1.4,0,0,1\n2.4,0,0,1\n", 3,
     "(between the rows at lines 2 and 3) exceeds max_accel_mps2 50 (peak 70 m/s^2 at t = 1.200 s)"},
    // Waypoints on the boundary, the spline overshoots the corner.
    {"spline overshoots workspace", "0,0,0,1\n2,3.9,0,1\n4,3.9,1.5,1\n", 3,
     "the spline between the waypoints leaves the workspace (x in [-4, 4]) at t = 2.074 s (between the rows at lines 2 "
     "and 3)"},
    // Rows and header.
    {"only one row", "t_s,x_m,y_m,z_m\n0,0,0,1\n", 0, "needs at least 2 waypoints (got 1)"},
    {"empty file", "", 0, "needs at least 2 waypoints (got 0)"},
    {"header only", "t_s,x_m,y_m,z_m\n", 0, "needs at least 2 waypoints (got 0)"},
    {"only comments and blanks", "# nothing here\n\n   \n", 0, "needs at least 2 waypoints (got 0)"},
    {"wrong header names", "time,x,y,z\n0,0,0,1\n1,0,0,1\n", 1, "header must be exactly 't_s,x_m,y_m,z_m'"},
    {"header in other units", "t_ms,x_mm,y_mm,z_mm\n0,0,0,1\n1,0,0,1\n", 1,
     "header must be exactly 't_s,x_m,y_m,z_m' (got 't_ms,x_mm,y_mm,z_mm')"},
    {"header missing a column", "t_s,x_m,y_m\n0,0,0\n1,0,0\n", 1,
     "header must be exactly 't_s,x_m,y_m,z_m' (got 't_s,x_m,y_m')"},
    {"header with an extra column", "t_s,x_m,y_m,z_m,yaw_rad\n0,0,0,1,0\n1,0,0,1,0\n", 1,
     "header must be exactly 't_s,x_m,y_m,z_m' (got 't_s,x_m,y_m,z_m,yaw_rad')"},
    {"header columns in the wrong order", "t_s,y_m,x_m,z_m\n0,0,0,1\n1,0,0,1\n", 1, "header must be exactly"},
    {"header after data", "0,0,0,1\nt_s,x_m,y_m,z_m\n1,0,0,1\n", 2, "field 1 (t_s): 't_s' is not a number"},
    // Line numbers count comments and blank lines.
    {"line numbers count skipped lines", "# a comment\n\nt_s,x_m,y_m,z_m\n0,0,0,1\n\n# more\n1,0,0\n", 7,
     "expected 4 fields, got 3"},
};

TEST(WaypointCsv, RejectsEachMalformedFileNamingFileLineAndProblem) {
  for (const BadCsv& c : kBadFiles) {
    SCOPED_TRACE(c.label);
    const std::string msg = error_of(c.text);
    ASSERT_FALSE(msg.empty()) << "accepted";
    const std::string where = c.line > 0 ? "traj.csv:" + std::to_string(c.line) + ": " : std::string("traj.csv: ");
    EXPECT_EQ(msg.rfind(where, 0), 0u) << msg;
    EXPECT_NE(msg.find(c.phrase), std::string::npos) << msg;
  }
}

TEST(WaypointCsv, AcceptsAFirstTimeAfterZeroAndHoldsTheFirstRowUntilThen) {
  const WaypointTrajectory tr = parse_waypoints_csv("2,0,0,1\n5,1,0,1\n", "late.csv", paper_limits());
  EXPECT_EQ(tr.waypoints().front().t_s, 2.0);
  const TrajectorySample s = tr.sample(1.0);  // before the first row: held, at rest
  EXPECT_TRUE(CompareMatrices(s.p_WD_m, Vec3(0, 0, 1), 0.0));
  EXPECT_TRUE(CompareMatrices(s.v_WD_mps, Vec3::Zero(), 0.0));
}

TEST(WaypointCsv, MissingFileIsReportedAsCannotOpen) {
  const std::filesystem::path path = std::filesystem::path(::testing::TempDir()) / "cdpr_no_such_dir" / "traj.csv";
  try {
    (void)load_waypoints_csv(path, paper_limits());
    FAIL() << "no error for a missing file";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), path.string() + ": cannot open file");
  }
}

TEST(WaypointCsv, EmptyFileOnDiskNeedsTwoWaypoints) {
  const std::filesystem::path path = std::filesystem::path(::testing::TempDir()) / "cdpr_empty_traj.csv";
  { std::ofstream(path).flush(); }
  try {
    (void)load_waypoints_csv(path, paper_limits());
    FAIL() << "no error for an empty file";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), path.string() + ": needs at least 2 waypoints (got 0)");
  }
  std::filesystem::remove(path);
}

TEST(WaypointCsv, AcceptsHeaderCommentsBlankLinesWhitespaceAndCrlf) {
  const std::string text =
      "\xEF\xBB\xBF# a waypoint file\r\n"
      "\r\n"
      "  t_s , x_m , y_m , z_m  \r\n"
      "# start at home\r\n"
      "0.0, 0.0, 0.0, 1.0\r\n"
      "\t2.5 ,\t+1.0 , -0.5 , 1.5e0\r\n"
      "\r\n"
      "   # indented comment\r\n"
      "5, -1e-1, 0.25, 2\r\n";
  const WaypointTrajectory tr = parse_waypoints_csv(text, "ok.csv", paper_limits());
  const auto w = tr.waypoints();
  ASSERT_EQ(w.size(), 3u);
  EXPECT_EQ(w[0].t_s, 0.0);
  EXPECT_EQ(w[1].t_s, 2.5);
  EXPECT_EQ(w[2].t_s, 5.0);
  EXPECT_TRUE(CompareMatrices(w[0].p_WD_m, Vec3(0, 0, 1), 0.0));
  EXPECT_TRUE(CompareMatrices(w[1].p_WD_m, Vec3(1, -0.5, 1.5), 0.0));
  EXPECT_TRUE(CompareMatrices(w[2].p_WD_m, Vec3(-0.1, 0.25, 2), 0.0));
  EXPECT_TRUE(CompareMatrices(tr.sample(2.5).p_WD_m, Vec3(1, -0.5, 1.5), 1e-12));
}

TEST(WaypointCsv, AcceptsAFileWithoutHeaderOrTrailingNewline) {
  const WaypointTrajectory tr = parse_waypoints_csv("0,0,0,1\n3,1,1,2", "ok.csv", paper_limits());
  ASSERT_EQ(tr.waypoints().size(), 2u);
  EXPECT_DOUBLE_EQ(tr.end_time_s(), 3.0);
}

TEST(WaypointCsv, LoadsTheExampleSquareLoopWithinTheRigLimits) {
  const std::filesystem::path path = std::filesystem::path(CDPR_SOURCE_DIR) / "config/trajectories/square.csv";
  const WaypointTrajectory tr = load_waypoints_csv(path, paper_limits());
  ASSERT_GE(tr.waypoints().size(), 5u);
  const RigModel rig = paper_rig();
  EXPECT_TRUE(CompareMatrices(tr.waypoints().front().p_WD_m, rig.p_WHome, 1e-12));  // starts and ends at home
  EXPECT_TRUE(CompareMatrices(tr.waypoints().back().p_WD_m, rig.p_WHome, 1e-12));
  EXPECT_GE(tr.end_time_s() - tr.waypoints().front().t_s, 15.0);
  EXPECT_LE(tr.end_time_s() - tr.waypoints().front().t_s, 30.0);
  // Gentle: below 1 m/s everywhere.
  TrajectoryLimits gentle = paper_limits();
  gentle.max_speed_mps = 1.0;
  const TrajectoryCheck c = check_trajectory(tr, gentle, 0.0, tr.end_time_s(), 1e-3);
  EXPECT_TRUE(c.ok) << c.reason << " at t = " << c.first_bad_time_s;
}

// Found with fuzz/fuzz_trajectory_csv (libFuzzer timeout; the input is
// fuzz/corpus/trajectory_csv/span_1e7_s.csv): two rows 1e7 s apart made the
// 1 ms check take 1e10 samples, hours at start-up.
TEST(WaypointCsv, ARowSpanAboveTheMaximumIsRefusedBeforeTheMillisecondCheck) {
  EXPECT_EQ(error_of("0,0,0,1\n1e7,0,0,1\n"),
            "traj.csv:2: the rows span 1e+07 s (t = 0 .. 1e+07 s), more than the 3600 s a trajectory file may "
            "last; times are in seconds");
  // Times written in ms: a 20 s move as 20000.
  EXPECT_NE(error_of("t_s,x_m,y_m,z_m\n0,0,0,1\n20000,0,0,1.5\n").find("traj.csv:3: the rows span 2e+04 s"),
            std::string::npos);
  // A span that overflows to infinity is refused the same way.
  EXPECT_NE(error_of("0,0,0,1\n1.7e308,0,0,1\n").find("traj.csv:2: the rows span"), std::string::npos);
}

TEST(WaypointCsv, ARowSpanOfExactlyTheMaximumLoads) {
  const WaypointTrajectory tr = parse_waypoints_csv("0,0,0,1\n3600,0,0,1\n", "hold.csv", paper_limits());
  EXPECT_DOUBLE_EQ(tr.end_time_s(), kMaxWaypointSpan_s);
}

}  // namespace
}  // namespace cdpr
