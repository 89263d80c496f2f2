// The rig files the simulation tests run on, loaded from the source tree
// (CDPR_SOURCE_DIR, defined for every test executable).
#pragma once

#include <filesystem>
#include <string>

#include "loader/config.hpp"

namespace cdpr::testing {

inline const std::filesystem::path kSourceDir = CDPR_SOURCE_DIR;

// config/<rig>.yaml with the gains of config/gains/tuned.yaml (as the quick
// start's main job runs it); `brakes` sets rig.winches.brake on every winch.
inline RigConfig rig_with_tuned_gains(const char* rig = "paper", bool brakes = false) {
  RigConfig cfg = load_rig_config(kSourceDir / "config" / (std::string(rig) + ".yaml"));
  load_gains_file(kSourceDir / "config/gains/tuned.yaml", cfg.gains);
  for (WinchParams& w : cfg.model.winch) w.brake = brakes;
  return cfg;
}

}  // namespace cdpr::testing
