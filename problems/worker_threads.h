// The number of worker threads a run uses when the user asks for `--threads N`: N itself, or one
// per core for 0 (the default of `uncertainty` and `study`). One rule for every threaded run and
// for the memory checks made before one (apps/uncertainty_command.cc), so that a check counts the
// threads the run will really start.
#pragma once

#include <algorithm>
#include <cstddef>
#include <limits>
#include <thread>

namespace longhaul {

// `requested` if positive; otherwise std::thread::hardware_concurrency(), or 1 where the system
// does not tell (it returns 0 then). A run may start fewer: no more than it has pieces of work.
inline int WorkerThreads(int requested) {
  if (requested > 0) return requested;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

// The threads of a run with `tasks` pieces of work: WorkerThreads(requested), but no more than
// `tasks` (a thread more would have nothing to do), and at least 1.
inline int WorkerThreads(int requested, std::size_t tasks) {
  const std::size_t most =
      std::clamp<std::size_t>(tasks, 1, static_cast<std::size_t>(std::numeric_limits<int>::max()));
  return std::min(WorkerThreads(requested), static_cast<int>(most));
}

}  // namespace longhaul
