// Whole-or-nothing file writes; see atomic_file.h.
#include "rig/proto/atomic_file.h"

#include <fstream>
#include <system_error>

#include "rig/base/input_error.h"

namespace rig {

namespace fs = std::filesystem;

void write_file_atomic(const fs::path& file, std::string_view text) {
  std::error_code ec;
  const fs::file_status st = fs::status(file, ec);
  const bool special = fs::exists(st) && !fs::is_regular_file(st) && !fs::is_directory(st);
  const fs::path out_path = special ? file : fs::path(file.string() + ".tmp");
  {
    std::ofstream out(out_path, std::ios::binary);
    if (!out)
      throw InputError(file.string() +
                       ": cannot write (check the directory exists and is writable)");
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();  // the write happens here: a full disk fails it
    if (!out) {
      if (!special) fs::remove(out_path, ec);
      throw InputError(file.string() + ": cannot write (disk full or read-only?)");
    }
  }
  if (special) return;
  fs::rename(out_path, file, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(out_path, ignored);
    throw InputError(file.string() + ": cannot rename into place (" + ec.message() + ")");
  }
}

}  // namespace rig
