// rigd's log lines to journald with their priority and, while a run is
// recorded or solved, the fields RUN_ID= and STEP= (`journalctl -u rigd
// RUN_ID=...`): the native journal protocol, one datagram per line to
// /run/systemd/journal/socket (systemd-journald.service(8), "Native
// protocol"; no libsystemd). A line the socket does not take (it is not
// there, the line is too big) goes to stderr with the sd-daemon(3) prefix
// <N>, from which journald reads the priority of a stream line.
#pragma once

#include <spdlog/sinks/sink.h>

#include <memory>
#include <string>

namespace rig::daemon {

inline constexpr const char* kJournalSocket = "/run/systemd/journal/socket";

/// The syslog priority of a level: debug(7), info(6), warning(4), err(3), crit(2).
int syslog_priority(spdlog::level::level_enum level);

/// The run the log lines are about from now on (RUN_ID=id, STEP=step);
/// "" = none. Any thread; the sink reads it for every line.
void set_log_run(const std::string& id, int step);

/// A sink sending each line to `socket` (SYSLOG_IDENTIFIER=`identifier`,
/// PRIORITY=, MESSAGE=, RUN_ID=, STEP=), else to stderr as "<N>line".
std::shared_ptr<spdlog::sinks::sink> make_journal_sink(const std::string& identifier,
                                                       const std::string& socket = kJournalSocket);

}  // namespace rig::daemon
