// Predictors against a measured drive; see drive_evaluation.h.
#include "prediction/drive_evaluation.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "formats/errors.h"
#include "prediction/drive_comparison.h"
#include "prediction/road_plan.h"
#include "prediction/thesis_integrator.h"

namespace longhaul::prediction {
namespace {

constexpr double kStandingSpeed = 1.0;  // [m/s] a log speed below this inside a horizon: a stop
constexpr double kBin = 100.0;          // [m] the torque means' bins
constexpr double kWorkFloorShare = 0.05;
// A stand of the log this near a predicted stop is that stop's: the nearest within it (a
// cycle's stops are 180 m apart or more). VECTO 2.2's Long Haul trace stands 10 m before its
// cycle's stop at 105 941 m (its distance drifts 0.01 % from the cycle's); the plant within
// d_stop = 3 m before it.
constexpr double kStopMatch = 50.0;  // [m]

// Sums of one horizon's figures.
struct Sums {
  double v = 0, tau = 0, tau100 = 0, v0 = 0, vlim = 0;
  std::size_t points = 0, bins = 0;
  std::vector<double> work_log, work_predicted;
};

// Accumulates the figures of one prediction's first `length` metres into `sums`; fills `start`
// when not null.
void Accumulate(const Prediction& out, const RoadPlan& plan, const MeasuredDrive& drive,
                double r_wheel, double length, Sums* sums, StartFigures* start) {
  const double s0 = out.s.front();
  double sum_v = 0, sum_tau = 0, sum_tau100 = 0;
  std::size_t points = 0, bins = 0;
  double bin_predicted = 0, bin_log = 0;
  std::size_t bin_points = 0;
  double bin_end = s0 + kBin;
  double work_predicted = 0, work_log = 0;
  for (std::size_t i = 0; i < out.rows() && out.s[i] <= s0 + length + 1e-9; ++i) {
    const double s = out.s[i];
    const double v_log = drive.SpeedAt(s);
    const double p_log = drive.PowerAt(s);
    const double tau_log = p_log * r_wheel / std::max(v_log, kStandingSpeed);
    const double dv = out.v[i] - v_log;
    const double dtau = out.tau[i] - tau_log;
    sum_v += dv * dv;
    sum_tau += dtau * dtau;
    sums->v0 += (out.v.front() - v_log) * (out.v.front() - v_log);
    sums->vlim += (plan.vlim[i] - v_log) * (plan.vlim[i] - v_log);
    ++points;
    if (s >= bin_end - 1e-9) {
      if (bin_points > 0) {
        const double d = (bin_predicted - bin_log) / static_cast<double>(bin_points);
        sum_tau100 += d * d;
        ++bins;
      }
      bin_predicted = bin_log = 0;
      bin_points = 0;
      bin_end += kBin;
    }
    bin_predicted += out.tau[i];
    bin_log += tau_log;
    ++bin_points;
    if (i + 1 < out.rows() && out.s[i + 1] <= s0 + length + 1e-9) {
      // ∫ max(p, 0)/v ds on [s_i, s_{i+1}]: p_{i+1} is the power of step i (thesis rows).
      const double ds = out.s[i + 1] - s;
      work_predicted += std::max(out.p[i + 1], 0.0) * ds / std::max(out.v[i], kStandingSpeed);
      work_log += std::max(p_log, 0.0) * ds / std::max(v_log, kStandingSpeed);
    }
  }
  if (bin_points > 0 && bins == 0) {
    const double d = (bin_predicted - bin_log) / static_cast<double>(bin_points);
    sum_tau100 += d * d;
    ++bins;
  } else if (bin_points * 2 >= static_cast<std::size_t>(kBin / plan.ds)) {
    const double d = (bin_predicted - bin_log) / static_cast<double>(bin_points);
    sum_tau100 += d * d;
    ++bins;
  }
  sums->v += sum_v;
  sums->tau += sum_tau;
  sums->tau100 += sum_tau100;
  sums->points += points;
  sums->bins += bins;
  sums->work_log.push_back(work_log);
  sums->work_predicted.push_back(work_predicted);
  if (start != nullptr) {
    start->s0 = s0;
    start->v_rmse = std::sqrt(sum_v / std::max<std::size_t>(points, 1));
    start->tau_rmse = std::sqrt(sum_tau / std::max<std::size_t>(points, 1));
    start->tau100_rmse = std::sqrt(sum_tau100 / std::max<std::size_t>(bins, 1));
    start->work_log = work_log;
    start->work_predicted = work_predicted;
  }
}

HorizonFigures Figures(const Sums& sums, double horizon, int starts) {
  HorizonFigures f;
  f.horizon = horizon;
  f.starts = starts;
  if (sums.points == 0) return f;
  const double n = static_cast<double>(sums.points);
  f.v_rmse = std::sqrt(sums.v / n);
  f.tau_rmse = std::sqrt(sums.tau / n);
  f.tau100_rmse = std::sqrt(sums.tau100 / std::max<double>(static_cast<double>(sums.bins), 1.0));
  f.v0_rmse = std::sqrt(sums.v0 / n);
  f.vlim_rmse = std::sqrt(sums.vlim / n);
  double mean = 0;
  for (double w : sums.work_log) mean += w;
  mean /= static_cast<double>(sums.work_log.size());
  double sum = 0;
  for (std::size_t k = 0; k < sums.work_log.size(); ++k) {
    const double reference = std::max(sums.work_log[k], kWorkFloorShare * mean);
    const double e = reference > 0 ? (sums.work_predicted[k] - sums.work_log[k]) / reference : 0;
    sum += e * e;
  }
  f.work_error_rms = std::sqrt(sum / static_cast<double>(sums.work_log.size()));
  return f;
}

// Sums of the stops' figures.
struct StopSums {
  double v = 0, tau = 0;
  std::size_t points = 0;
  double stop = 0, stop_sum = 0, launch = 0, launch_sum = 0;
  int stops = 0, arrivals = 0, unmatched = 0;
};

// The rows within kStopReach of the prediction's stops, and the stops' time errors.
void AccumulateStops(const Prediction& out, const RoadPlan& plan, const MeasuredDrive& drive,
                     double r_wheel, const std::vector<Driver3Stop>& made, StopSums* sums) {
  if (plan.stops.empty()) return;
  for (std::size_t i = 0; i < out.rows(); ++i) {
    const double s = out.s[i];
    const bool near = std::any_of(plan.stops.begin(), plan.stops.end(), [s](const PlanStop& c) {
      return std::abs(s - c.s) <= kStopReach;
    });
    if (!near) continue;
    const double v_log = drive.SpeedAt(s);
    const double tau_log = drive.PowerAt(s) * r_wheel / std::max(v_log, kStandingSpeed);
    sums->v += (out.v[i] - v_log) * (out.v[i] - v_log);
    sums->tau += (out.tau[i] - tau_log) * (out.tau[i] - tau_log);
    ++sums->points;
  }
  const double t0 = drive.TimeAt(plan.s0);
  for (const Driver3Stop& stop : made) {
    double arrival = 0.0, departure = 0.0;
    if (!drive.StandNear(stop.position, kStopMatch, &arrival, &departure)) {
      ++sums->unmatched;
      continue;
    }
    ++sums->stops;
    if (stop.position > plan.s0 + kCutTolerance * plan.ds) {
      const double e = (stop.arrival - out.t.front()) - (arrival - t0);
      sums->stop += e * e;
      sums->stop_sum += e;
      ++sums->arrivals;
    }
    const double e = (stop.departure - out.t.front()) - (departure - t0);
    sums->launch += e * e;
    sums->launch_sum += e;
  }
}

StopFigures StopFiguresOf(const StopSums& sums) {
  StopFigures f;
  f.stops = sums.stops;
  f.unmatched = sums.unmatched;
  f.points = sums.points;
  if (sums.points > 0) {
    f.v_rmse = std::sqrt(sums.v / static_cast<double>(sums.points));
    f.tau_rmse = std::sqrt(sums.tau / static_cast<double>(sums.points));
  }
  if (sums.arrivals > 0) {
    f.stop_time_rmse = std::sqrt(sums.stop / sums.arrivals);
    f.stop_time_mean = sums.stop_sum / sums.arrivals;
  }
  if (sums.stops > 0) {
    f.launch_time_rmse = std::sqrt(sums.launch / sums.stops);
    f.launch_time_mean = sums.launch_sum / sums.stops;
  }
  return f;
}

// One start's prediction and the log at its rows.
StartTrace TraceOf(const Prediction& out, const RoadPlan& plan, const MeasuredDrive& drive,
                   double r_wheel, const Driver3Trace* trace) {
  StartTrace x;
  x.s0 = plan.s0;
  const double t0 = drive.TimeAt(plan.s0);
  for (std::size_t i = 0; i < out.rows(); ++i) {
    const double s = out.s[i];
    x.s.push_back(s);
    x.t.push_back(out.t[i] - out.t.front());
    x.v.push_back(out.v[i]);
    x.tau.push_back(out.tau[i]);
    x.p.push_back(out.p[i]);
    x.gear.push_back(trace != nullptr && i < trace->gear.size() ? trace->gear[i] : 0.0);
    x.vlim.push_back(plan.vlim[i]);
    x.t_log.push_back(drive.TimeAt(s) - t0);
    x.v_log.push_back(drive.SpeedAt(s));
    x.p_log.push_back(drive.PowerAt(s));
    x.tau_log.push_back(x.p_log.back() * r_wheel / std::max(x.v_log.back(), kStandingSpeed));
    x.gear_log.push_back(drive.GearAt(s));
  }
  return x;
}

// The plan of the start at s0 into `plan`; false if the start is skipped (its horizon holds a
// stop, the plan is cut, or it runs past the log's end).
bool PlanStart(const Road& road, const Predictor& predictor, const MeasuredDrive& drive, double s0,
               double horizon, RoadPlan* plan) {
  RoadPlanOptions options{s0, horizon, predictor.ds};
  // Closed loop #3 predicts through stops; #1 and #2 keep the thesis's cut.
  if (predictor.driver == 3) options.stops = StopRule::kThrough;
  if (BuildRoadPlan(road, options, plan) != RoadPlanStatus::kOk || plan->cut != HorizonCut::kNone ||
      s0 + horizon > drive.end() + 1e-9) {
    return false;
  }
  if (predictor.driver == 3) return true;
  for (double s = s0; s <= s0 + horizon; s += 10.0) {
    if (drive.SpeedAt(s) < kStandingSpeed) return false;
  }
  return true;
}

}  // namespace

MeasuredDrive MeasuredDrive::FromLog(const MeasurementLog& log) {
  const std::vector<double>& s = log.Column("s");
  const std::vector<double>& v = log.Column("v");
  const std::vector<double>& p = log.Column("p");
  const std::vector<double>* gear = log.Has("gear") ? &log.Column("gear") : nullptr;
  const std::vector<double>& t = log.Column("t");
  MeasuredDrive drive;
  for (std::size_t k = 0; k < s.size(); ++k) {
    if (!drive.s_.empty() && !(s[k] > drive.s_.back())) {
      drive.depart_.back() = t[k];  // still there
      continue;
    }
    drive.s_.push_back(s[k]);
    drive.t_.push_back(t[k]);
    drive.depart_.push_back(t[k]);
    drive.v_.push_back(v[k]);
    drive.p_.push_back(p[k]);
    if (gear != nullptr) drive.gear_.push_back((*gear)[k]);
  }
  if (drive.s_.size() < 2) {
    throw InputError(log.source(), 0, 0,
                     "the log's position s never advances: a drive needs at least two rows with "
                     "increasing s");
  }
  return drive;
}

double MeasuredDrive::At(const std::vector<double>& y, double s) const {
  return InterpolateAlong(s_, y, s);
}

bool MeasuredDrive::StandNear(double position, double reach, double* arrival,
                              double* departure) const {
  const auto first = std::lower_bound(s_.begin(), s_.end(), position - reach);
  std::size_t best = s_.size();
  for (std::size_t k = static_cast<std::size_t>(first - s_.begin());
       k < s_.size() && s_[k] <= position + reach; ++k) {
    const bool stands = depart_[k] > t_[k];
    if (stands &&
        (best == s_.size() || std::abs(s_[k] - position) < std::abs(s_[best] - position))) {
      best = k;
    }
  }
  if (best == s_.size()) return false;
  *arrival = t_[best];
  if (best > 0 && v_[best - 1] > 0.0) {
    *arrival = std::clamp(t_[best - 1] + 2.0 * (s_[best] - s_[best - 1]) / v_[best - 1],
                          t_[best - 1], t_[best]);
  }
  *departure = depart_[best];
  if (best + 1 < s_.size() && v_[best + 1] > 0.0) {
    *departure = std::clamp(t_[best + 1] - 2.0 * (s_[best + 1] - s_[best]) / v_[best + 1],
                            depart_[best], t_[best + 1]);
  }
  return true;
}

int MeasuredDrive::GearAt(double s) const {
  if (gear_.empty()) return 0;
  const std::size_t k =
      static_cast<std::size_t>(std::upper_bound(s_.begin(), s_.end(), s) - s_.begin());
  return static_cast<int>(gear_[k == 0 ? 0 : k - 1]);
}

DriverFile Predictor::AsDriverFile() const {
  DriverFile file;
  file.driver = driver;
  file.basic = loop.driver;
  file.three = loop3.driver;
  return file;
}

void Predictor::Apply(const DriverFile& file) {
  loop.driver.Kp = file.basic.Kp;
  loop.driver.Ki = file.basic.Ki;
  loop.driver.Kb = file.basic.Kb;
  loop.driver.pmax = file.basic.pmax;
  loop3.driver = file.three;
}

double WhiteNoiseDeviation(const std::vector<double>& x) {
  if (x.size() < 3) return 0.0;
  double sum = 0.0;
  for (std::size_t k = 1; k + 1 < x.size(); ++k) {
    const double second = x[k + 1] - 2.0 * x[k] + x[k - 1];
    sum += second * second;
  }
  return std::sqrt(sum / (6.0 * static_cast<double>(x.size() - 2)));
}

std::vector<double> StartPositions(const MeasuredDrive& drive, double from, double to, double every,
                                   double horizon) {
  std::vector<double> starts;
  const double first = std::max(from, drive.start());
  const double last = std::min(to, drive.end()) - horizon;
  for (int k = 0;; ++k) {
    const double s = first + k * every;
    if (s > last + 1e-9) break;
    starts.push_back(s);
  }
  return starts;
}

const PredictionSummary& PredictFromDrive(const RoadPlan& plan, const Predictor& predictor,
                                          const MeasuredDrive& drive, Driver3Integrator* integrator,
                                          Prediction* out, Driver3Trace* trace) {
  const double s0 = plan.s0;
  InitialState start;
  start.v = drive.SpeedAt(s0);
  double power = drive.PowerAt(s0);
  if (predictor.start_window > 0.0) {
    const int samples = 1 + static_cast<int>(predictor.start_window);
    double sum_v = 0.0, sum_p = 0.0;
    for (int k = 0; k < samples; ++k) {
      sum_v += drive.SpeedAt(s0 - k);
      sum_p += drive.PowerAt(s0 - k);
    }
    start.v = sum_v / samples;
    power = sum_p / samples;
  }
  const double error = plan.vlim.front() - start.v;
  if (predictor.driver == 3) {
    start.I = Driver3IntegratorFromPower(predictor.loop3.driver, power, error);
    const int gear = drive.GearAt(s0);
    const int gears = predictor.loop3.has_powertrain ? predictor.loop3.powertrain.gear_count() : 0;
    integrator->set_gear(gear >= 1 && gear <= gears ? gear : 0);
    integrator->Predict(plan, predictor.loop3, start, out, trace);
  } else {
    start.I = IntegratorFromPower(predictor.loop, power, error);
    ThesisIntegratorOptions thesis;
    thesis.speed_floor = predictor.speed_floor;
    PredictThesisForm(plan, predictor.loop, start, out, thesis);
  }
  return out->summary;
}

Evaluation EvaluatePredictor(const Road& road, const Predictor& predictor,
                             const MeasuredDrive& drive, const std::vector<double>& starts,
                             double horizon, const MeasuredDrive* reference,
                             std::vector<StartTrace>* traces) {
  const MeasuredDrive& truth = reference != nullptr ? *reference : drive;
  Evaluation result;
  std::vector<double> horizons;
  for (double h : {1000.0, 3000.0, 10000.0}) {
    if (h <= horizon + 1e-9) horizons.push_back(h);
  }
  std::vector<Sums> sums(horizons.size());
  Sums overall;
  RoadPlan plan;
  Prediction out;
  Driver3Trace trace;
  StopSums stops;
  Driver3Integrator integrator({predictor.speed_floor, 0});
  const double r =
      predictor.driver == 3 ? predictor.loop3.truck.r_wheel : predictor.loop.truck.r_wheel;
  for (double s0 : starts) {
    if (!PlanStart(road, predictor, drive, s0, horizon, &plan)) {
      ++result.skipped_stop;
      continue;
    }
    PredictFromDrive(plan, predictor, drive, &integrator, &out, &trace);
    if (!out.summary.ok()) {
      ++result.failed;
      continue;
    }
    StartFigures figures;
    Accumulate(out, plan, truth, r, horizon, &overall, &figures);
    figures.shifts = predictor.driver == 3 ? trace.shifts : 0;
    result.per_start.push_back(figures);
    if (predictor.driver == 3) AccumulateStops(out, plan, truth, r, integrator.stops(), &stops);
    if (traces != nullptr) {
      traces->push_back(TraceOf(out, plan, truth, r, predictor.driver == 3 ? &trace : nullptr));
    }
    for (std::size_t h = 0; h < horizons.size(); ++h) {
      Accumulate(out, plan, truth, r, horizons[h], &sums[h], nullptr);
    }
  }
  const int ran = static_cast<int>(result.per_start.size());
  result.overall = Figures(overall, horizon, ran);
  result.at_stops = StopFiguresOf(stops);
  for (std::size_t h = 0; h < horizons.size(); ++h) {
    result.at.push_back(Figures(sums[h], horizons[h], ran));
  }
  return result;
}

const std::vector<FitParameter>& FitParameterTable(int driver) {
  static const std::vector<FitParameter> basic = {
      {"Kp", true, 1e3, 1e9, 0.7}, {"Ki", true, 1e2, 1e9, 0.7}, {"pmax", false, 3e4, 1e6, 5e4}};
  static const std::vector<FitParameter> three = {{"Kp", true, 1e3, 1e9, 0.7},
                                                  {"Ki", true, 1e2, 1e9, 0.7},
                                                  {"overspeed", false, 0.0, 5.0, 0.5},
                                                  {"coast_deceleration", false, 0.1, 2.0, 0.15},
                                                  {"brake_deceleration", false, 0.2, 3.0, 0.2},
                                                  {"acceleration_limit", false, 0.05, 2.0, 0.1},
                                                  {"preview_distance", false, 0.0, 5000.0, 500.0},
                                                  {"brake_time_constant", false, 0.1, 20.0, 0.5}};
  return driver == 3 ? three : basic;
}

std::vector<std::string> DefaultFitKeys(int driver) {
  if (driver == 3) return {"Kp", "Ki", "overspeed", "coast_deceleration", "brake_deceleration"};
  return {"Kp", "Ki", "pmax"};
}

int PreviewDrops(const Road& road, const Predictor& predictor, const MeasuredDrive& drive,
                 const std::vector<double>& starts, double horizon) {
  const models::Driver3Params& d = predictor.loop3.driver;
  if (!(d.preview_distance > 0.0)) return 0;
  const double a = std::min(d.coast_deceleration, d.brake_deceleration);
  std::vector<double> seen;  // the drops' positions, each counted once
  RoadPlan plan;
  for (double s0 : starts) {
    if (!PlanStart(road, predictor, drive, s0, horizon, &plan)) continue;
    for (std::size_t j = 1; j < plan.s.size(); ++j) {
      const double before = plan.vlim[j - 1], after = plan.vlim[j];
      if (!(after > 0.0 && after < before)) continue;
      if ((before * before - after * after) / (2.0 * a) < kBin) continue;
      if (std::find(seen.begin(), seen.end(), plan.s[j]) == seen.end()) seen.push_back(plan.s[j]);
    }
  }
  return static_cast<int>(seen.size());
}

PredictorFit FitPredictor(const Road& road, const Predictor& initial, const MeasuredDrive& drive,
                          const std::vector<double>& starts, double horizon, int max_evaluations,
                          const std::vector<std::string>& keys) {
  // The parameters x and how they map to the driver.
  std::vector<FitParameter> fitted;
  PredictorFit fit;
  std::vector<std::string> chosen = keys;
  if (keys.empty()) {
    chosen = DefaultFitKeys(initial.driver);
    if (initial.driver == 3 && PreviewDrops(road, initial, drive, starts, horizon) == 0) {
      // Not identifiable from this drive: held as given.
      for (const char* key : {"coast_deceleration", "brake_deceleration"}) {
        chosen.erase(std::find(chosen.begin(), chosen.end(), key));
        fit.held.push_back(key);
      }
    }
  }
  for (const std::string& key : chosen) {
    const std::vector<FitParameter>& table = FitParameterTable(initial.driver);
    const auto it = std::find_if(table.begin(), table.end(),
                                 [&](const FitParameter& f) { return f.key == key; });
    if (it == table.end()) {
      std::string known;
      for (const FitParameter& f : table) known += (known.empty() ? "" : ", ") + f.key;
      throw OptionError("driver #" + std::to_string(initial.driver) + " cannot fit '" + key +
                        "' (it fits " + known + ")");
    }
    fitted.push_back(*it);
  }
  const std::size_t dims = fitted.size();
  using Point = std::vector<double>;
  const DriverFile initial_file = initial.AsDriverFile();
  const nlohmann::json initial_values = nlohmann::json::parse(FormatDriverFile(initial_file));
  const auto to_predictor = [&](const Point& x) {
    DriverFile file = initial_file;
    for (std::size_t k = 0; k < dims; ++k) {
      const FitParameter& f = fitted[k];
      const double value = f.logarithmic
                               ? std::exp(std::clamp(x[k], std::log(f.low), std::log(f.high)))
                               : std::clamp(x[k], f.low, f.high);
      SetDriverParameter(&file, f.key, value);
    }
    Predictor p = initial;
    p.Apply(file);
    return p;
  };
  int evaluations = 0;
  const auto cost = [&](const Point& x) {
    ++evaluations;
    const Evaluation e = EvaluatePredictor(road, to_predictor(x), drive, starts, horizon);
    const double total = static_cast<double>(e.per_start.size() + e.failed);
    const double failed = total > 0 ? e.failed / total : 1.0;
    const HorizonFigures& f = e.overall;
    const double j = (f.v_rmse / 0.25) * (f.v_rmse / 0.25) +
                     (f.tau100_rmse / 550.0) * (f.tau100_rmse / 550.0) +
                     (f.work_error_rms / 0.025) * (f.work_error_rms / 0.025);
    return j * (1.0 - failed) + 1e4 * failed;
  };
  Point x0(dims), step(dims);
  for (std::size_t k = 0; k < dims; ++k) {
    const FitParameter& f = fitted[k];
    const double value = initial_values.at(f.key).get<double>();
    x0[k] = f.logarithmic ? std::log(std::max(value, f.low)) : value;
    step[k] = f.step;
  }
  // Nelder–Mead (reflection 1, expansion 2, contraction ½, shrink ½).
  std::vector<Point> simplex(dims + 1, x0);
  for (std::size_t k = 1; k <= dims; ++k) simplex[k][k - 1] += step[k - 1];
  std::vector<double> values(dims + 1);
  for (std::size_t k = 0; k <= dims; ++k) values[k] = cost(simplex[k]);
  constexpr double kRelativeTolerance = 1e-5;
  std::vector<std::size_t> order(dims + 1);
  while (evaluations < max_evaluations) {
    for (std::size_t k = 0; k <= dims; ++k) order[k] = k;
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return values[a] < values[b]; });
    const std::size_t best = order[0], worst = order[dims], second = order[dims - 1];
    if (values[worst] - values[best] <= kRelativeTolerance * (values[best] + 1e-12)) break;
    Point centroid(dims, 0.0);
    for (std::size_t k = 0; k < dims; ++k) {
      for (std::size_t d = 0; d < dims; ++d) centroid[d] += simplex[order[k]][d] / dims;
    }
    const auto along = [&](double factor) {
      Point p(dims);
      for (std::size_t d = 0; d < dims; ++d) {
        p[d] = centroid[d] + factor * (simplex[worst][d] - centroid[d]);
      }
      return p;
    };
    const Point reflected = along(-1.0);
    const double f_reflected = cost(reflected);
    if (f_reflected < values[best]) {
      const Point expanded = along(-2.0);
      const double f_expanded = cost(expanded);
      simplex[worst] = f_expanded < f_reflected ? expanded : reflected;
      values[worst] = std::min(f_expanded, f_reflected);
    } else if (f_reflected < values[second]) {
      simplex[worst] = reflected;
      values[worst] = f_reflected;
    } else {
      const Point contracted = along(f_reflected < values[worst] ? -0.5 : 0.5);
      const double f_contracted = cost(contracted);
      if (f_contracted < std::min(f_reflected, values[worst])) {
        simplex[worst] = contracted;
        values[worst] = f_contracted;
      } else {
        for (std::size_t k = 1; k <= dims; ++k) {
          const std::size_t i = order[k];
          for (std::size_t d = 0; d < dims; ++d) {
            simplex[i][d] = simplex[best][d] + 0.5 * (simplex[i][d] - simplex[best][d]);
          }
          values[i] = cost(simplex[i]);
        }
      }
    }
  }
  const std::size_t best =
      static_cast<std::size_t>(std::min_element(values.begin(), values.end()) - values.begin());
  fit.predictor = to_predictor(simplex[best]);
  fit.cost = values[best];
  fit.evaluations = evaluations;
  for (const FitParameter& f : fitted) fit.keys.push_back(f.key);
  fit.training = EvaluatePredictor(road, fit.predictor, drive, starts, horizon);
  return fit;
}

}  // namespace longhaul::prediction
