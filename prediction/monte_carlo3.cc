// The Monte Carlo of closed loop #3; see monte_carlo3.h.
#include "prediction/monte_carlo3.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "prediction/counter_normal.h"
#include "prediction/number_text.h"

namespace longhaul::prediction {
namespace {

using internal::NumberText;

using Sums = MonteCarloRowSums;

// What one worker owns: set up before its first sample.
struct Worker {
  Sums sums;
  RoadPlan plan;  // the nominal plan, its slopes overwritten per sample
  Driver3Loop loop;
  InitialState start;
  Prediction out;
  Driver3Trace trace;
  Driver3Integrator integrator;
};

// The first five draws of sample k applied to `nominal`'s truck and `initial` (uncertainty.h);
// the start integrator's deviation K_i·σ_I, as for driver #2.
void ApplyDraws(const Driver3Loop& nominal, const InitialState& initial,
                const UncertaintyDeviations& deviations, std::uint64_t seed, std::uint64_t sample,
                Driver3Loop* loop, InitialState* start) {
  SampleParameters(nominal.truck, initial, deviations, nominal.driver.Ki * deviations.I, seed,
                   sample, &loop->truck, start);
}

MonteCarloResult Fail(MonteCarloResult result, UncertaintyStatus status, std::string message) {
  result.status = status;
  result.message = std::move(message);
  return result;
}

UncertaintyStatus FromPrediction(PredictionStatus s) {
  return s == PredictionStatus::kSpeedBelowFloor ? UncertaintyStatus::kSpeedBelowFloor
         : s == PredictionStatus::kNonFinite     ? UncertaintyStatus::kNonFinite
                                                 : UncertaintyStatus::kInvalidInput;
}

}  // namespace

void SampleDriver3Loop(const Driver3Loop& loop, const InitialState& initial,
                       const UncertaintyDeviations& deviations, std::uint64_t seed,
                       std::uint64_t sample, Driver3Loop* sample_loop,
                       InitialState* sample_initial) {
  *sample_loop = loop;
  ApplyDraws(loop, initial, deviations, seed, sample, sample_loop, sample_initial);
}

MonteCarloResult RunMonteCarloDriver3(const RoadPlan& plan, const Driver3Loop& loop,
                                      const InitialState& initial, int start_gear,
                                      const UncertaintyDeviations& deviations,
                                      const MonteCarloOptions& options) {
  const auto start_time = std::chrono::steady_clock::now();
  MonteCarloResult result;
  std::string why;
  if (!options.IsValid(&why) || !deviations.IsValid(&why) || !loop.IsValid(&why)) {
    return Fail(std::move(result), UncertaintyStatus::kInvalidInput, why);
  }
  if (plan.s.empty()) {
    return Fail(std::move(result), UncertaintyStatus::kInvalidInput, "the road plan is empty");
  }
  Driver3Options integrator_options;
  integrator_options.speed_floor = options.speed_floor;
  integrator_options.gear = start_gear;
  {
    Driver3Integrator nominal(integrator_options);
    nominal.Predict(plan, loop, initial, &result.nominal);
  }
  if (!result.nominal.summary.ok()) {
    return Fail(std::move(result), FromPrediction(result.nominal.summary.status),
                "the nominal prediction failed: " + result.nominal.summary.message);
  }
  const std::size_t rows = plan.steps() + 1;
  const std::size_t samples = options.samples;
  const std::size_t chunks = (samples + kMonteCarlo3ChunkSamples - 1) / kMonteCarlo3ChunkSamples;
  int threads =
      options.threads > 0 ? options.threads : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::clamp(threads, 1, static_cast<int>(std::max<std::size_t>(chunks, 1)));
  result.threads = threads;
  result.samples = samples;

  // Everything the workers write is allocated here.
  std::vector<double> final_v(samples), final_tau(samples);
  std::vector<PredictionStatus> status(samples, PredictionStatus::kSuccess);
  std::vector<double> stop_position(samples, 0.0);
  Sums total;
  total.Resize(rows);
  std::vector<Worker> workers(static_cast<std::size_t>(threads));
  for (Worker& w : workers) {
    w.sums.Resize(rows);
    w.plan = plan;
    w.loop = loop;
    w.integrator = Driver3Integrator(integrator_options);
    // The first prediction grows the columns, the trace and the integrator's buffer.
    w.integrator.Predict(w.plan, w.loop, initial, &w.out, &w.trace);
  }
  const double* v_nominal = result.nominal.v.data();
  const double* tau_nominal = result.nominal.tau.data();

  std::atomic<std::size_t> next_chunk{0};
  std::size_t merged = 0;
  std::mutex mutex;
  std::condition_variable merged_changed;
  auto work = [&](std::size_t index) {
    Worker& w = workers[index];
    for (;;) {
      const std::size_t chunk = next_chunk.fetch_add(1);
      if (chunk >= chunks) return;
      w.sums.Zero();
      const std::size_t end = std::min(samples, (chunk + 1) * kMonteCarlo3ChunkSamples);
      for (std::size_t k = chunk * kMonteCarlo3ChunkSamples; k < end; ++k) {
        ApplyDraws(loop, initial, deviations, options.seed, k, &w.loop, &w.start);
        SampleSlopes(plan, deviations, options.seed, k, &w.plan);
        const PredictionSummary& summary =
            w.integrator.Predict(w.plan, w.loop, w.start, &w.out, &w.trace);
        if (!summary.ok()) {
          status[k] = summary.status;
          stop_position[k] = summary.stop_position;
          final_v[k] = final_tau[k] = 0.0;
          continue;
        }
        for (std::size_t i = 0; i < rows; ++i) {
          const double a = w.out.v[i] - v_nominal[i];
          const double b = w.out.tau[i] - tau_nominal[i];
          w.sums.dv[i] += a;
          w.sums.dv2[i] += a * a;
          w.sums.dtau[i] += b;
          w.sums.dtau2[i] += b * b;
          w.sums.flagged[i] += w.trace.interrupted[i] > 0.0 ? 1.0 : 0.0;
        }
        final_v[k] = w.out.v[rows - 1];
        final_tau[k] = w.out.tau[rows - 1];
      }
      std::unique_lock<std::mutex> lock(mutex);
      merged_changed.wait(lock, [&] { return merged == chunk; });
      total.Add(w.sums);
      ++merged;
      if (options.progress) {
        const std::size_t tenth = std::max<std::size_t>(1, chunks / 10);
        if (merged % tenth == 0 || merged == chunks) {
          options.progress(std::min(samples, merged * kMonteCarlo3ChunkSamples), samples);
        }
      }
      merged_changed.notify_all();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, static_cast<std::size_t>(t));
  work(0);
  for (std::thread& t : pool) t.join();

  for (std::size_t k = 0; k < samples; ++k) {
    if (status[k] == PredictionStatus::kSuccess) continue;
    return Fail(
        std::move(result), FromPrediction(status[k]),
        "sample " + NumberText(static_cast<double>(k)) +
            " stopped at s = " + NumberText(stop_position[k]) + " m (" +
            (status[k] == PredictionStatus::kSpeedBelowFloor
                 ? "its speed fell below the floor " + NumberText(options.speed_floor) + " m/s"
                 : std::string("its state became non-finite")) +
            ")");
  }
  result.final_v = std::move(final_v);
  result.final_tau = std::move(final_tau);
  BandsFromDeviationSums(plan.s, static_cast<double>(samples), total, &result);
  result.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return result;
}

}  // namespace longhaul::prediction
