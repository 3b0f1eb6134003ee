// The study under MPI (built in when OpenMPI is found; see apps/CMakeLists.txt). Without MPI the
// size is 1, every process is the root and RunStudyMpi is never called.
//
// Dynamic scheduling: every rank, rank 0 included, takes the next run number from a counter on
// rank 0 (MPI_Fetch_and_op on a one-sided window), so a rank that finishes takes the next run;
// at the end every rank sends its scores to rank 0, which stores them by run number and alone
// writes the results. runs.csv is therefore the one-process run's, times aside.
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <vector>

#include "estimation/study.h"

namespace longhaul::apps {

// MPI is initialized on the first call (MPI_Init_thread; finalized at exit).
int StudyMpiSize();
bool StudyMpiIsRoot();
// On every rank; returns all scores on rank 0 (an empty vector elsewhere). `progress` is called
// on rank 0 only, as the scores arrive... here, as rank 0's own runs finish, with the global count
// of runs taken.
std::vector<RunScore> RunStudyMpi(
    const StudySpec& spec, const std::filesystem::path& scratch,
    const std::function<void(std::size_t, std::size_t, const RunScore&)>& progress);

}  // namespace longhaul::apps
