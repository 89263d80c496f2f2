// Start-up loading of a rig file (YAML): the loader fills the types their
// consumers define (RigModel and the gains in control/, CanConfig in hal/,
// SafetyConfig in firmware/, SimParams in sim/) and is their only reader. Throws cdpr::ConfigError whose
// message names the file, the key path and what is wrong, e.g.
//   config/paper.yaml: rig.tension.min_N: must be > 0 (got -1)
// Never used inside the loop.
#pragma once

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "control/controller.hpp"
#include "control/rig_model.hpp"
#include "firmware/firmware_config.hpp"
#include "hal/can_config.hpp"
#include "sim/sim_params.hpp"

namespace cdpr {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RigConfig {
  std::filesystem::path source;  // file it was loaded from
  // Filled by winchctl (app/outputs.hpp identify()), empty elsewhere: the
  // SHA-256 of the file's bytes, and the gains file loaded over the
  // `controllers:` section with its SHA-256. They head every log and
  // metrics file.
  std::string sha256;
  std::filesystem::path gains_source;
  std::string gains_sha256;
  RigModel model{};
  ControllerGains gains{};  // defaults, overridden by the `controllers:` section
  SimParams sim{};
  CanConfig can{};
  SafetyConfig safety{};
  EstimatorConfig estimator{};
  // can.endpoints_file, loaded (loader/flat_endpoints.hpp); nothing when
  // the rig file names none.
  std::optional<odrive::DriveEndpoints> drive_endpoints{};

  // What the firmware is told (everything but the simulation's own part).
  [[nodiscard]] FirmwareConfig firmware() const {
    return FirmwareConfig{model, gains, can, safety, estimator, drive_endpoints};
  }
};

// The landing pose in effect: safety.landing_m, or below home on the floor.
[[nodiscard]] inline Vec3 landing_pose_m(const RigConfig& c) noexcept { return landing_pose_m(c.model, c.safety); }

// Load and validate a rig file. Throws ConfigError (file + key + problem).
[[nodiscard]] RigConfig load_rig_config(const std::filesystem::path& path);

// Parse from YAML text (tests, fuzzers); `name` stands in for the file name.
[[nodiscard]] RigConfig parse_rig_config(const std::string& yaml_text, const std::string& name);

// Override gains from a gains file (as written by `winchsim tune`):
// a YAML map with the same `controllers:` section. Throws ConfigError;
// `gains` is left unchanged when it throws.
void load_gains_file(const std::filesystem::path& path, ControllerGains& gains);

// Parse a gains file from YAML text (tests, fuzzers); `name` stands in for the
// file name. Same checks, errors and guarantee as load_gains_file.
void parse_gains(const std::string& yaml_text, const std::string& name, ControllerGains& gains);

}  // namespace cdpr
