#include "formats/atomic_file.h"

#include <unistd.h>

#include <fstream>
#include <sstream>
#include <system_error>
#include <utility>

#include "formats/errors.h"

namespace longhaul {
namespace {

namespace fs = std::filesystem;

OutputTransaction* current_transaction = nullptr;
std::mutex current_mutex;

fs::path Normal(const fs::path& path) {
  std::error_code ec;
  const fs::path absolute = fs::absolute(path, ec);
  return (ec ? path : absolute).lexically_normal();
}

// Writes `content` to a device or FIFO in place; InputError naming `path` on failure.
void WriteInPlace(const fs::path& path, const fs::path& destination, const std::string& content) {
  std::ofstream out(destination, std::ios::binary);
  if (!out) throw InputError(path.string(), 0, 0, "cannot write: cannot open it for writing");
  out << content;
  out.flush();
  if (!out) throw InputError(path.string(), 0, 0, "cannot write: the write failed (disk full?)");
}

}  // namespace

fs::path WriteDestination(const fs::path& path) {
  fs::path destination = path;
  std::error_code ec;
  // 40 links, as the kernel's limit (ELOOP): a longer chain is a loop.
  for (int links = 0; links < 40 && fs::is_symlink(destination, ec); ++links) {
    const fs::path target = fs::read_symlink(destination, ec);
    if (ec) break;
    destination = target.is_absolute() ? target : destination.parent_path() / target;
  }
  return destination;
}

bool IsSpecialFile(const fs::path& path) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  return !ec && fs::exists(status) && !fs::is_regular_file(status) && !fs::is_directory(status);
}

void WriteFileAtomically(const fs::path& path, const std::function<void(std::ostream&)>& write) {
  OutputTransaction* transaction = OutputTransaction::Current();
  const bool deferred = transaction != nullptr && transaction->Holds(path);
  // A device or FIFO, also through links (/dev/stdout -> /proc/self/fd/1 -> pipe:[...], whose
  // last link names no file: stat() follows it, the chain of names does not).
  if (IsSpecialFile(path)) {
    std::ostringstream content;
    write(content);
    if (deferred) {
      transaction->KeepDeviceContent(path, content.str());
    } else {
      WriteInPlace(path, path, content.str());
    }
    return;
  }
  const fs::path destination = WriteDestination(path);
  const fs::path folder = destination.has_parent_path() ? destination.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    throw InputError(path.string(), 0, 0,
                     "cannot write: folder '" + folder.string() + "' does not exist");
  }
  const fs::path temporary =
      folder / ("." + destination.filename().string() + ".tmp." + std::to_string(::getpid()));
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
  if (deferred) {
    transaction->KeepTemporary(temporary, destination);
    return;
  }
  fs::rename(temporary, destination, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw InputError(path.string(), 0, 0, "cannot write: " + ec.message());
  }
}

OutputTransaction::OutputTransaction() {
  const std::lock_guard<std::mutex> lock(current_mutex);
  previous_ = current_transaction;
  current_transaction = this;
}

OutputTransaction::~OutputTransaction() {
  {
    const std::lock_guard<std::mutex> lock(current_mutex);
    current_transaction = previous_;
  }
  std::error_code ignored;
  for (const Pending& pending : pending_) {
    if (!pending.temporary.empty()) fs::remove(pending.temporary, ignored);
  }
}

OutputTransaction* OutputTransaction::Current() {
  const std::lock_guard<std::mutex> lock(current_mutex);
  return current_transaction;
}

void OutputTransaction::Add(const fs::path& path) {
  const std::lock_guard<std::mutex> lock(mutex_);
  paths_.push_back(Normal(path));
}

bool OutputTransaction::Holds(const fs::path& path) const {
  const fs::path normal = Normal(path);
  const std::lock_guard<std::mutex> lock(mutex_);
  for (const fs::path& held : paths_) {
    if (held == normal) return true;
  }
  return false;
}

void OutputTransaction::KeepTemporary(const fs::path& temporary, const fs::path& destination) {
  KeepDeviceContent(destination, {});
  const std::lock_guard<std::mutex> lock(mutex_);
  pending_.back().temporary = temporary;
}

void OutputTransaction::KeepDeviceContent(const fs::path& destination, std::string content) {
  const std::lock_guard<std::mutex> lock(mutex_);
  // A second write to the same destination replaces the first (its temporary was overwritten).
  std::erase_if(pending_, [&](const Pending& p) { return p.destination == destination; });
  pending_.push_back({fs::path(), destination, std::move(content)});
}

void OutputTransaction::Commit() {
  const std::lock_guard<std::mutex> lock(mutex_);
  while (!pending_.empty()) {
    Pending pending = std::move(pending_.front());
    pending_.erase(pending_.begin());
    if (pending.temporary.empty()) {
      WriteInPlace(pending.destination, pending.destination, pending.content);
      continue;
    }
    std::error_code ec;
    fs::rename(pending.temporary, pending.destination, ec);
    if (ec) {
      std::error_code ignored;
      fs::remove(pending.temporary, ignored);
      throw InputError(pending.destination.string(), 0, 0, "cannot write: " + ec.message());
    }
  }
}

std::string ReadWholeFile(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    throw InputError(path.string(), 0, 0, "is a folder, not a file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string(), 0, 0, "cannot open the file (does it exist?)");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace longhaul
