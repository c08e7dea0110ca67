// rigd's logging: repeated lines bounded (LogLimit) and the journal sink's
// native-protocol datagrams (priority, identifier, RUN_ID=, STEP=).
#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <sstream>

#include "daemon_test_util.h"
#include "rig/daemon/journal_log.h"
#include "rig/daemon/log_limit.h"

namespace rig::daemon {
namespace {

using namespace std::chrono_literals;

/// Routes spdlog's default logger into a string for the test's lifetime.
struct CapturedLog {
  std::ostringstream out;
  std::shared_ptr<spdlog::logger> before = spdlog::default_logger();
  CapturedLog() {
    auto l = std::make_shared<spdlog::logger>(
        "test", std::make_shared<spdlog::sinks::ostream_sink_mt>(out));
    l->set_pattern("%l %v");
    spdlog::set_default_logger(l);
  }
  ~CapturedLog() { spdlog::set_default_logger(before); }
};

// GIVEN a line repeated every 5 ms for 1 s (a poll period re-evaluated
//       every control cycle) through a LogLimit of 10 s
// WHEN the interval passes and the line comes once more
// THEN one line went out first, then one saying how many were held back
TEST(LogLimit, RepeatsAreHeldBackAndCounted) {
  CapturedLog log;
  LogLimit limit(10s);
  const auto t0 = LogLimit::Clock::now();
  int out = 0;
  for (int i = 0; i < 200; ++i)
    out += limit.log(spdlog::level::info, "turntable: polling every 250 us", t0 + i * 5ms);
  EXPECT_EQ(out, 1);
  EXPECT_EQ(limit.held_back(), 199u);
  EXPECT_FALSE(limit.due(t0 + 9s));
  EXPECT_TRUE(limit.due(t0 + 10s));
  EXPECT_TRUE(limit.log(spdlog::level::warn, "turntable: polling every 300 us", t0 + 10s));
  EXPECT_EQ(limit.held_back(), 0u);
  EXPECT_EQ(log.out.str(),
            "info turntable: polling every 250 us\n"
            "warning turntable: polling every 300 us (199 similar lines held back since the "
            "last)\n");
}

/// A datagram socket standing in for journald's.
struct FakeJournal {
  std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("rigd-journal-" + std::to_string(::getpid()));
  int fd = -1;
  FakeJournal() {
    std::filesystem::remove(path);
    fd = test::bind_datagram_socket(path, 2s);
  }
  ~FakeJournal() {
    ::close(fd);
    std::filesystem::remove(path);
  }
  std::string next() {
    char b[65536];
    const ssize_t n = ::recv(fd, b, sizeof b, 0);
    return n > 0 ? std::string(b, static_cast<size_t>(n)) : "";
  }
};

// GIVEN the journal sink on a socket
// WHEN a warning is logged outside a run, a line during run R step 3, and a
//      line with a newline
// THEN each is one datagram with PRIORITY (4 for a warning), the identifier,
//      RUN_ID and STEP only during the run, the newline in the binary form
TEST(JournalSink, FieldsPriorityAndRunOfEachLine) {
  FakeJournal j;
  spdlog::logger l("t", make_journal_sink("rigd", j.path.string()));
  l.warn("rig not ready: {}", "imu silent");
  EXPECT_EQ(j.next(), "PRIORITY=4\nSYSLOG_IDENTIFIER=rigd\nMESSAGE=rig not ready: imu silent\n");
  set_log_run("20261216T060000Z", 3);
  l.info("run step done");
  EXPECT_EQ(j.next(),
            "PRIORITY=6\nSYSLOG_IDENTIFIER=rigd\nRUN_ID=20261216T060000Z\nSTEP=3\n"
            "MESSAGE=run step done\n");
  set_log_run("", 0);
  l.error("a\nb");
  EXPECT_EQ(j.next(), std::string("PRIORITY=3\nSYSLOG_IDENTIFIER=rigd\nMESSAGE\n") +
                          std::string("\x03\0\0\0\0\0\0\0", 8) + "a\nb\n");
}

}  // namespace
}  // namespace rig::daemon
