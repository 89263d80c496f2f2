// The state file (firmware/rig_state_file.hpp): what is written is read back
// exactly, atomically replaced, and a torn, edited, foreign or invalidated
// file is refused naming why; single-turn angles compare across the wrap.
#include "firmware/rig_state_file.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace cdpr {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("cdpr_state_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

RigState parked() {
  RigState s;
  s.rig_sha256 = "c3759632c65890893817fcba34a50ab8cffd97999aef8b90c98b13e6f7e7f135";
  s.end_state = FirmwareState::kFault;
  s.end_fault = FirmwareFault::kDriveError;
  s.brakes_holding = true;
  s.p_WG_m = Vec3(0.1, -0.2, 1.3);
  s.length_m = Vec4(5.1, 5.2, 5.3, 5.4) / 3.0;  // not short decimals
  s.motor_turns = Vec4(-12.25, 3.5, 1e-9, 123.456789012345);
  s.raw_angle_turns = Vec4(0.0, 0.25, 0.999, 0.5);
  return s;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(RigStateFile, WhatIsWrittenIsReadBackBitForBit) {
  const fs::path p = fresh_dir("roundtrip") / "state";
  const RigState s = parked();
  write_rig_state(p, s);
  const StateFileRead r = read_rig_state(p, s.rig_sha256);
  ASSERT_EQ(r.status, StateFileStatus::kOk) << r.why;
  EXPECT_EQ(r.state.end_state, FirmwareState::kFault);
  EXPECT_EQ(r.state.end_fault, FirmwareFault::kDriveError);
  EXPECT_TRUE(r.state.brakes_holding);
  EXPECT_EQ(r.state.p_WG_m, s.p_WG_m);
  EXPECT_EQ(r.state.length_m, s.length_m);
  EXPECT_EQ(r.state.motor_turns, s.motor_turns);
  EXPECT_EQ(r.state.raw_angle_turns, s.raw_angle_turns);
  EXPECT_FALSE(fs::exists(p.string() + ".tmp"));  // renamed over, nothing left beside it
}

TEST(RigStateFile, AMissingFileIsSaidSoAndAnInvalidatedOneSaysTheRigWasArmed) {
  const fs::path p = fresh_dir("missing") / "state";
  EXPECT_EQ(read_rig_state(p, "x").status, StateFileStatus::kMissing);
  write_rig_state(p, parked());
  invalidate_rig_state(p);
  const StateFileRead r = read_rig_state(p, parked().rig_sha256);
  EXPECT_EQ(r.status, StateFileStatus::kArmed);
  EXPECT_NE(r.why.find("armed the drives"), std::string::npos) << r.why;
}

TEST(RigStateFile, ACutShortOrEditedFileIsTornAndAnotherRigsIsForeign) {
  const fs::path dir = fresh_dir("torn");
  const fs::path p = dir / "state";
  const RigState s = parked();
  write_rig_state(p, s);
  const std::string text = slurp(p);
  for (const std::size_t keep : {text.size() - 1, text.size() / 2, std::size_t{5}, std::size_t{0}}) {
    std::ofstream(p, std::ios::binary | std::ios::trunc) << text.substr(0, keep);
    EXPECT_EQ(read_rig_state(p, s.rig_sha256).status, StateFileStatus::kTorn) << keep;
  }
  std::string edited = text;
  edited[edited.find("length_m ") + 9] = '9';  // one digit of a length
  std::ofstream(p, std::ios::binary | std::ios::trunc) << edited;
  const StateFileRead r = read_rig_state(p, s.rig_sha256);
  EXPECT_EQ(r.status, StateFileStatus::kTorn);
  EXPECT_NE(r.why.find("checksum does not match"), std::string::npos) << r.why;
  write_rig_state(p, s);
  const StateFileRead f = read_rig_state(p, "0123");
  EXPECT_EQ(f.status, StateFileStatus::kForeign);
  EXPECT_NE(f.why.find("written for another rig file"), std::string::npos) << f.why;
}

TEST(RigStateFile, AFailedWriteLeavesTheOldFileAsItWas) {
  const fs::path dir = fresh_dir("failed");
  const fs::path p = dir / "state";
  write_rig_state(p, parked());
  const std::string before = slurp(p);
  fs::create_directory(p.string() + ".tmp");  // the temporary cannot be opened as a file
  RigState other = parked();
  other.length_m.setZero();
  EXPECT_THROW(write_rig_state(p, other), std::runtime_error);
  EXPECT_EQ(slurp(p), before);
}

TEST(RigStateFile, SingleTurnAnglesAgreeAcrossTheWrapAndAWholeTurnIsInvisible) {
  EXPECT_TRUE(single_turn_angle_agrees(0.999, 0.001, 0.003));
  EXPECT_TRUE(single_turn_angle_agrees(0.001, 0.999, 0.003));
  EXPECT_FALSE(single_turn_angle_agrees(0.999, 0.010, 0.003));
  EXPECT_TRUE(single_turn_angle_agrees(0.25, 1.25, 1e-9));  // a whole turn: the brakes must have held
  EXPECT_FALSE(single_turn_angle_agrees(0.25, 0.75, 0.1));
  EXPECT_FALSE(single_turn_angle_agrees(0.25, std::nan(""), 0.1));
}

}  // namespace
}  // namespace cdpr
