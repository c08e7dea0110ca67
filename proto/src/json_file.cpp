#include "rig/proto/json_file.h"

#include <ctime>
#include <fstream>

#include "rig/proto/atomic_file.h"

namespace rig {

namespace fs = std::filesystem;

std::string utc_now_iso() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return b;
}

void write_json_atomic(const fs::path& file, const nlohmann::json& j) {
  write_file_atomic(file, j.dump(2) + "\n");
}

nlohmann::json read_json_file(const fs::path& file) {
  std::ifstream in(file);
  if (!in) return nullptr;
  return nlohmann::json::parse(in, nullptr, false);
}

}  // namespace rig
