#include "apps/study_mpi.h"

#include <cstdlib>

#ifdef LONGHAUL_WITH_MPI
#define OMPI_SKIP_MPICXX 1
#include <mpi.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#endif

namespace longhaul::apps {

#ifndef LONGHAUL_WITH_MPI

int StudyMpiSize() { return 1; }
bool StudyMpiIsRoot() { return true; }
std::vector<RunScore> RunStudyMpi(
    const StudySpec& spec, const std::filesystem::path& scratch,
    const std::function<void(std::size_t, std::size_t, const RunScore&)>& progress) {
  return RunStudy(spec, 1, scratch, progress);
}

#else

namespace {

int& Provided() {
  static int provided = 0;
  return provided;
}

// MPI_Init, MPI_Comm_rank and MPI_Finalize are called by their PMPI_ names (the same functions):
// Ipopt's sequential MUMPS (libdmumps_seq, libmumps_common_seq) exports stubs under the MPI_
// names, which would otherwise shadow OpenMPI's and make every rank rank 0.
//
// Initialized only when launched by mpirun (OMPI_COMM_WORLD_SIZE set), so that every other use of
// the binary stays free of MPI.
int& Size() {
  static int size = [] {
    if (std::getenv("OMPI_COMM_WORLD_SIZE") == nullptr && std::getenv("PMI_SIZE") == nullptr) {
      return 0;
    }
    // SERIALIZED: rank 0's dispatcher thread makes the MPI calls while its main thread runs
    // (never two at once).
    int provided = 0;
    PMPI_Init_thread(nullptr, nullptr, MPI_THREAD_SERIALIZED, &provided);
    Provided() = provided;
    std::atexit([] { PMPI_Finalize(); });
    int n = 1;
    MPI_Comm_size(MPI_COMM_WORLD, &n);
    return n;
  }();
  return size;
}

int Rank() {
  if (Size() == 0) return 0;
  int rank = 0;
  PMPI_Comm_rank(MPI_COMM_WORLD, &rank);
  return rank;
}

nlohmann::json Numbers(const std::vector<double>& values) {
  nlohmann::json a = nlohmann::json::array();
  for (double v : values)
    a.push_back(std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr));
  return a;
}
double FromJson(const nlohmann::json& v) {
  return v.is_null() ? std::numeric_limits<double>::quiet_NaN() : v.get<double>();
}
std::vector<double> FromJsonArray(const nlohmann::json& a) {
  std::vector<double> out;
  for (const auto& v : a) out.push_back(FromJson(v));
  return out;
}

// A score as JSON, every double with its exact bits (JSON's 17 digits round trip).
nlohmann::json ToJson(const RunScore& s) {
  nlohmann::json errors = nlohmann::json::array();
  for (const auto& e : s.trace_error) errors.push_back(Numbers(e));
  return {{"index", s.index},
          {"estimator", s.estimator},
          {"data", s.data},
          {"status", s.status},
          {"message", s.message},
          {"stderr", s.stderr_text},
          {"final_error", Numbers(s.final_error)},
          {"final_std", Numbers(s.final_std)},
          {"mean_error_last_third", Numbers(s.mean_error_last_third)},
          {"rmse_last_third", Numbers(s.rmse_last_third)},
          {"nees_last_third", Numbers({s.nees_last_third})},
          {"coverage_2sigma", Numbers({s.coverage_2sigma})},
          {"within_3sigma", s.within_3sigma},
          {"steps", s.steps},
          {"failed_steps", s.failed_steps},
          {"times", Numbers({s.step_time_median_us, s.step_time_p90_us, s.step_time_max_us,
                             s.total_time_us})},
          {"trace_t", Numbers(s.trace_t)},
          {"trace_error", errors},
          {"trace_nees", Numbers(s.trace_nees)}};
}

RunScore FromJsonScore(const nlohmann::json& j) {
  RunScore s;
  s.index = j["index"].get<std::size_t>();
  s.estimator = j["estimator"];
  s.data = j["data"];
  s.status = j["status"];
  s.message = j["message"];
  s.stderr_text = j["stderr"];
  s.final_error = FromJsonArray(j["final_error"]);
  s.final_std = FromJsonArray(j["final_std"]);
  s.mean_error_last_third = FromJsonArray(j["mean_error_last_third"]);
  s.rmse_last_third = FromJsonArray(j["rmse_last_third"]);
  s.nees_last_third = FromJson(j["nees_last_third"][0]);
  s.coverage_2sigma = FromJson(j["coverage_2sigma"][0]);
  s.within_3sigma = j["within_3sigma"];
  s.steps = j["steps"];
  s.failed_steps = j["failed_steps"];
  const std::vector<double> times = FromJsonArray(j["times"]);
  s.step_time_median_us = times[0];
  s.step_time_p90_us = times[1];
  s.step_time_max_us = times[2];
  s.total_time_us = times[3];
  s.trace_t = FromJsonArray(j["trace_t"]);
  for (const auto& e : j["trace_error"]) s.trace_error.push_back(FromJsonArray(e));
  s.trace_nees = FromJsonArray(j["trace_nees"]);
  return s;
}

}  // namespace

