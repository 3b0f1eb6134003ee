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
#include "problems/worker_threads.h"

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

std::size_t ChunkCount(std::size_t samples) {
  return (samples + kMonteCarlo3ChunkSamples - 1) / kMonteCarlo3ChunkSamples;
}

// The heap of a copy of `loop` [bytes]: its engine's and shift polygon's tables and its gears.
double HeapBytes(const Driver3Loop& loop) {
  const models::EngineParams& engine = loop.powertrain.engine;
  const models::ShiftPolygon& polygon = loop.shift.polygon;
  std::size_t values = 0;
  for (const std::vector<double>* table :
       {&engine.speed, &engine.full_torque, &engine.drag_torque, &polygon.torque,
        &polygon.down_speed, &polygon.up_speed}) {
    values += table->size();
  }
  return static_cast<double>(values * sizeof(double) +
                             loop.powertrain.gears.size() * sizeof(models::Gear));
}

// The heap of a copy of `plan` [bytes]: its columns, segments and source text.
double HeapBytes(const RoadPlan& plan) {
  return static_cast<double>(
      (plan.s.size() + plan.vlim.size() + plan.alt.size() + plan.theta.size()) * sizeof(double) +
      plan.segments.size() * sizeof(RoadSegment) + plan.source.size() + 1);
}

// A worker's prediction (Prediction's 6 columns) and trace (Driver3Trace's 3) per plan row.
constexpr std::size_t kWorkerColumnsPerRow = 6 + 3;
static_assert(sizeof(Prediction) == 6 * sizeof(std::vector<double>) + sizeof(PredictionSummary));
static_assert(sizeof(Driver3Trace) == 3 * sizeof(std::vector<double>) + sizeof(std::size_t));
// Room for a worker's failure message (PredictionSummary::message) [bytes].
constexpr double kMessageBytes = 256.0;

}  // namespace

void SampleDriver3Loop(const Driver3Loop& loop, const InitialState& initial,
                       const UncertaintyDeviations& deviations, std::uint64_t seed,
                       std::uint64_t sample, Driver3Loop* sample_loop,
                       InitialState* sample_initial) {
  *sample_loop = loop;
  ApplyDraws(loop, initial, deviations, seed, sample, sample_loop, sample_initial);
}

MonteCarloFootprint MonteCarloDriver3Footprint(const RoadPlan& plan, const Driver3Loop& loop,
                                               const MonteCarloOptions& options) {
  MonteCarloFootprint footprint;
  footprint.threads = WorkerThreads(options.threads, ChunkCount(options.samples));
  footprint.row_sums = static_cast<std::size_t>(footprint.threads) + 1;  // the total and one each
  const double rows = static_cast<double>(plan.s.size());
  // The integrator's set-speed drops: a drop needs a segment boundary between two grid points, so
  // at most one per segment; its vector grows by doubling, so its allocations add up to less than
  // 4 entries per drop (a drop is two doubles).
  const double drops = 4.0 * 2.0 * sizeof(double) * static_cast<double>(plan.segments.size());
  const double worker = static_cast<double>(sizeof(Worker)) + HeapBytes(plan) + HeapBytes(loop) +
                        rows * static_cast<double>(kWorkerColumnsPerRow * sizeof(double)) + drops +
                        kMessageBytes + internal::kMonteCarloThreadBytes;
  footprint.bytes = static_cast<double>(footprint.row_sums) * rows *
                        static_cast<double>(MonteCarloRowSums::kColumns * sizeof(double)) +
                    footprint.threads * worker;
  return footprint;
}

MonteCarloResult RunMonteCarloDriver3(const RoadPlan& plan, const Driver3Loop& loop,
                                      const InitialState& initial, int start_gear,
                                      const UncertaintyDeviations& deviations,
                                      const MonteCarloOptions& options) {
  const auto start_time = std::chrono::steady_clock::now();
  MonteCarloResult result;
  std::string why;
  if (!MonteCarloInputIsValid(plan, loop, deviations, options, &why)) {
    return FailedMonteCarlo(std::move(result), UncertaintyStatus::kInvalidInput, why);
  }
  Driver3Options integrator_options;
  integrator_options.speed_floor = options.speed_floor;
  integrator_options.gear = start_gear;
  {
    Driver3Integrator nominal(integrator_options);
    nominal.Predict(plan, loop, initial, &result.nominal);
  }
  if (!result.nominal.summary.ok()) {
    return FailedMonteCarlo(std::move(result), UncertaintyStatusOf(result.nominal.summary.status),
                            "the nominal prediction failed: " + result.nominal.summary.message);
  }
  const std::size_t rows = plan.steps() + 1;
  const std::size_t samples = options.samples;
  const std::size_t chunks = ChunkCount(samples);
  const int threads = MonteCarloDriver3Footprint(plan, loop, options).threads;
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
  static_assert(internal::kFitsThreadBytes<decltype(work)>, "the footprint's thread bytes");
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, static_cast<std::size_t>(t));
  work(0);
  for (std::thread& t : pool) t.join();

  for (std::size_t k = 0; k < samples; ++k) {
    if (status[k] == PredictionStatus::kSuccess) continue;
    return FailedMonteCarlo(
        std::move(result), UncertaintyStatusOf(status[k]),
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
