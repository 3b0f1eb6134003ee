// The outputs of a command as one transaction (apps/outputs.h).
#include "apps/outputs.h"

#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <stdexcept>
#include <system_error>
#include <utility>

#include "apps/commands.h"
#include "formats/atomic_file.h"
#include "formats/errors.h"

namespace longhaul::apps {
namespace {

namespace fs = std::filesystem;

// The same file by any name: by identity where both exist, by resolved name otherwise.
bool SameFile(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec) && !ec;
  const fs::path ca = fs::weakly_canonical(fs::absolute(a), ec);
  const fs::path cb = fs::weakly_canonical(fs::absolute(b), ec);
  return ca == cb;
}

void CheckWritableFile(const OutputOption& output, const fs::path& destination) {
  std::error_code ec;
  if (fs::is_directory(destination, ec)) {
    throw InputError(output.path, 0, 0, output.option + ": is a folder, not a file");
  }
  const fs::path folder = fs::absolute(destination, ec).parent_path();
  if (!fs::is_directory(folder, ec)) {
    throw InputError(output.path, 0, 0,
                     output.option + ": the folder " + folder.string() + " does not exist");
  }
  if (::access(folder.c_str(), W_OK) != 0) {
    throw InputError(output.path, 0, 0,
                     output.option + ": the folder " + folder.string() + " is not writable");
  }
}

// Moves the contents of `from` into the folder `to` (which exists), merging folders.
void MoveContents(const fs::path& from, const fs::path& to) {
  for (const fs::directory_entry& entry : fs::directory_iterator(from)) {
    const fs::path target = to / entry.path().filename();
    std::error_code ec;
    if (entry.is_directory() && !entry.is_symlink() && fs::is_directory(target, ec) &&
        !fs::is_symlink(target, ec)) {
      MoveContents(entry.path(), target);
      continue;
    }
    fs::rename(entry.path(), target, ec);
    if (ec) throw InputError(target.string(), 0, 0, "cannot write: " + ec.message());
  }
}

}  // namespace

void CheckOutputs(const std::vector<OutputOption>& outputs,
                  const std::vector<std::string>& inputs) {
  std::vector<std::pair<const OutputOption*, fs::path>> checked;
  for (const OutputOption& output : outputs) {
    if (output.path.empty()) continue;
    const fs::path destination = WriteDestination(output.path);
    if (!IsSpecialFile(output.path)) {
      CheckWritableFile(output, destination);
      for (const std::string& input : inputs) {
        if (!input.empty() && SameFile(destination, input)) {
          throw OptionError(output.option + " " + output.path + " is the input " + input +
                            ": writing it would destroy the data it is computed from; write the "
                            "output elsewhere");
        }
      }
      for (const auto& [other, other_destination] : checked) {
        if (SameFile(destination, other_destination)) {
          throw OptionError(output.option + " " + output.path + " is also " + other->option + " " +
                            other->path + "; give each output its own file");
        }
      }
      checked.emplace_back(&output, destination);
    }
    if (OutputTransaction* transaction = OutputTransaction::Current()) {
      transaction->Add(output.path);
    }
  }
}

void RequireFiniteLog(const MeasurementLog& log, const std::string& what) {
  for (const std::string& name : log.names()) {
    const std::vector<double>& values = log.Column(name);
    for (std::size_t row = 0; row < values.size(); ++row) {
      if (std::isfinite(values[row])) continue;
      std::string where = "row " + std::to_string(row + 1);
      if (log.Has("t") && name != "t") {
        where += " (t = " + FormatNumber(log.Column("t")[row]) + " s)";
      }
      throw std::runtime_error(what + ": column '" + name + "' at " + where + " is " +
                               FormatNumber(values[row]) + "; nothing was written");
    }
  }
}

void CommitOutputs() {
  if (OutputTransaction* transaction = OutputTransaction::Current()) transaction->Commit();
}

StagedFolder::StagedFolder(const fs::path& destination) {
  std::error_code ec;
  destination_ = fs::absolute(destination, ec).lexically_normal();
  if (destination_.filename().empty()) destination_ = destination_.parent_path();
  if (fs::exists(destination_, ec) && !fs::is_directory(destination_, ec)) {
    throw InputError(destination.string(), 0, 0, "--out: exists and is not a folder");
  }
  const fs::path parent = destination_.parent_path();
  if (!fs::is_directory(parent, ec)) {
    throw InputError(destination.string(), 0, 0,
                     "--out: the folder " + parent.string() + " does not exist");
  }
  std::string name =
      (parent / ("." + destination_.filename().string() + ".staging-XXXXXX")).string();
  if (::mkdtemp(name.data()) == nullptr) {
    throw InputError(destination.string(), 0, 0,
                     "--out: cannot create a folder in " + parent.string() + " (is it writable?)");
  }
  staging_ = name;
}

StagedFolder::~StagedFolder() {
  if (committed_) return;
  std::error_code ignored;
  fs::remove_all(staging_, ignored);
}

void StagedFolder::Commit() {
  std::error_code ec;
  if (!fs::exists(destination_, ec)) {
    // mkdtemp made the folder 0700; the output folder gets the usual mode (0777 less the umask).
    const mode_t mask = ::umask(0);
    ::umask(mask);
    fs::permissions(staging_, fs::perms::all & ~static_cast<fs::perms>(mask), ec);
    fs::rename(staging_, destination_, ec);
    if (!ec) {
      committed_ = true;
      return;
    }
  }
  MoveContents(staging_, destination_);
  fs::remove_all(staging_, ec);
  committed_ = true;
}

ScratchFolder::ScratchFolder(const std::string& prefix) {
  std::error_code ec;
  fs::path base = fs::temp_directory_path(ec);
  if (ec) base = "/tmp";
  std::string name = (base / (prefix + "XXXXXX")).string();
  if (::mkdtemp(name.data()) == nullptr) {
    throw std::runtime_error("cannot create a scratch folder in " + base.string() +
                             " (set TMPDIR to a writable folder)");
  }
  path_ = name;
}

ScratchFolder::~ScratchFolder() {
  std::error_code ignored;
  fs::remove_all(path_, ignored);
}

}  // namespace longhaul::apps
