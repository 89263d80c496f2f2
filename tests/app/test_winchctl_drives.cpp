// `winchctl scan` and `winchctl configure-drives` against the simulated
// rig's emulated ODrives (--sim): what they find, what they write and when
// they refuse to write at all.
#include "app/winchctl_drives.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "app/outputs.hpp"
#include "loader/config.hpp"
#include "rig_configs.hpp"

namespace cdpr::winchctl {
namespace {

nlohmann::json read_json(const std::filesystem::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

DriveTarget sim_target(const std::string& name) {
  DriveTarget t;
  t.sim = true;
  t.metrics_path = (std::filesystem::temp_directory_path() / ("cdpr_" + name + ".json")).string();
  return t;
}

const odrive::Heartbeat kIdle{0, odrive::AxisState::kIdle, 0, true};

TEST(ConfigureRefusal, OnlyAnIdleAxisOfTheEndpointsFilesFirmwareIsWrittenTo) {
  const RigConfig cfg = load_rig_config(testing::kSourceDir / "config/paper.yaml");
  const odrive::DriveEndpoints& ep = *cfg.drive_endpoints;
  const odrive::Version v0610{2, 6, 2, 0, 0, 6, 10, 0};
  EXPECT_FALSE(configure_refusal(kIdle, v0610, ep).has_value());
  odrive::Heartbeat armed = kIdle;
  armed.axis_state = odrive::AxisState::kClosedLoopControl;
  EXPECT_NE(configure_refusal(armed, v0610, ep)
                .value_or("")
                .find("axis in CLOSED_LOOP_CONTROL: configure-drives never "
                      "writes to an axis that is not idle"),
            std::string::npos);
  EXPECT_NE(configure_refusal(std::nullopt, v0610, ep).value_or("").find("no heartbeat"), std::string::npos);
  EXPECT_NE(configure_refusal(kIdle, std::nullopt, ep).value_or("").find("no answer to Get_Version"),
            std::string::npos);
  odrive::Version other = v0610;
  other.hw_major = 4;
  EXPECT_NE(configure_refusal(kIdle, other, ep).value_or("").find("firmware 0.6.10 on hardware 4.2.0, but"),
            std::string::npos);
}

TEST(ScanSim, ListsTheFourDrivesWithTheirVersionsSerialsAndStates) {
  RigConfig cfg = load_rig_config(testing::kSourceDir / "config/realistic.yaml");
  cfg.can.drives[1].serial_number = 0x3868345A3539;
  cfg.sim.drives.serial_numbers[1] = 0x3868345A3599;  // the drive on node 1 is another than the rig file records
  const DriveTarget t = sim_target("scan");
  EXPECT_EQ(run_scan(cfg, t), kExitStopped);
  const nlohmann::json j = read_json(t.metrics_path);
  ASSERT_EQ(j["buses"].size(), 2u);
  const nlohmann::json& a = j["buses"][0]["drives"];
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0]["node_id"], 0);
  EXPECT_EQ(a[0]["firmware"], "0.6.10");
  EXPECT_EQ(a[0]["hardware"], "6.2.0");
  EXPECT_EQ(a[0]["axis_state"], "IDLE");
  EXPECT_EQ(a[0]["active_errors"], 0);
  EXPECT_EQ(a[0]["rig_file"], "drive 0 (node 0, bus A)");
  EXPECT_EQ(a[1]["serial_number"], "3868345A3599");
  EXPECT_EQ(a[1]["rig_file"], "drive 1 (node 1, bus A), but its serial is 3868345A3539 in the rig file");
  EXPECT_EQ(j["buses"][1]["drives"].size(), 2u);
}

TEST(ConfigureDrivesSim, WritesOnlyWhatDiffersReadsBackSavesAndFindsItAfterTheReboot) {
  RigConfig cfg = load_rig_config(testing::kSourceDir / "config/realistic.yaml");
  cfg.sim.drives.settings.push_back({2, odrive::DriveSetting::kEncoderRateMs, 10.0});
  cfg.sim.drives.settings.push_back({0, odrive::DriveSetting::kVelLimit, 10.0});
  const DriveTarget t = sim_target("configure");
  EXPECT_EQ(run_configure_drives(cfg, t), kExitStopped);
  const nlohmann::json j = read_json(t.metrics_path);
  EXPECT_EQ(j["saved"], true);
  EXPECT_TRUE(j["after_reboot_disagree"].empty());
  ASSERT_EQ(j["drives"].size(), 4u);
  ASSERT_EQ(j["drives"][0]["written"].size(), 1u);
  EXPECT_EQ(j["drives"][0]["written"][0]["endpoint"], "axis0.controller.config.vel_limit");
  EXPECT_EQ(j["drives"][0]["written"][0]["before"], 10.0);
  EXPECT_EQ(j["drives"][0]["written"][0]["written"], 30.0);
  EXPECT_TRUE(j["drives"][1]["written"].empty());
  ASSERT_EQ(j["drives"][2]["written"].size(), 1u);
  EXPECT_EQ(j["drives"][2]["written"][0]["endpoint"], "axis0.config.can.encoder_msg_rate_ms");
}

TEST(ConfigureDrivesSim, OnFirmware0611EveryWriteIsConfirmedByTheDrive) {
  RigConfig cfg = load_rig_config(testing::kSourceDir / "config/realistic.yaml");
  cfg.drive_endpoints->fw = {0, 6, 11};  // an endpoints file for 0.6.11 (same ids, for the test)
  cfg.sim.drives.settings.push_back({3, odrive::DriveSetting::kVelGain, 0.5});
  const DriveTarget t = sim_target("configure11");
  EXPECT_EQ(run_configure_drives(cfg, t), kExitStopped);
  EXPECT_EQ(read_json(t.metrics_path)["drives"][3]["written"].size(), 1u);
}

TEST(ConfigureDrivesSim, DrivesThatAlreadyHoldEverythingAreNeitherWrittenNorSaved) {
  const RigConfig cfg = load_rig_config(testing::kSourceDir / "config/paper.yaml");
  const DriveTarget t = sim_target("configure_none");
  EXPECT_EQ(run_configure_drives(cfg, t), kExitStopped);
  EXPECT_EQ(read_json(t.metrics_path)["saved"], false);
}

TEST(ConfigureDrivesSim, ADriveOfAnotherFirmwareIsRefusedBeforeAnythingIsWritten) {
  RigConfig cfg = load_rig_config(testing::kSourceDir / "config/realistic.yaml");
  cfg.sim.drives.firmware = std::array<std::uint8_t, 3>{0, 6, 9};
  cfg.sim.drives.settings.push_back({2, odrive::DriveSetting::kEncoderRateMs, 10.0});
  const DriveTarget t = sim_target("configure_refused");
  EXPECT_EQ(run_configure_drives(cfg, t), kExitDrivesRefused);
  const nlohmann::json j = read_json(t.metrics_path);
  ASSERT_EQ(j["refused"].size(), 4u);
  EXPECT_FALSE(j.contains("drives"));  // nothing written
}

TEST(ConfigureDrivesSim, NeedsExactlyOneTargetAndAnEndpointsFile) {
  RigConfig cfg = load_rig_config(testing::kSourceDir / "config/paper.yaml");
  DriveTarget none;
  EXPECT_EQ(run_configure_drives(cfg, none), kExitRefused);
  cfg.drive_endpoints.reset();
  EXPECT_EQ(run_configure_drives(cfg, sim_target("x")), kExitRefused);
}

}  // namespace
}  // namespace cdpr::winchctl