int StudyMpiSize() { return Size() == 0 ? 1 : Size(); }
bool StudyMpiIsRoot() { return Rank() == 0; }

std::vector<RunScore> RunStudyMpi(
    const StudySpec& spec, const std::filesystem::path& scratch,
    const std::function<void(std::size_t, std::size_t, const RunScore&)>& progress) {
  const int rank = Rank();
  const int ranks = StudyMpiSize();
  const std::uint64_t runs = spec.runs();
  nlohmann::json mine = nlohmann::json::array();
  const auto run = [&](std::uint64_t index) {
    const RunScore score = RunOneStudyRun(spec, index, scratch);
    if (rank == 0 && progress) progress(index + 1, runs, score);
    mine.push_back(ToJson(score));
  };
  if (Provided() >= MPI_THREAD_SERIALIZED) {
    // Dynamic scheduling by a dispatcher on rank 0: a thread that answers each worker's request
    // with the next run's index from the counter that rank 0's own loop also takes from. It
    // polls (MPI_Iprobe, then 0.2 ms of sleep), so that it neither spins on a core the runs
    // need nor leaves a worker waiting for rank 0 to finish a run, which a one-sided counter
    // without asynchronous progress did (two ranks ran no faster than one).
    constexpr int kRequest = 1, kReply = 2;
    if (rank == 0) {
      std::atomic<std::uint64_t> next{0};
      std::thread dispatcher([&] {
        int stopped = 0;
        while (stopped < ranks - 1) {
          int flag = 0;
          MPI_Status status;
          MPI_Iprobe(MPI_ANY_SOURCE, kRequest, MPI_COMM_WORLD, &flag, &status);
          if (flag == 0) {
            std::this_thread::sleep_for(std::chrono::microseconds(200));
            continue;
          }
          char request = 0;
          MPI_Recv(&request, 1, MPI_CHAR, status.MPI_SOURCE, kRequest, MPI_COMM_WORLD,
                   MPI_STATUS_IGNORE);
          const std::uint64_t index = next.fetch_add(1);
          MPI_Send(&index, 1, MPI_UINT64_T, status.MPI_SOURCE, kReply, MPI_COMM_WORLD);
          if (index >= runs) ++stopped;
        }
      });
      for (std::uint64_t index = next.fetch_add(1); index < runs; index = next.fetch_add(1)) {
        run(index);
      }
      dispatcher.join();
    } else {
      for (;;) {
        const char request = 1;
        std::uint64_t index = 0;
        MPI_Send(&request, 1, MPI_CHAR, 0, kRequest, MPI_COMM_WORLD);
        MPI_Recv(&index, 1, MPI_UINT64_T, 0, kReply, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        if (index >= runs) break;
        run(index);
      }
    }
  } else {
    // Without thread support: the shared counter of the next run, on rank 0, by one-sided
    // fetch-and-add (as dynamic, but rank 0 answers only between its own runs).
    std::uint64_t counter = 0;
    MPI_Win window;
    MPI_Win_create(rank == 0 ? &counter : nullptr, rank == 0 ? sizeof counter : 0, sizeof counter,
                   MPI_INFO_NULL, MPI_COMM_WORLD, &window);
    const std::uint64_t one = 1;
    for (;;) {
      std::uint64_t index = 0;
      MPI_Win_lock(MPI_LOCK_SHARED, 0, 0, window);
      MPI_Fetch_and_op(&one, &index, MPI_UINT64_T, 0, 0, MPI_SUM, window);
      MPI_Win_unlock(0, window);
      if (index >= runs) break;
      run(index);
    }
    MPI_Win_free(&window);
  }
  // Gather the serialized scores on rank 0.
  // A command's stderr need not be UTF-8: replaced, not thrown on.
  const std::string text = mine.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  int length = static_cast<int>(text.size());
  int size = ranks;
  std::vector<int> lengths(rank == 0 ? size : 0), offsets(rank == 0 ? size : 0);
  MPI_Gather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::string all;
  if (rank == 0) {
    int total = 0;
    for (int r = 0; r < size; ++r) {
      offsets[r] = total;
      total += lengths[r];
    }
    all.resize(static_cast<std::size_t>(total));
  }
  MPI_Gatherv(text.data(), length, MPI_CHAR, all.data(), lengths.data(), offsets.data(), MPI_CHAR,
              0, MPI_COMM_WORLD);
  std::vector<RunScore> scores;
  if (rank != 0) return scores;
  scores.resize(runs);
  for (int r = 0; r < size; ++r) {
    const nlohmann::json part = nlohmann::json::parse(
        all.substr(static_cast<std::size_t>(offsets[r]), static_cast<std::size_t>(lengths[r])));
    for (const auto& j : part) {
      RunScore s = FromJsonScore(j);
      scores[s.index] = std::move(s);
    }
  }
  return scores;
}

#endif

}  // namespace longhaul::apps
