// rigd: the calibration daemon. Reads its TOML configuration, listens on the
// control socket, connects to the rig and runs calibrations on request.
#include <spdlog/spdlog.h>

#include <sys/stat.h>

#include <csignal>
#include <cstdio>
#include <memory>

#include "rig/base/cli_util.h"
#include "rig/daemon/config.h"
#include "rig/daemon/daemon.h"
#include "rig/daemon/journal_log.h"
#include "rig/daemon/version.h"
#include "rig/drivers/turntable_registry.h"

int main(int argc, char** argv) {
  CLI::App app{"rigd: the calibration daemon (systemd service rigd.service)", "rigd"};
  std::string config = rig::daemon::kDefaultConfigPath;
  bool check = false;
  app.add_option("-c,--config", config, "configuration file (TOML)")->capture_default_str();
  app.add_flag("--check", check, "check the configuration and exit");
  app.set_version_flag("--version", rig::daemon::kVersion);
  return rig::run_tool(app, argc, argv, [&] {
    const auto cfg = rig::daemon::load_config(config);
    if (check) {
      // The driver registry, as rigd's connector will open it.
      const std::string turntable = rig::drivers::check_turntable_spec(cfg.turntable);
      for (const auto& w : cfg.warnings) std::fprintf(stderr, "rigd: warning: %s\n", w.c_str());
      std::string methods;
      for (const auto& m : cfg.calibration_methods) methods += (methods.empty() ? "" : ", ") + m;
      std::printf(
          "%s: configuration is valid (turntable %s; end-of-run calibration %s, terms %s)\n",
          config.c_str(), turntable.c_str(), methods.c_str(), cfg.calibration_terms.str().c_str());
      return rig::kExitOk;
    }
    spdlog::set_level(spdlog::level::from_str(cfg.log_level));
    // Under systemd: journald's native protocol (priorities, RUN_ID=, STEP=;
    // journald adds the timestamps; stderr with <N> prefixes where the
    // socket does not take a line). Elsewhere: timestamped lines on stderr.
    if (std::getenv("JOURNAL_STREAM")) {
      auto logger =
          std::make_shared<spdlog::logger>("rigd", rig::daemon::make_journal_sink("rigd"));
      logger->set_level(spdlog::get_level());
      spdlog::set_default_logger(logger);
    } else {
      spdlog::set_pattern("[%H:%M:%S.%e] %l: %v");
    }
    std::signal(SIGPIPE, SIG_IGN);
    // Everything rigd writes: directories 0750, files 0640 (group rigd
    // reads the runs, only rigd writes or deletes them), however started.
    ::umask(0027);
    spdlog::info("rigd {} starting with {}", rig::daemon::kVersion, config);
    for (const auto& w : cfg.warnings) spdlog::warn("{}", w);
    rig::daemon::Daemon d(cfg);
    return d.run();
  });
}
