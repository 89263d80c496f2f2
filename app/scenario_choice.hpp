// The scenario a command line names (winchctl, winchsim): a waypoint CSV file
// when one is given, else a named scenario (sim/scenario.hpp).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "control/controller.hpp"
#include "control/rig_model.hpp"
#include "sim/scenario.hpp"

namespace cdpr {

// `trajectory_csv` non-empty: the file, validated against the model's
// workspace and limits (throws ConfigError naming file and line), as the
// scenario "csv". Else make_scenario(name, model) (throws
// std::invalid_argument on an unknown name).
[[nodiscard]] Scenario choose_scenario(const std::string& name, const RigModel& model,
                                       const std::filesystem::path& trajectory_csv);

// Every law's name (kAllControllers), for a command line's --controller.
[[nodiscard]] inline std::vector<std::string> controller_choices() {
  std::vector<std::string> names;
  for (ControllerKind k : kAllControllers) names.emplace_back(controller_name(k));
  return names;
}

}  // namespace cdpr
