#include "app/signals.hpp"

#include <csignal>

#include <signal.h>  // sigaction

namespace cdpr::winchctl {

std::atomic<bool> g_stop{false};
std::atomic<bool> g_abort{false};
std::atomic<int> g_signals{0};
std::atomic<int> g_first_signal{0};
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<int>::is_always_lock_free);

namespace {
extern "C" void on_signal(int sig) {
  int none = 0;
  (void)g_first_signal.compare_exchange_strong(none, sig);
  if (g_signals.fetch_add(1) > 0) g_abort.store(true);
  g_stop.store(true);
}
}  // namespace

void install_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  (void)sigaction(SIGINT, &sa, nullptr);
  (void)sigaction(SIGTERM, &sa, nullptr);
  struct sigaction hup {};
  if (sigaction(SIGHUP, nullptr, &hup) == 0 && hup.sa_handler != SIG_IGN) (void)sigaction(SIGHUP, &sa, nullptr);
  struct sigaction ign {};
  ign.sa_handler = SIG_IGN;
  sigemptyset(&ign.sa_mask);
  (void)sigaction(SIGPIPE, &ign, nullptr);
}

const char* signal_name(int sig) {
  switch (sig) {
    case SIGINT: return "SIGINT";
    case SIGTERM: return "SIGTERM";
    case SIGHUP: return "SIGHUP";
    default: return "none";
  }
}

int interrupted_exit_code() { return 128 + g_first_signal.load(); }

void add_signal_json(nlohmann::json& j, bool interrupted) {
  const int sig = g_first_signal.load();
  j["stop_signal"] = sig == 0 ? nlohmann::json(nullptr) : nlohmann::json(signal_name(sig));
  j["signals"] = g_signals.load();
  j["interrupted"] = interrupted;
}

}  // namespace cdpr::winchctl
