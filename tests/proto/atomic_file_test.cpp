// write_file_atomic (rig/proto/atomic_file.h): whole files by rename, and
// a device or FIFO written in place, never replaced.
#include "rig/proto/atomic_file.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "rig/base/input_error.h"

namespace fs = std::filesystem;

namespace {
fs::path temp_dir(const char* name) {
  std::string tmpl = (fs::temp_directory_path() / (std::string(name) + "-XXXXXX")).string();
  return fs::path(mkdtemp(tmpl.data()));
}
std::string read_all(const fs::path& f) {
  std::ifstream in(f);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
}  // namespace

// GIVEN a regular file THEN it is replaced whole and no temporary is left
TEST(AtomicFile, ReplacesARegularFileWhole) {
  const fs::path dir = temp_dir("atomic");
  const fs::path f = dir / "out.json";
  std::ofstream(f) << "old";
  rig::write_file_atomic(f, "new text\n");
  EXPECT_EQ(read_all(f), "new text\n");
  EXPECT_FALSE(fs::exists(dir / "out.json.tmp"));
  fs::remove_all(dir);
}

// GIVEN a FIFO as the target (like -o /dev/null or /dev/stdout)
// THEN the text goes through it and it stays a FIFO (renaming a temporary
//      over /dev/null made it a regular file, which broke every program
//      writing to /dev/null afterwards)
TEST(AtomicFile, WritesADeviceOrFifoInPlace) {
  const fs::path dir = temp_dir("atomic-fifo");
  const fs::path fifo = dir / "pipe";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  std::string got;
  std::thread reader([&] { got = read_all(fifo); });
  rig::write_file_atomic(fifo, "through the pipe\n");
  reader.join();
  EXPECT_EQ(got, "through the pipe\n");
  EXPECT_TRUE(fs::is_fifo(fifo));
  EXPECT_FALSE(fs::exists(dir / "pipe.tmp"));
  fs::remove_all(dir);
}

// GIVEN a directory that does not exist THEN InputError naming the file
TEST(AtomicFile, AMissingDirectoryIsAnInputErrorNamingTheFile) {
  const fs::path f = fs::temp_directory_path() / "no-such-dir-rig-atomic" / "x.json";
  try {
    rig::write_file_atomic(f, "x");
    FAIL() << "no error";
  } catch (const rig::InputError& e) {
    EXPECT_NE(std::string(e.what()).find(f.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("check the directory exists"), std::string::npos);
  }
}
