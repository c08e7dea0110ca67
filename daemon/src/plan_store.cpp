#include "rig/daemon/plan_store.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "rig/proto/run_format.h"

namespace rig::daemon {

namespace {
constexpr std::size_t kMaxPlanName = 64;

/// Closes the descriptor on every path.
struct Fd {
  int fd;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};
}  // namespace

std::string plan_name_problem(const std::string& name) {
  if (name.empty()) return "is empty";
  if (name.size() > kMaxPlanName)
    return "is longer than " + std::to_string(kMaxPlanName) + " characters";
  if (name.find("..") != std::string::npos) return "contains \"..\"";
  if (name.front() == '.') return "starts with '.'";
  for (const char ch : name) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                    (ch >= '0' && ch <= '9') || ch == '_' || ch == '-' || ch == '.';
    if (!ok) return "is not a file name (use letters, digits, '_', '-' and '.'; no paths)";
  }
  return "";
}

Plan load_plan(const std::filesystem::path& dir, const std::string& name, std::size_t max_bytes) {
  if (name == kBuiltinPlan) return equal_interval_plan();
  const std::string who = "plan \"" + name + "\"";
  const auto fail = [&](const std::string& why) -> Plan { throw InputError(who + ": " + why); };
  if (const std::string p = plan_name_problem(name); !p.empty())
    return fail(p + "; give \"" + std::string(kBuiltinPlan) +
                "\" or the name of a plan file in the plan directory ([plan] dir)");
  const std::string file_name = name.ends_with(".toml") ? name : name + ".toml";
  const std::filesystem::path file = dir / file_name;
  // O_NONBLOCK: a FIFO or device is not waited on (it is refused below).
  Fd f{::open(file.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC | O_NOCTTY)};
  if (f.fd < 0) {
    const int e = errno;
    if (e == ENOENT) return fail("no file " + file_name + " in the plan directory " + dir.string());
    if (e == ELOOP)
      return fail(file.string() +
                  " is a symbolic link; plan files must be regular files in the plan directory");
    return fail(file.string() + " cannot be opened (" + std::strerror(e) + ")");
  }
  struct stat st {};
  if (::fstat(f.fd, &st) != 0 || !S_ISREG(st.st_mode))
    return fail(file.string() + " is not a regular file");
  if (static_cast<std::size_t>(st.st_size) > max_bytes)
    return fail(file.string() + " is " + std::to_string(st.st_size) +
                " bytes; plan files are limited to " + std::to_string(max_bytes) + " bytes");
  std::string text;
  text.resize(max_bytes + 1);
  std::size_t got = 0;
  while (got < text.size()) {
    const ssize_t n = ::read(f.fd, text.data() + got, text.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return fail(file.string() + " cannot be read (" + std::strerror(errno) + ")");
    if (n == 0) break;
    got += static_cast<std::size_t>(n);
  }
  if (got > max_bytes)
    return fail(file.string() + " grew past " + std::to_string(max_bytes) + " bytes while read");
  text.resize(got);
  return parse_plan_text(text, who);
}

}  // namespace rig::daemon
