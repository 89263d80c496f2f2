#include "app/outputs.hpp"

#include "hal/sha256.hpp"
#include "hal/version.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace cdpr::winchctl {

void warn_incomplete(const char* what, const std::string& path, const TelemetryLogStats& s) {
  if (s.rows_dropped > 0)
    std::fprintf(stderr, "winchctl: warning: %s %s: %llu dropped (the writer fell behind; gaps in the file)\n", what,
                 path.c_str(), static_cast<unsigned long long>(s.rows_dropped));
  if (s.write_failed) std::fprintf(stderr, "winchctl: warning: %s %s: a write failed\n", what, path.c_str());
}

std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}

nlohmann::json stats_json(const LatencyStats& s) {
  return {{"p50", s.p50}, {"p99", s.p99}, {"max", s.max}, {"samples", s.samples}};
}

namespace {

// A telemetry log's or a candump recording's figures; `unit`: what it writes
// (rows, frames), part of every key.
nlohmann::json written_json(const std::string& path, const TelemetryLogStats& s, const std::string& unit) {
  return {{"path", path},
          {unit + "_written", s.rows_written},
          {unit + "_dropped", s.rows_dropped},
          {"write_failed", s.write_failed},
          {"ring_" + unit, s.ring_rows},
          {"ring_max_fill_" + unit, s.ring_max_fill}};
}

}  // namespace

nlohmann::json log_json(const std::string& path, const TelemetryLogStats& s) { return written_json(path, s, "rows"); }

nlohmann::json candump_json(const std::string& path, const TelemetryLogStats& s) {
  return written_json(path, s, "frames");
}

void make_parent_dirs(const std::string& path) {
  if (!path.empty() && std::filesystem::path(path).has_parent_path())
    std::filesystem::create_directories(std::filesystem::path(path).parent_path());
}
namespace {

std::string file_sha256(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return in ? sha256_hex(ss.str()) : std::string();
}

}  // namespace

void identify(RigConfig& cfg) {
  cfg.sha256 = file_sha256(cfg.source);
  if (!cfg.gains_source.empty()) cfg.gains_sha256 = file_sha256(cfg.gains_source);
}

std::string identity_line(const RigConfig& cfg) {
  std::string s = std::string("# cdpr-firmware ") + firmware_version() + ", rig " + cfg.source.string() + " sha256 " +
                  (cfg.sha256.empty() ? "unknown" : cfg.sha256);
  if (!cfg.gains_source.empty()) s += ", gains " + cfg.gains_source.string() + " sha256 " + cfg.gains_sha256;
  return s;
}

std::string identified_header(const RigConfig& cfg, const char* header) { return identity_line(cfg) + "\n" + header; }

void add_identity_json(nlohmann::json& j, const RigConfig& cfg) {
  j["firmware_version"] = firmware_version();
  j["rig_file"] = {{"path", cfg.source.string()}, {"sha256", cfg.sha256}};
  j["gains_file"] = cfg.gains_source.empty()
                        ? nlohmann::json(nullptr)
                        : nlohmann::json{{"path", cfg.gains_source.string()}, {"sha256", cfg.gains_sha256}};
}

void add_diagnostics_json(nlohmann::json& j, const DiagnosticsSummary& d,
                          const std::optional<odrive::ErrorStatus>& fault_errors) {
  const auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  nlohmann::json drives = nlohmann::json::array();
  for (std::size_t i = 0; i < d.max_motor_C.size(); ++i)
    drives.push_back({{"max_motor_C", num(d.max_motor_C[i])},
                      {"max_fet_C", num(d.max_fet_C[i])},
                      {"min_bus_V", num(d.min_bus_V[i])},
                      {"max_bus_V", num(d.max_bus_V[i])},
                      {"max_bus_A", num(d.max_bus_A[i])},
                      {"max_electrical_W", num(d.max_electrical_W[i])}});
  j["drives"] = drives;
  j["fault_active_errors"] = fault_errors ? nlohmann::json(fault_errors->active_errors) : nlohmann::json(nullptr);
  j["fault_disarm_reason"] = fault_errors ? nlohmann::json(fault_errors->disarm_reason) : nlohmann::json(nullptr);
}

void report_drive_check(const std::vector<std::string>& findings, nlohmann::json& j) {
  for (const std::string& f : findings) std::fprintf(stderr, "winchctl: drive check: %s\n", f.c_str());
  j["drive_check"] = findings;
}

}  // namespace cdpr::winchctl
