#include "sim/plots.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#ifndef CDPR_SOURCE_DIR
#define CDPR_SOURCE_DIR "."
#endif

namespace cdpr {

namespace {

std::string plot_script() {
  if (const char* dir = std::getenv("CDPR_TOOLS_DIR")) return std::string(dir) + "/plot_run.py";
  return std::string(CDPR_SOURCE_DIR) + "/tools/plot_run.py";
}

std::string python() {
  if (const char* p = std::getenv("CDPR_PYTHON")) return p;
  return std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
}

}  // namespace

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

bool run_plot_script(const std::string& log, const std::string& out_dir, const std::string& metrics_json,
                     const std::string& label, const std::string& extra_args) {
  const std::string cmd = python() + " " + shell_quote(plot_script()) + " " + shell_quote(log) + " --out " +
                          shell_quote(out_dir) + " --metrics " + shell_quote(metrics_json) + " --label " +
                          shell_quote(label) + extra_args;
  std::fflush(stdout);  // the caller's summary first, then the script's list of files
  if (std::system(cmd.c_str()) != 0) {
    std::fprintf(stderr, "plotting failed: %s\n", cmd.c_str());
    return false;
  }
  return true;
}

}  // namespace cdpr
