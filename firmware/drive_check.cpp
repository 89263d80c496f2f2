// The check of every drive before arming. Behaviour: firmware/drive_check.hpp.
// step() is the loop's: no allocation, no exceptions.
#include "firmware/drive_check.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "hal/odrive_sdo.hpp"

namespace cdpr {
namespace {

using odrive::DriveSetting;

std::int64_t to_ns(double s) noexcept { return static_cast<std::int64_t>(std::llround(s * 1e9)); }

}  // namespace

const char* drive_check_failure_name(DriveCheckFailure f) noexcept {
  switch (f) {
    case DriveCheckFailure::kNone: return "none";
    case DriveCheckFailure::kNoVersion: return "no_version";
    case DriveCheckFailure::kVersionMismatch: return "version_mismatch";
    case DriveCheckFailure::kDuplicateNode: return "duplicate_node";
    case DriveCheckFailure::kNoAnswer: return "no_answer";
    case DriveCheckFailure::kWrongEndpoint: return "wrong_endpoint";
    case DriveCheckFailure::kShortAnswer: return "short_answer";
    case DriveCheckFailure::kBadValue: return "bad_value";
    case DriveCheckFailure::kUnexpectedAnswer: return "unexpected_answer";
    case DriveCheckFailure::kSettingMismatch: return "setting_mismatch";
    case DriveCheckFailure::kNoSerial: return "no_serial";
    case DriveCheckFailure::kSerialMismatch: return "serial_mismatch";
  }
  return "unknown";
}

DriveCheck::DriveCheck(const FirmwareConfig& config, double period_s, const DriveCheckSettings& settings)
    : endpoints_(config.drive_endpoints),
      can_(config.can),
      settings_(settings),
      window_ns_(std::max(to_ns(settings.window_s), to_ns(2.0 * period_s))),
      timeout_ns_(std::max(to_ns(settings.answer_timeout_s), to_ns(2.0 * period_s))) {
  settings_.tries = std::max(1, settings_.tries);
  for (std::size_t i = 0; i < kNumCables; ++i) {
    expected_[i] = expected_drive_settings(config.model.drives, config.can, i);
    for (std::size_t s = 0; s < odrive::kDriveSettingCount; ++s)
      if (expected_[i][s].checked) reads_[i][read_count_[i]++] = static_cast<DriveSetting>(s);
  }
}

int DriveCheck::first_failed() const noexcept {
  for (std::size_t i = 0; i < kNumCables; ++i)
    if (records_[i].failure != DriveCheckFailure::kNone) return static_cast<int>(i);
  return -1;
}

void DriveCheck::fail(std::size_t i, DriveCheckFailure f) noexcept {
  DriveCheckRecord& r = records_[i];
  r.failure = f;
  r.done = true;
  if (progress_[i].phase == Phase::kRead && progress_[i].next < read_count_[i]) {
    r.setting = reads_[i][progress_[i].next];
    r.asked_endpoint = endpoints_->at(r.setting).id;
  }
  r.requests = static_cast<std::uint32_t>(progress_[i].tries);
  progress_[i].phase = Phase::kDone;
}

void DriveCheck::ask(DriveIo& io, std::size_t i, std::int64_t now_ns) noexcept {
  Progress& p = progress_[i];
  const WinchDrive& d = io.drives()[i];
  io.send(d.bus(), d.sdo_read_frame(endpoints_->at(reads_[i][p.next]).id));
  p.asked_ns = now_ns;
  ++p.tries;
  p.answered = false;
}

void DriveCheck::compare(std::size_t i) noexcept {
  DriveCheckRecord& r = records_[i];
  bool differs = false;
  for (std::size_t k = 0; k < read_count_[i]; ++k) {
    const auto s = static_cast<std::size_t>(reads_[i][k]);
    const std::optional<double>& got = r.actual[s];
    r.differs[s] = !got || !drive_setting_agrees(endpoints_->settings[s].type, expected_[i][s].value, *got);
    differs = differs || r.differs[s];
  }
  r.failure = differs ? DriveCheckFailure::kSettingMismatch : DriveCheckFailure::kNone;
  r.done = true;
  progress_[i].phase = Phase::kDone;
}

// The window is over for drive i, which has its version: the version and
// the serial number against the rig file, then the reads.
void DriveCheck::end_identify(std::size_t i) noexcept {
  DriveCheckRecord& r = records_[i];
  const Progress& p = progress_[i];
  // A repeat of Get_Version may draw a late answer to the one before.
  if (p.versions > (identify_tries_ > 1 ? 2u : 1u)) {
    r.answers = p.versions;
    fail(i, DriveCheckFailure::kDuplicateNode);
    return;
  }
  if (!odrive::version_matches(*endpoints_, r.version)) {
    fail(i, DriveCheckFailure::kVersionMismatch);
    return;
  }
  const std::uint64_t serial = can_.drives[i].serial_number;
  if (serial != 0) {
    if (p.addresses > 1) {
      r.answers = p.addresses;
      fail(i, DriveCheckFailure::kDuplicateNode);
      return;
    }
    if (!r.serial_seen) {
      fail(i, DriveCheckFailure::kNoSerial);
      return;
    }
    if (r.serial_number != serial) {
      fail(i, DriveCheckFailure::kSerialMismatch);
      return;
    }
  }
  progress_[i].phase = Phase::kRead;
  progress_[i].tries = 0;
}

void DriveCheck::identify(DriveIo& io, std::int64_t now_ns) noexcept {
  if (now_ns - identify_since_ns_ < window_ns_) return;
  bool ask_again = false;
  for (std::size_t i = 0; i < kNumCables; ++i) {
    if (progress_[i].phase != Phase::kIdentify) continue;
    Progress& p = progress_[i];
    // A drive not heard from yet (no heartbeat: still booting, or its
    // process not yet up in a HIL session) is asked again without counting:
    // BOOT's timeout ends the wait.
    const bool heard = io.drives()[i].status().heartbeat_seen;
    if (records_[i].version_seen) {
      end_identify(i);
    } else if (heard && p.tries >= settings_.tries) {
      fail(i, DriveCheckFailure::kNoVersion);
    } else {
      ask_again = true;
    }
  }
  if (!ask_again) return;
  ++identify_tries_;
  identify_since_ns_ = now_ns;
  for (std::size_t i = 0; i < kNumCables; ++i) {
    Progress& p = progress_[i];
    if (p.phase != Phase::kIdentify) continue;
    p.versions = 0;
    if (io.drives()[i].status().heartbeat_seen) ++p.tries;
    const WinchDrive& d = io.drives()[i];
    io.send(d.bus(), d.version_request_frame());
  }
}

void DriveCheck::read(DriveIo& io, std::size_t i, const DriveAnswers& a, std::int64_t now_ns) noexcept {
  Progress& p = progress_[i];
  DriveCheckRecord& r = records_[i];
  for (std::size_t k = 0; k < a.sdo_kept(); ++k) {
    const odrive::TxSdo& tx = a.sdo[k];
    const DriveSetting s = reads_[i][p.next];
    const odrive::EndpointRef& ep = endpoints_->at(s);
    if (!p.answered && tx.endpoint_id == ep.id) {
      if (tx.value_bytes < odrive::sdo_type_bytes(ep.type)) {
        r.got_value_bytes = tx.value_bytes;
        fail(i, DriveCheckFailure::kShortAnswer);
        return;
      }
      const std::optional<double> v = odrive::sdo_decode(ep.type, tx.value);
      if (!v) {
        fail(i, DriveCheckFailure::kBadValue);
        return;
      }
      r.actual[static_cast<std::size_t>(s)] = v;
      p.answered = true;
      p.any_answered = true;
      p.last_answered = ep.id;
      p.spare_answers = static_cast<std::uint32_t>(p.tries - 1);
    } else if (p.any_answered && tx.endpoint_id == p.last_answered) {
      // A second answer: another drive on this node id (unless it is the
      // late answer to a repeated read).
      if (p.spare_answers == 0) {
        r.answers = 2;
        r.setting = s;  // reported at the read it came in
        fail(i, DriveCheckFailure::kDuplicateNode);
        return;
      }
      --p.spare_answers;
    } else {
      r.got_endpoint = tx.endpoint_id;
      fail(i, DriveCheckFailure::kWrongEndpoint);
      return;
    }
  }
  if (a.sdo_count > DriveAnswers::kCapacity) {
    r.answers = a.sdo_count;
    fail(i, DriveCheckFailure::kDuplicateNode);
    return;
  }
  if (p.answered) {
    if (++p.next == read_count_[i]) {
      compare(i);
      return;
    }
    p.tries = 0;
    ask(io, i, now_ns);
  } else if (now_ns - p.asked_ns >= timeout_ns_) {
    if (p.tries >= settings_.tries) {
      fail(i, DriveCheckFailure::kNoAnswer);
      return;
    }
    ask(io, i, now_ns);
  }
}

void DriveCheck::step(DriveIo& io, std::int64_t now_ns) noexcept {
  if (!enabled() || done_) return;
  if (progress_[0].phase == Phase::kStart) {
    identify_since_ns_ = now_ns;
    identify_tries_ = 1;
    std::array<bool, 8> address_asked{};
    for (std::size_t i = 0; i < kNumCables; ++i) {
      progress_[i].phase = Phase::kIdentify;
      progress_[i].tries = io.drives()[i].status().heartbeat_seen ? 1 : 0;
      const WinchDrive& d = io.drives()[i];
      io.send(d.bus(), d.version_request_frame());
    }
    for (std::size_t i = 0; i < kNumCables; ++i) {
      const std::size_t bus = io.drives()[i].bus();
      if (can_.drives[i].serial_number == 0 || bus >= address_asked.size() || address_asked[bus]) continue;
      address_asked[bus] = true;
      io.send(bus, odrive::encode(odrive::kBroadcastNode, odrive::Request{odrive::Cmd::kAddress}));
    }
    return;
  }
  for (std::size_t i = 0; i < kNumCables; ++i) {
    const DriveAnswers a = io.take_answers(i);
    Progress& p = progress_[i];
    DriveCheckRecord& r = records_[i];
    if (p.phase == Phase::kIdentify) {
      if (a.version_count > 0 && !r.version_seen) {
        r.version_seen = true;
        r.version = a.versions[0];
      }
      p.versions += a.version_count;
      if (a.address_count > 0 && !r.serial_seen) {
        r.serial_seen = true;
        r.serial_number = a.addresses[0].serial_number;
      }
      p.addresses += a.address_count;
      if (a.sdo_count > 0) {
        r.got_endpoint = a.sdo[0].endpoint_id;
        fail(i, DriveCheckFailure::kUnexpectedAnswer);
      }
    } else if (p.phase == Phase::kRead) {
      read(io, i, a, now_ns);
    }
  }
  identify(io, now_ns);
  // A drive that has just left the identify phase asks its first read now.
  for (std::size_t i = 0; i < kNumCables; ++i) {
    Progress& p = progress_[i];
    if (p.phase != Phase::kRead || p.tries != 0) continue;
    if (read_count_[i] == 0) {
      compare(i);
    } else {
      ask(io, i, now_ns);
    }
  }
  done_ = std::all_of(records_.begin(), records_.end(), [](const DriveCheckRecord& r) { return r.done; });
}

// ------------------------------------------------------------ the refusal

namespace {

std::string setting_name(DriveSetting s, std::uint16_t id) {
  return std::string(odrive::endpoint_path(s)) + " (endpoint " + std::to_string(id) + ")";
}

}  // namespace

std::vector<std::string> describe_drive_check(const DriveCheck& check, const CanConfig& can) {
  std::vector<std::string> out;
  if (!check.enabled()) return out;
  const odrive::DriveEndpoints& ep = check.endpoints();
  for (std::size_t i = 0; i < kNumCables; ++i) {
    const DriveCheckRecord& r = check.record(i);
    const std::string who = drive_label(i, can) + ": ";
    const std::string asked = setting_name(r.setting, r.asked_endpoint);
    const std::string tries = std::to_string(r.requests) + (r.requests == 1 ? " request" : " requests");
    switch (r.failure) {
      case DriveCheckFailure::kNone: break;
      case DriveCheckFailure::kNoVersion:
        out.push_back(who + "no answer to Get_Version (" + tries +
                      "): a drive without ODrive CANSimple 0.6, or none on this node id and bus");
        break;
      case DriveCheckFailure::kVersionMismatch:
        out.push_back(who + versions_text(r.version) + " (Get_Version), but " + ep.source + " is for " +
                      versions_text(ep) +
                      ": give can.endpoints_file the flat_endpoints.json of the drive's own release and board");
        break;
      case DriveCheckFailure::kDuplicateNode:
        out.push_back(who + std::to_string(r.answers) +
                      " answers to one request: more than one drive answers for this node id; give each drive "
                      "its own (axis0.config.can.node_id)");
        break;
      case DriveCheckFailure::kNoAnswer:
        out.push_back(who + "no answer to the SDO read of " + asked + " (" + tries +
                      "): the drive's firmware does not have this endpoint id (another version than " + ep.source +
                      "?)");
        break;
      case DriveCheckFailure::kWrongEndpoint:
        out.push_back(who + "asked for " + asked + ", the answer was for endpoint " + std::to_string(r.got_endpoint) +
                      ": the drive's endpoint ids are not those of " + ep.source);
        break;
      case DriveCheckFailure::kShortAnswer:
        out.push_back(who + "the answer for " + asked + " carried " + std::to_string(r.got_value_bytes) +
                      " value bytes; its type " + std::string(odrive::sdo_type_name(ep.at(r.setting).type)) +
                      " needs " + std::to_string(odrive::sdo_type_bytes(ep.at(r.setting).type)));
        break;
      case DriveCheckFailure::kBadValue:
        out.push_back(who + "the answer for " + asked + " is no " +
                      std::string(odrive::sdo_type_name(ep.at(r.setting).type)) + " value");
        break;
      case DriveCheckFailure::kUnexpectedAnswer:
        out.push_back(who + "an SDO answer for endpoint " + std::to_string(r.got_endpoint) +
                      " that was not asked for: another host is talking to the drive (odrivetool, a second "
                      "controller)?");
        break;
      case DriveCheckFailure::kSettingMismatch: {
        for (std::size_t s = 0; s < odrive::kDriveSettingCount; ++s) {
          if (!r.differs[s]) continue;
          const auto setting = static_cast<DriveSetting>(s);
          out.push_back(describe(
              DriveSettingMismatch{i, setting, ep.at(setting).id, check.expected(i)[s].value, r.actual[s]}, can));
        }
        break;
      }
      case DriveCheckFailure::kNoSerial:
        out.push_back(who + "the rig file records serial number " + hex_text(can.drives[i].serial_number) +
                      "; the drive gave none (Address, ODrive firmware 0.6.9 and later)");
        break;
      case DriveCheckFailure::kSerialMismatch:
        out.push_back(who + "serial number " + hex_text(r.serial_number) + ", the rig file records " +
                      hex_text(can.drives[i].serial_number) +
                      ": a drive was replaced or two are swapped; check the wiring, then can.drives[" +
                      std::to_string(i) + "].serial_number");
        break;
    }
  }
  return out;
}

}  // namespace cdpr
