// The sections of a rig file, each read on top of the YAML framework
// (loader/yaml_reader.hpp). Internal to loader/; the schema is docs/config.md.
// Single-value constraints are checked while reading (the path is exactly
// where the value was written); constraints between values once their map
// is read, so they see the final values (file or default).
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "loader/config.hpp"
#include "loader/yaml_reader.hpp"

namespace cdpr::yaml {

// A sequence of four [x, y, z], one per pulley A1..A4 (rig.pulleys_m,
// sim.model_error.pulley_offset_m).
void read_pulleys(const Reader& r, const YAML::Node& n, const std::string& path, std::array<Vec3, kNumCables>& p_WA);
void read_rig(Reader& r, const YAML::Node& n, const std::string& path, RigModel& m);
void read_controllers(Reader& r, const YAML::Node& n, const std::string& path, ControllerGains& g);
void read_sim(Reader& r, const YAML::Node& n, const std::string& path, SimParams& s);
// can:, with its endpoints_file (the path as written, "" when absent).
void read_can(Reader& r, const YAML::Node& n, const std::string& path, CanConfig& c, std::string& endpoints_file);
void read_safety(Reader& r, const YAML::Node& n, const std::string& path, SafetyConfig& s);
void read_estimator(Reader& r, const YAML::Node& n, const std::string& path, EstimatorConfig& e);
void read_drives(Reader& r, const YAML::Node& n, const std::string& path, DriveSettings& d);
// A drive serial number in hex (can.drives[i].serial_number, sim.drives).
[[nodiscard]] std::uint64_t read_serial_number(const Reader& r, const YAML::Node& v, const std::string& p);
// "a.b.c", each part 0..255 (fw_version allows ODrive's "-N" suffix).
[[nodiscard]] std::array<std::uint8_t, 3> version_triple(const Reader& r, const YAML::Node& n, const std::string& path,
                                                         bool allow_suffix);
// After every section: the landing pose inside the workspace.
void check_safety(const Reader& r, const RigConfig& c);
// After every section: the drives' limits against the rig's.
void check_drives(const Reader& r, const RigConfig& c);

}  // namespace cdpr::yaml
