// winchctl's signals: SIGINT, SIGTERM, SIGHUP (docs/firmware.md, "Signals and
// exit paths"). The first asks for the firmware's normal stop (request_stop():
// TRACKING -> HOLDING -> LANDING -> STOPPED); a second sets g_abort, which
// ends a --sim run after its current period (no load to drop there) and is
// only reported on a rig. The handler touches lock-free atomics only
// (async-signal-safe).
#pragma once

#include <atomic>

#include <nlohmann/json.hpp>

namespace cdpr::winchctl {

extern std::atomic<bool> g_stop;
extern std::atomic<bool> g_abort;
extern std::atomic<int> g_signals;       // signals received
extern std::atomic<int> g_first_signal;  // its number, 0: none

// From the start of main, for every mode. SIGHUP (the terminal or the ssh
// session went away) stops like SIGINT unless it was ignored at start (nohup).
// SIGPIPE is ignored: a closed stdout (`winchctl | tee` after Ctrl-C) makes
// writes fail instead of killing the process in the middle of its stop.
void install_signal_handlers();

[[nodiscard]] const char* signal_name(int sig);

// The exit status of a run that a signal cut short: as a shell reports a
// process killed by that signal (130 for SIGINT, 143 for SIGTERM).
[[nodiscard]] int interrupted_exit_code();

// Metrics: which signal stopped the run, how many arrived, and whether the
// run ended before its stop path did.
void add_signal_json(nlohmann::json& j, bool interrupted);

}  // namespace cdpr::winchctl
