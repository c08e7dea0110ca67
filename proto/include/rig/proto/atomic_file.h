// Writing an output file whole or not at all: a temporary beside it, then
// a rename over it, so a reader never sees half a file and a full disk
// leaves the old one. A target that exists and is not a regular file (a
// device such as /dev/null, a FIFO) is written directly: renaming over it
// would replace the device with a file.
#pragma once

#include <filesystem>
#include <string_view>

namespace rig {

/// Writes `text` to `file` as above; throws InputError naming the file and
/// the fix when it cannot be opened, written (disk full) or renamed.
void write_file_atomic(const std::filesystem::path& file, std::string_view text);

}  // namespace rig
