// Outputs are written beside their destination and renamed into place, so a failure never leaves
// a partial file under the destination's name; an OutputTransaction makes a command's outputs one
// write: all or none.
//
// Destinations that are not regular files: a symbolic link is written through (its final target
// gets the content, written beside the target and renamed; the link stays a link), and a device
// or FIFO (/dev/null, /dev/stdout, a named pipe) is written directly, never replaced by a file.
#pragma once

#include <filesystem>
#include <functional>
#include <mutex>
#include <ostream>
#include <string>
#include <vector>

namespace longhaul {

// Calls write(stream) on a temporary file in the destination's folder, then renames it onto
// `path` (see above for links, devices and FIFOs). Throws InputError (naming the path) if the
// folder cannot be written or the stream fails; the temporary is removed and an existing file at
// `path` is left untouched. Inside an OutputTransaction that holds `path`, the rename (or the
// device's write) waits for the transaction's Commit().
void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& write);

// Where WriteFileAtomically puts the content of `path`: the path itself, or for a symbolic link
// the file at the end of its chain of links (which may not exist yet).
std::filesystem::path WriteDestination(const std::filesystem::path& path);

// True where `path` exists and is neither a regular file nor a folder (a device, FIFO, socket):
// written directly, in place.
bool IsSpecialFile(const std::filesystem::path& path);

// A command's outputs as one write (issue 25). While it is open, every WriteFileAtomically to one
// of the paths Add() registered keeps its temporary beside the destination (a device's content in
// memory); Commit() renames them all into place. Destroyed without Commit() (the command failed),
// it removes every temporary, so a failing command leaves no output, neither partial nor stale
// half of a set. One transaction is current at a time (the innermost one opened).
class OutputTransaction {
 public:
  OutputTransaction();
  ~OutputTransaction();
  OutputTransaction(const OutputTransaction&) = delete;
  OutputTransaction& operator=(const OutputTransaction&) = delete;

  // The open transaction, or nullptr.
  static OutputTransaction* Current();

  // Writes to `path` wait for Commit().
  void Add(const std::filesystem::path& path);
  bool Holds(const std::filesystem::path& path) const;

  // Renames every kept temporary onto its destination (and writes the devices' content), in the
  // order written. Throws InputError naming the first destination that cannot be written.
  void Commit();

  // Used by WriteFileAtomically: a finished temporary for `destination`, or a device's content.
  void KeepTemporary(const std::filesystem::path& temporary,
                     const std::filesystem::path& destination);
  void KeepDeviceContent(const std::filesystem::path& destination, std::string content);

 private:
  struct Pending {
    std::filesystem::path temporary;  // empty: a device, written from `content`
    std::filesystem::path destination;
    std::string content;
  };
  mutable std::mutex mutex_;
  std::vector<std::filesystem::path> paths_;  // absolute, lexically normal
  std::vector<Pending> pending_;
  OutputTransaction* previous_ = nullptr;
};

// Reads a whole file; throws InputError naming the path if it cannot be opened.
std::string ReadWholeFile(const std::filesystem::path& path);

}  // namespace longhaul
