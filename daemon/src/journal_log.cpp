#include "rig/daemon/journal_log.h"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <spdlog/sinks/base_sink.h>
#include <cstring>
#include <mutex>

namespace rig::daemon {

namespace {

std::mutex run_m;
std::string run_id;
int run_step = 0;

/// One field of a native-protocol datagram: KEY=value\n, or for a value
/// with a newline KEY\n, its length (64-bit little endian), value, \n.
void add_field(std::string& out, const char* key, std::string_view value) {
  out += key;
  if (value.find('\n') == std::string_view::npos) {
    out += '=';
    out += value;
  } else {
    out += '\n';
    uint64_t n = value.size();
    for (int i = 0; i < 8; ++i) out += static_cast<char>((n >> (8 * i)) & 0xff);
    out += value;
  }
  out += '\n';
}

class JournalSink final : public spdlog::sinks::base_sink<std::mutex> {
 public:
  JournalSink(std::string identifier, const std::string& socket)
      : identifier_(std::move(identifier)) {
    if (socket.size() >= sizeof addr_.sun_path) return;
    addr_.sun_family = AF_UNIX;
    std::memcpy(addr_.sun_path, socket.data(), socket.size());
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  }
  ~JournalSink() override {
    if (fd_ >= 0) ::close(fd_);
  }

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    const std::string_view text(msg.payload.data(), msg.payload.size());
    const int prio = syslog_priority(msg.level);
    if (fd_ >= 0) {
      dgram_.clear();
      add_field(dgram_, "PRIORITY", std::string(1, static_cast<char>('0' + prio)));
      add_field(dgram_, "SYSLOG_IDENTIFIER", identifier_);
      {
        std::lock_guard lk(run_m);
        if (!run_id.empty()) {
          add_field(dgram_, "RUN_ID", run_id);
          add_field(dgram_, "STEP", std::to_string(run_step));
        }
      }
      add_field(dgram_, "MESSAGE", text);
      if (::sendto(fd_, dgram_.data(), dgram_.size(), MSG_NOSIGNAL,
                   reinterpret_cast<const sockaddr*>(&addr_),
                   sizeof addr_) == static_cast<ssize_t>(dgram_.size()))
        return;
    }
    std::string line = {'<', static_cast<char>('0' + prio), '>'};
    line.append(text);
    line += '\n';
    [[maybe_unused]] const ssize_t n = ::write(STDERR_FILENO, line.data(), line.size());
  }
  void flush_() override {}

 private:
  std::string identifier_;
  sockaddr_un addr_{};
  int fd_ = -1;
  std::string dgram_;
};

}  // namespace

int syslog_priority(spdlog::level::level_enum level) {
  switch (level) {
    case spdlog::level::trace:
    case spdlog::level::debug:
      return 7;
    case spdlog::level::warn:
      return 4;
    case spdlog::level::err:
      return 3;
    case spdlog::level::critical:
      return 2;
    default:
      return 6;
  }
}

void set_log_run(const std::string& id, int step) {
  std::lock_guard lk(run_m);
  run_id = id;
  run_step = step;
}

std::shared_ptr<spdlog::sinks::sink> make_journal_sink(const std::string& identifier,
                                                       const std::string& socket) {
  return std::make_shared<JournalSink>(identifier, socket);
}

}  // namespace rig::daemon
