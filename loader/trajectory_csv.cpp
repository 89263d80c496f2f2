// Waypoint CSV loader (loader/trajectory_csv.hpp).
#include "loader/trajectory_csv.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "loader/config.hpp"

namespace cdpr {

namespace {

constexpr std::array<std::string_view, 4> kFieldNames{"t_s", "x_m", "y_m", "z_m"};
constexpr std::array<char, 3> kAxisNames{'x', 'y', 'z'};
constexpr double kCheckStep_s = 1e-3;

// Shortest round-trip text of a double ("1.5", "10", "-4", "nan").
std::string num(double x) {
  std::array<char, 64> buf{};
  const auto res = std::to_chars(buf.data(), buf.data() + buf.size(), x);
  return std::string(buf.data(), res.ptr);
}

// Measured values: a few significant digits are enough ("12.3", "66.67").
std::string num4(double x) {
  std::array<char, 64> buf{};
  const int n = std::snprintf(buf.data(), buf.size(), "%.4g", x);
  return std::string(buf.data(), static_cast<std::size_t>(n > 0 ? n : 0));
}

std::string time3(double t) {
  std::array<char, 64> buf{};
  const int n = std::snprintf(buf.data(), buf.size(), "%.3f", t);
  return std::string(buf.data(), static_cast<std::size_t>(n > 0 ? n : 0));
}

[[noreturn]] void fail(const std::string& name, std::size_t line, const std::string& what) {
  throw ConfigError(name + ":" + std::to_string(line) + ": " + what);
}

[[noreturn]] void fail(const std::string& name, const std::string& what) { throw ConfigError(name + ": " + what); }

std::string_view trim(std::string_view s) {
  constexpr std::string_view ws = " \t\r\n\v\f";
  const auto b = s.find_first_not_of(ws);
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(ws);
  return s.substr(b, e - b + 1);
}

std::vector<std::string_view> split_fields(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  for (;;) {
    const auto comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      out.push_back(trim(line.substr(start)));
      return out;
    }
    out.push_back(trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

enum class NumStatus { kOk, kNotANumber, kOutOfRange };

// Whole-field parse: "1.0abc", "", "0x10" are not numbers. A leading '+' is
// accepted. "nan"/"inf" parse (as non-finite) so the caller can name them.
NumStatus parse_number(std::string_view field, double& out) {
  std::string_view s = field;
  if (s.size() > 1 && s.front() == '+' && s[1] != '-' && s[1] != '+') s.remove_prefix(1);
  if (s.empty()) return NumStatus::kNotANumber;
  const char* const first = s.data();
  const char* const last = s.data() + s.size();
  const auto res = std::from_chars(first, last, out, std::chars_format::general);
  if (res.ptr != last) return NumStatus::kNotANumber;
  if (res.ec == std::errc::result_out_of_range) return NumStatus::kOutOfRange;
  if (res.ec != std::errc()) return NumStatus::kNotANumber;
  return NumStatus::kOk;
}

std::string field_label(std::size_t i) {
  return "field " + std::to_string(i + 1) + " (" + std::string(kFieldNames[i]) + ")";
}

bool is_header(const std::vector<std::string_view>& fields) {
  if (fields.size() != kFieldNames.size()) return false;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    if (fields[i] != kFieldNames[i]) return false;
  }
  return true;
}

// A first content line in which nothing parses as a number is meant as a header.
bool looks_like_header(const std::vector<std::string_view>& fields) {
  for (const auto f : fields) {
    double x = 0.0;
    if (parse_number(f, x) != NumStatus::kNotANumber) return false;
  }
  return true;
}

// (Built with append: GCC 12 -O3 flags `"(" + std::string&&` with a false -Wrestrict.)
std::string position_text(const Vec3& p) {
  std::string s = "(";
  s.append(num(p.x())).append(", ").append(num(p.y())).append(", ").append(num(p.z())).append(") m");
  return s;
}

std::string axis_range_text(const TrajectoryLimits& limits, int axis) {
  return std::string(1, kAxisNames[static_cast<std::size_t>(axis)]) + " in [" + num(limits.workspace_min_m[axis]) +
         ", " + num(limits.workspace_max_m[axis]) + "]";
}

int axis_outside(const Vec3& p, const TrajectoryLimits& limits) {
  for (int i = 0; i < 3; ++i) {
    if (p[i] < limits.workspace_min_m[i] || p[i] > limits.workspace_max_m[i]) return i;
  }
  return -1;
}

// The rows read so far, each waypoint with the line of its row.
struct Rows {
  std::vector<WaypointTrajectory::Waypoint> waypoints;
  std::vector<std::size_t> lines;
};

// The fields of one content line; a line separated by something other than
// commas fails here, before the header and field-count checks.
std::vector<std::string_view> line_fields(std::string_view line, const std::string& name, std::size_t line_no) {
  auto fields = split_fields(line);
  if (fields.size() == 1 && line.find_first_of("\t; ") != std::string_view::npos) {
    fail(name, line_no,
         "expected 4 comma-separated fields, got 1 ('" + std::string(line) +
             "'); separate the fields with commas, not tabs, semicolons or spaces");
  }
  return fields;
}

// The first content line: true if it is the header (skip it); fails if it is
// meant as a header but is not exactly the expected one.
bool is_header_line(const std::vector<std::string_view>& fields, std::string_view line, const std::string& name,
                    std::size_t line_no) {
  if (is_header(fields)) return true;
  if (looks_like_header(fields)) {
    fail(name, line_no, "header must be exactly 't_s,x_m,y_m,z_m' (got '" + std::string(line) + "')");
  }
  return false;
}

// One row's four numbers (t_s, x_m, y_m, z_m), each parsed and finite.
std::array<double, 4> row_values(const std::vector<std::string_view>& fields, const std::string& name,
                                 std::size_t line_no) {
  if (fields.size() != kFieldNames.size()) {
    fail(name, line_no, "expected 4 fields, got " + std::to_string(fields.size()));
  }
  std::array<double, 4> v{};
  for (std::size_t i = 0; i < fields.size(); ++i) {
    switch (parse_number(fields[i], v[i])) {
      case NumStatus::kOk: break;
      case NumStatus::kNotANumber:
        fail(name, line_no, field_label(i) + ": '" + std::string(fields[i]) + "' is not a number");
      case NumStatus::kOutOfRange:
        fail(name, line_no, field_label(i) + ": '" + std::string(fields[i]) + "' is out of range");
    }
    if (!std::isfinite(v[i])) {
      fail(name, line_no, field_label(i) + ": " + std::string(fields[i]) + " is not finite");
    }
  }
  return v;
}

// One row against the rows before it and the workspace.
void check_row(const Rows& rows, double t_s, const Vec3& p, const TrajectoryLimits& limits, const std::string& name,
               std::size_t line_no) {
  if (rows.waypoints.empty() && t_s < 0.0) {
    // Motion starts at trajectory time 0, with the grab at the first row:
    // a negative first time would put the reference part-way along the
    // spline (away from that point, moving) when motion starts.
    fail(name, line_no, "the first row's time " + num(t_s) + " s is negative; times start at 0 s or later");
  }
  if (!rows.waypoints.empty() && !(t_s > rows.waypoints.back().t_s)) {
    fail(name, line_no,
         "time " + num(t_s) + " s is not after the previous row's " + num(rows.waypoints.back().t_s) + " s (line " +
             std::to_string(rows.lines.back()) + ")");
  }
  if (const int axis = axis_outside(p, limits); axis >= 0) {
    fail(name, line_no,
         "position " + position_text(p) + " is outside the workspace (" + axis_range_text(limits, axis) + ")");
  }
}

// Every row of the file, each checked on its own (blank lines, '#' comments
// and the header skipped).
Rows read_rows(const std::string& text, const std::string& name, const TrajectoryLimits& limits) {
  Rows rows;
  std::string_view rest(text);
  if (rest.starts_with("\xEF\xBB\xBF")) rest.remove_prefix(3);  // UTF-8 BOM

  std::size_t line_no = 0;
  bool seen_content = false;
  while (!rest.empty()) {
    const auto nl = rest.find('\n');
    const std::string_view raw = rest.substr(0, nl);
    rest = (nl == std::string_view::npos) ? std::string_view{} : rest.substr(nl + 1);
    ++line_no;

    const std::string_view line = trim(raw);
    if (line.empty() || line.front() == '#') continue;

    const auto fields = line_fields(line, name, line_no);
    if (!seen_content) {
      seen_content = true;
      if (is_header_line(fields, line, name, line_no)) continue;
    }
    const std::array<double, 4> v = row_values(fields, name, line_no);
    const double t_s = v[0];
    const Vec3 p(v[1], v[2], v[3]);
    check_row(rows, t_s, p, limits, name, line_no);
    rows.waypoints.push_back({t_s, p});
    rows.lines.push_back(line_no);
  }
  return rows;
}

// The whole file: enough rows, and a time span the spline check can afford.
void check_rows(const Rows& rows, const std::string& name) {
  if (rows.waypoints.size() < 2) {
    fail(name, "needs at least 2 waypoints (got " + std::to_string(rows.waypoints.size()) + ")");
  }
  const double t_first = rows.waypoints.front().t_s;
  const double t_last = rows.waypoints.back().t_s;
  // The spline check samples every 1 ms: bound its work before it starts (a
  // file in ms instead of s, or a stray 1e9, would take hours to check).
  if (!(t_last - t_first <= kMaxWaypointSpan_s)) {
    fail(name, rows.lines.back(),
         "the rows span " + num4(t_last - t_first) + " s (t = " + num(t_first) + " .. " + num(t_last) +
             " s), more than the " + num(kMaxWaypointSpan_s) + " s a trajectory file may last; times are in seconds");
  }
}

WaypointTrajectory build_trajectory(std::vector<WaypointTrajectory::Waypoint> waypoints, const std::string& name) {
  try {
    return WaypointTrajectory(std::move(waypoints));
  } catch (const std::invalid_argument& e) {
    fail(name, e.what());
  }
}

// The worst value over the whole check grid, to tell how far off the file is:
// {value, time}.
template <typename Value>
std::pair<double, double> peak_on_grid(const WaypointTrajectory& trajectory, double t_first, double t_last,
                                       Value&& value) {
  std::pair<double, double> worst{value(trajectory.sample(t_first)), t_first};
  for (long long k = 1;; ++k) {
    const double tk = std::min(t_first + static_cast<double>(k) * kCheckStep_s, t_last);
    const double x = value(trajectory.sample(tk));
    if (x > worst.first) worst = {x, tk};
    if (tk >= t_last) break;
  }
  return worst;
}

// The spline check failed: name the rows around the first bad time, the value
// there and its peak over the file.
[[noreturn]] void fail_spline_check(const TrajectoryCheck& check, const WaypointTrajectory& trajectory,
                                    const std::vector<double>& row_times, const std::vector<std::size_t>& row_lines,
                                    const TrajectoryLimits& limits, const std::string& name) {
  const double t_first = row_times.front(), t_last = row_times.back();
  const double t = check.first_bad_time_s;
  const TrajectorySample s = trajectory.sample(t);
  // The rows around t: the spline segment [t_k, t_k+1] that contains it;
  // the error names the later row's line (the one to move in time).
  const auto after = std::upper_bound(row_times.begin(), row_times.end(), t);
  const std::size_t k1 =
      std::clamp<std::size_t>(static_cast<std::size_t>(after - row_times.begin()), 1, row_times.size() - 1);
  const std::size_t line = row_lines[k1];
  const std::string at = " at t = " + time3(t) + " s (between the rows at lines " + std::to_string(row_lines[k1 - 1]) +
                         " and " + std::to_string(line) + ")";
  const std::string_view reason = check.reason;
  if (reason == "speed above limit") {
    const auto [v, tv] =
        peak_on_grid(trajectory, t_first, t_last, [](const TrajectorySample& q) { return q.v_WD_mps.norm(); });
    fail(name, line,
         "speed " + num4(s.v_WD_mps.norm()) + " m/s" + at + " exceeds max_speed_mps " + num(limits.max_speed_mps) +
             " (peak " + num4(v) + " m/s at t = " + time3(tv) + " s); space the waypoints further apart in time");
  }
  if (reason == "acceleration above limit") {
    const auto [a, ta] =
        peak_on_grid(trajectory, t_first, t_last, [](const TrajectorySample& q) { return q.a_WD_mps2.norm(); });
    fail(name, line,
         "acceleration " + num4(s.a_WD_mps2.norm()) + " m/s^2" + at + " exceeds max_accel_mps2 " +
             num(limits.max_accel_mps2) + " (peak " + num4(a) + " m/s^2 at t = " + time3(ta) +
             " s); space the waypoints further apart in time");
  }
  if (reason == "outside workspace" && check.axis >= 0) {
    const int i = check.axis;
    const double lo = limits.workspace_min_m[i], hi = limits.workspace_max_m[i];
    const auto [d, td] = peak_on_grid(trajectory, t_first, t_last, [&](const TrajectorySample& q) {
      return std::max(lo - q.p_WD_m[i], q.p_WD_m[i] - hi);  // distance outside along the axis
    });
    fail(name, line,
         "the spline between the waypoints leaves the workspace (" + axis_range_text(limits, i) + ")" + at +
             " and goes up to " + num4(d) + " m outside at t = " + time3(td) +
             " s; add waypoints or move them inwards");
  }
  fail(name, line, "trajectory check failed" + at + ": " + std::string(reason));
}

}  // namespace

WaypointTrajectory parse_waypoints_csv(const std::string& text, const std::string& name,
                                       const TrajectoryLimits& limits) {
  Rows rows = read_rows(text, name, limits);
  check_rows(rows, name);
  std::vector<double> row_times;
  for (const auto& w : rows.waypoints) row_times.push_back(w.t_s);
  const double t_first = row_times.front(), t_last = row_times.back();
  WaypointTrajectory trajectory = build_trajectory(std::move(rows.waypoints), name);

  const TrajectoryCheck check = check_trajectory(trajectory, limits, t_first, t_last, kCheckStep_s);
  if (!check.ok) fail_spline_check(check, trajectory, row_times, rows.lines, limits, name);
  return trajectory;
}

WaypointTrajectory load_waypoints_csv(const std::filesystem::path& path, const TrajectoryLimits& limits) {
  const std::string name = path.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) fail(name, "cannot open file");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(name, "cannot open file");
  std::ostringstream buf;
  buf << in.rdbuf();
  if (in.bad()) fail(name, "cannot read file");
  return parse_waypoints_csv(buf.str(), name, limits);
}

}  // namespace cdpr
