#include "formats/atomic_file.h"

#include <unistd.h>

#include <fstream>
#include <sstream>
#include <system_error>

#include "formats/errors.h"

namespace longhaul {

void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& write) {
  namespace fs = std::filesystem;
  const fs::path folder = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    throw InputError(path.string(), 0, 0,
                     "cannot write: folder '" + folder.string() + "' does not exist");
  }
  const fs::path temporary =
      folder / ("." + path.filename().string() + ".tmp." + std::to_string(::getpid()));
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) {
      throw InputError(path.string(), 0, 0,
                       "cannot write: cannot create a file in '" + folder.string() + "'");
    }
    try {
      write(out);
    } catch (...) {
      out.close();
      fs::remove(temporary, ec);
      throw;
    }
    out.flush();
    if (!out) {
      out.close();
      fs::remove(temporary, ec);
      throw InputError(path.string(), 0, 0, "cannot write: the write failed (disk full?)");
    }
  }
  fs::rename(temporary, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw InputError(path.string(), 0, 0, "cannot write: " + ec.message());
  }
}

std::string ReadWholeFile(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw InputError(path.string(), 0, 0, "is a folder, not a file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string(), 0, 0, "cannot open the file (does it exist?)");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace longhaul
