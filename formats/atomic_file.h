// Outputs are written beside their destination and renamed into place, so a failure never leaves
// a partial file under the destination's name.
#pragma once

#include <filesystem>
#include <functional>
#include <ostream>
#include <string>

namespace longhaul {

// Calls write(stream) on a temporary file in the destination's folder, then renames it onto
// `path`. Throws InputError (naming the path) if the folder cannot be written or the stream
// fails; the temporary is removed and an existing file at `path` is left untouched.
void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& write);

// Reads a whole file; throws InputError naming the path if it cannot be opened.
std::string ReadWholeFile(const std::filesystem::path& path);

}  // namespace longhaul
