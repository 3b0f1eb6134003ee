// A command's outputs as one transaction (issue 25): every output path is checked before the
// computation starts, all are written beside their destination and renamed at the end, and a
// command that fails writes none of them.
//
// main() opens one OutputTransaction (formats/atomic_file.h) around the command and commits it
// when the command returns; a command names its outputs and inputs in one CheckOutputs call at its
// start. A command whose outputs are a folder of files (demo) writes them into a StagedFolder.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "formats/measurement_log.h"

namespace longhaul::apps {

struct OutputOption {
  std::string option;  // e.g. "--out"
  std::string path;    // empty: not given (skipped)
};

// Checks every given output before any computation, and registers it with the current
// OutputTransaction (so that it is renamed into place only when the command succeeds):
// - InputError (exit 1): its folder does not exist or is not writable, or it is a folder;
// - OptionError (exit 2): it is one of `inputs` (the same file, by any name or link: writing it
//   would destroy the data it is computed from) or another output.
// A symbolic link is written through (its target's folder is checked); a device or FIFO is
// written in place and may be named by several outputs.
void CheckOutputs(const std::vector<OutputOption>& outputs, const std::vector<std::string>& inputs);

// Renames the outputs written so far into place now, for a command that keeps its summary when
// it then fails (solve-window, compare, fit-driver: the summary says why).
void CommitOutputs();

// Throws std::runtime_error (exit 1: a failed computation) naming the first value of `log` that
// is not finite: "WHAT: column 'p' at row 12 (t = 1.1 s) is inf; nothing was written". A log
// the program writes must read back (the readers refuse non-finite numbers).
void RequireFiniteLog(const MeasurementLog& log, const std::string& what);

// A folder of outputs written as one (`demo --out DIR`). The work goes into a fresh folder beside
// DIR (mkdtemp: made by this process, mode 0700, a name no one else can take); Commit() moves its
// contents into DIR (made if missing; files of the same name replaced, others kept). Destroyed
// without Commit() it removes the staging folder, which holds only what the command wrote, and
// DIR stays as it was. Throws InputError where DIR is a file or its parent folder is missing.
class StagedFolder {
 public:
  explicit StagedFolder(const std::filesystem::path& destination);
  ~StagedFolder();
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;

  const std::filesystem::path& path() const { return staging_; }  // where to write
  void Commit();

 private:
  std::filesystem::path destination_;
  std::filesystem::path staging_;
  bool committed_ = false;
};

// A private scratch folder in the system's temporary folder ($TMPDIR or /tmp), made by mkdtemp
// (a new name, mode 0700: a folder or link someone made beforehand is never used), removed with
// everything in it when destroyed (all of it written by this process's work; links inside are
// removed, never followed).
class ScratchFolder {
 public:
  explicit ScratchFolder(const std::string& prefix);  // e.g. "longhaul-study-"
  ~ScratchFolder();
  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;

  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace longhaul::apps
