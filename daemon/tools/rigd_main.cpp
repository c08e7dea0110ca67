// rigd: the calibration daemon. Reads its TOML configuration, listens on the
// control socket, connects to the rig and runs calibrations on request.
#include <spdlog/pattern_formatter.h>
#include <spdlog/spdlog.h>

#include <csignal>
#include <cstdio>
#include <memory>

#include "rig/base/cli_util.h"
#include "rig/daemon/config.h"
#include "rig/daemon/daemon.h"
#include "rig/daemon/version.h"
#include "rig/drivers/turntable_registry.h"

namespace {

// "%*": the sd-daemon(3) prefix <N> with the line's syslog priority, from
// which journald sets PRIORITY (journalctl -p warning).
class SyslogPriorityFlag : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& msg, const std::tm&,
              spdlog::memory_buf_t& dest) override {
    // trace, debug, info, warn, err, critical, off -> debug(7) ... crit(2).
    static constexpr char kSyslogLevel[] = {'7', '7', '6', '4', '3', '2', '6'};
    const char prefix[] = {'<', kSyslogLevel[msg.level], '>'};
    dest.append(prefix, prefix + sizeof prefix);
  }
  std::unique_ptr<custom_flag_formatter> clone() const override {
    return std::make_unique<SyslogPriorityFlag>();
  }
};

}  // namespace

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
      std::printf("%s: configuration is valid (turntable %s)\n", config.c_str(), turntable.c_str());
      return rig::kExitOk;
    }
    spdlog::set_level(spdlog::level::from_str(cfg.log_level));
    // journald adds its own timestamps and takes the priority from <N>.
    if (std::getenv("JOURNAL_STREAM")) {
      auto journal = std::make_unique<spdlog::pattern_formatter>();
      journal->add_flag<SyslogPriorityFlag>('*').set_pattern("%*%v");
      spdlog::set_formatter(std::move(journal));
    } else {
      spdlog::set_pattern("[%H:%M:%S.%e] %l: %v");
    }
    std::signal(SIGPIPE, SIG_IGN);
    spdlog::info("rigd {} starting with {}", rig::daemon::kVersion, config);
    rig::daemon::Daemon d(cfg);
    return d.run();
  });
}
