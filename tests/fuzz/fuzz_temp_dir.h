// A per-process scratch directory for harnesses whose parser reads files:
// in $TMPDIR when set (run_all.sh points it into its work folder, so what a
// crashed run leaves is removed with it), else /dev/shm or /tmp; removed at
// a normal exit.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string_view>
#include <system_error>

namespace rig::fuzz {

inline const std::filesystem::path& temp_dir() {
  struct Dir {
    std::filesystem::path path;
    Dir() {
      std::error_code ec;
      const char* env = std::getenv("TMPDIR");
      std::string base = env && *env                                     ? env
                         : std::filesystem::is_directory("/dev/shm", ec) ? "/dev/shm"
                                                                         : "/tmp";
      std::string tmpl = base + "/rig-fuzz-XXXXXX";
      if (!::mkdtemp(tmpl.data())) std::abort();
      path = tmpl;
    }
    ~Dir() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  };
  static const Dir d;
  return d.path;
}

/// Writes `text` to `file` (replacing it).
inline void write_file(const std::filesystem::path& file, std::string_view text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  if (!out) std::abort();
}

}  // namespace rig::fuzz
