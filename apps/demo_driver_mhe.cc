// The demo's closed-loop driver identification section: the thesis's Fig. 6.19 experiment (closed
// loop #2 data, the MHE started from 90 % of the true K_p and K_i) with the thesis method and the
// augmented one, the open-loop fit on the same data, and predictions with each set of gains.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/demo.h"
#include "apps/plot.h"
#include "estimation/driver_fit.h"
#include "estimation/driver_mhe.h"
#include "prediction/drive_comparison.h"
#include "problems/driver_data.h"

namespace longhaul::apps {
namespace {

std::string Percent(double estimate, double truth) {
  return FormatNumber(100.0 * (estimate / truth - 1.0), 3) + " %";
}

// The time from which both gains stay within `bound` of the truth to the end [s]; negative if
// the last estimate is outside it (never settled).
double SettlingTime(const DriverMheResult& result, const models::DriverParams& truth,
                    double bound) {
  double settled = result.samples.front().t;
  bool inside = true;
  for (const DriverMheSample& sample : result.samples) {
    inside = std::abs(sample.estimate(0) / truth.Kp - 1.0) <= bound &&
             std::abs(sample.estimate(1) / truth.Ki - 1.0) <= bound;
    if (!inside) settled = sample.t;
  }
  return inside ? settled : -1.0;
}

std::string SettlingText(double t) {
  return t < 0.0 ? std::string("never") : "from t = " + FormatNumber(t, 3) + " s";
}

// The largest relative error of either gain over the run.
double LargestError(const DriverMheResult& result, const models::DriverParams& truth) {
  double worst = 0.0;
  for (const DriverMheSample& sample : result.samples) {
    worst = std::max({worst, std::abs(sample.estimate(0) / truth.Kp - 1.0),
                      std::abs(sample.estimate(1) / truth.Ki - 1.0)});
  }
  return worst;
}

// driver_mhe.csv (both methods' gains relative to the truth, the augmented ±2σ and integrator)
// and its figure, fig_driver_mhe.png (cf. Fig. 6.19).
void WriteAndDrawEstimates(const DemoContext& context, const MeasurementLog& log,
                           const DriverMheResult& augmented, const DriverMheResult& thesis,
                           const models::DriverParams& truth) {
  MeasurementLog table;
  std::vector<double> t, kp, kp_lo, kp_hi, ki, ki_lo, ki_hi, kp_thesis, ki_thesis, integrator,
      integrator_true;
  const std::vector<double>& I_true = log.Column("I_true");
  const std::size_t first_row = log.rows() - augmented.samples.size();
  for (std::size_t i = 0; i < augmented.samples.size(); ++i) {
    const DriverMheSample& a = augmented.samples[i];
    const DriverMheSample& b = thesis.samples[i];
    t.push_back(a.t);
    kp.push_back(a.estimate(0) / truth.Kp);
    kp_lo.push_back((a.estimate(0) - 2.0 * a.deviation(0)) / truth.Kp);
    kp_hi.push_back((a.estimate(0) + 2.0 * a.deviation(0)) / truth.Kp);
    ki.push_back(a.estimate(1) / truth.Ki);
    ki_lo.push_back((a.estimate(1) - 2.0 * a.deviation(1)) / truth.Ki);
    ki_hi.push_back((a.estimate(1) + 2.0 * a.deviation(1)) / truth.Ki);
    kp_thesis.push_back(b.estimate(0) / truth.Kp);
    ki_thesis.push_back(b.estimate(1) / truth.Ki);
    integrator.push_back(a.integrator / 1000.0);
    integrator_true.push_back(I_true[first_row + i] / 1000.0);
  }
  table.AddColumn("t", t);
  table.AddColumn("Kp", kp);
  table.AddColumn("Kp_lo", kp_lo);
  table.AddColumn("Kp_hi", kp_hi);
  table.AddColumn("Ki", ki);
  table.AddColumn("Ki_lo", ki_lo);
  table.AddColumn("Ki_hi", ki_hi);
  table.AddColumn("Kp_thesis", kp_thesis);
  table.AddColumn("Ki_thesis", ki_thesis);
  table.AddColumn("I_kW", integrator);
  table.AddColumn("I_true_kW", integrator_true);
  WriteLog(context.out / "driver_mhe.csv", table,
           {"closed-loop driver MHE on constructed closed-loop #2 data; gains relative to the "
            "truth; _lo/_hi = ±2σ"});

  const auto clip = [](const char* column) {
    return std::string("(c = column(\"") + column + "\"), c > 3 ? 3 : (c < -1 ? -1 : c))";
  };
  PlotFigure figure;
  figure.title = "Closed-loop identification of K_p and K_i, constructed data (cf. Fig. 6.19)";
  figure.xlabel = "time t [s]";
  figure.panels = {
      {"K_p / K_p,true",
       {{"driver_mhe.csv", "t", "Kp_lo", "augmented ±2σ", "filledcurves fs transparent solid 0.3",
         "#6baed6", "Kp_hi"},
        {"driver_mhe.csv", "t", "Kp", "augmented MHE", "lines lw 1.5", "#08519c"},
        {"driver_mhe.csv", "t", "(1.0)", "truth", "lines dt 2", "#000000"}}},
      {"K_i / K_i,true",
       {{"driver_mhe.csv", "t", "Ki_lo", "augmented ±2σ", "filledcurves fs transparent solid 0.3",
         "#74c476", "Ki_hi"},
        {"driver_mhe.csv", "t", "Ki", "augmented MHE", "lines lw 1.5", "#006d2c"},
        {"driver_mhe.csv", "t", "(1.0)", "truth", "lines dt 2", "#000000"}}},
      {"thesis method: K / K_true (clipped to [-1, 3])",
       {{"driver_mhe.csv", "t", clip("Kp_thesis"), "K_p, thesis (4.19)-(4.23)", "lines", "#e6550d"},
        {"driver_mhe.csv", "t", clip("Ki_thesis"), "K_i, thesis", "lines", "#756bb1"},
        {"driver_mhe.csv", "t", "(1.0)", "truth", "lines dt 2", "#000000"}}},
      {"integrator I [kW]",
       {{"driver_mhe.csv", "t", "I_true_kW", "true (not measured)", "lines lw 2", "#000000"},
        {"driver_mhe.csv", "t", "I_kW", "augmented MHE", "lines lw 1 dt 2", "#e6550d"}}},
  };
  RenderFigure(figure, context.out / "fig_driver_mhe.png");
}

}  // namespace

std::string DemoDriverMhe(const DemoContext& context) {
  const models::DriverParams truth;
  DriverDataOptions data_options = Fig619DataOptions();
  data_options.seed = context.seed;
  const MeasurementLog log = ConstructDriverData(context.truck.params, truth, data_options);

  DriverMheOptions options;
  options.initial = truth;
  options.initial.Kp *= 0.9;
  options.initial.Ki *= 0.9;
  // The data's own deviations: speed 0.05 m/s, power 2 kW, θ and v_ref exact (tight weights).
  options.sigma = DriverMheSigma::ForConstructedData(data_options.speed_noise);
  Progress("demo", "closed-loop driver MHE, augmented and thesis methods (Fig. 6.19, 900 s)");
  const DriverMheResult augmented = RunDriverMhe(log, context.truck.params, options);
  DriverMheOptions thesis_options = options;
  thesis_options.method = DriverMheMethod::kThesis;
  const DriverMheResult thesis = RunDriverMhe(log, context.truck.params, thesis_options);

  WriteAndDrawEstimates(context, log, augmented, thesis, truth);

  // The open-loop fit (4.11) on the same data: speed noise in the regressor (docs/results.md).
  Progress("demo", "open-loop fits and predictions with each set of gains");
  const DriverFitData fit_data = PrepareDriverFit(log, truth.pmax, 6000.0, 1.0, 0.0);
  const DriverFitResult huber = FitDriver(fit_data, {});
  DriverFitOptions corrected_options;
  corrected_options.robust = false;
  corrected_options.speed_noise = data_options.speed_noise;
  const DriverFitResult corrected = FitDriver(fit_data, corrected_options);

  // Predictions along the drive with each set of gains (closed loop #2, the smooth saturation
  // of the data, Function 1 at ds = 1 m), from a start every km.
  const Road road = RoadOfDriverLog(log);
  const prediction::ReferenceDrive drive = prediction::ReferenceDrive::FromLog(log);
  std::vector<double> starts;
  for (double s0 = drive.start(); s0 + 1000.0 < drive.end(); s0 += 1000.0) starts.push_back(s0);
  struct Gains {
    std::string name;
    double Kp, Ki;
  };
  const DriverMheSample& final_estimate = augmented.samples.back();
  const std::vector<Gains> gains = {
      {"true", truth.Kp, truth.Ki},
      {"augmented MHE (final)", final_estimate.estimate(0), final_estimate.estimate(1)},
      {"open-loop Huber fit (4.11)", huber.Kp, huber.Ki},
      {"open-loop LS, speed-noise corrected", corrected.Kp, corrected.Ki},
      {"initial guess (90 %)", options.initial.Kp, options.initial.Ki},
  };

  std::ostringstream md;
  md << "## Closed-loop driver identification (thesis Section 4.2.2, Fig. 6.19)\n\n"
     << "Closed loop #2 (4.18) simulated in time with the smooth saturation (4.17), a = "
     << FormatNumber(truth.smoothness)
     << " 1/W (the MHE's own model, as in the thesis), K_b = " << FormatNumber(truth.Kb)
     << " s; 900 s, speed noise " << FormatNumber(data_options.speed_noise)
     << " m/s and power noise " << FormatNumber(data_options.power_noise / 1000.0)
     << " kW. Both methods start from 90 % of the true K_p and K_i, horizon N = " << options.horizon
     << ", one Gauss-Newton step per sample (RTI), Riccati on the stage QP.\n"
     << "- **thesis** (4.19)-(4.23): the integrator \"measured\" by I^m, built from the measured "
        "speed error and the previous window's gains; fixed arrival cost.\n"
     << "- **augmented** (Section 7.4): I an unmeasured state, the measured wheel power in the "
        "objective, the arrival cost updated (stage 0 marginalized, an EKF step).\n\n"
     << "| method | final K_p (error) | final K_i (error) | settled | failed windows | median "
        "step [µs] |\n|---|---|---|---|---|---|\n";
  for (const auto& [name, result] :
       {std::pair<std::string, const DriverMheResult*>{"augmented", &augmented},
        {"thesis", &thesis}}) {
    const DriverMheSample& last = result->samples.back();
    md << "| " << name << " | " << FormatNumber(last.estimate(0), 5) << " ("
       << Percent(last.estimate(0), truth.Kp) << ") | " << FormatNumber(last.estimate(1), 5) << " ("
       << Percent(last.estimate(1), truth.Ki) << ") | " << (result->converged ? "yes" : "no")
       << " | " << result->failed_steps << " | " << FormatNumber(result->StepTimes().median, 3)
       << " |\n";
  }
  md << "\n![driver MHE](fig_driver_mhe.png)\n\n"
     << (LargestError(thesis, truth) > 0.5
             ? "The thesis method feeds the gains' own error back through I^m and runs away, as "
               "the thesis found (largest error "
             : "The thesis method stays bounded on this seed (largest error ")
     << FormatNumber(100.0 * LargestError(thesis, truth), 3)
     << " %). The augmented MHE is within 2 % of both gains "
     << SettlingText(SettlingTime(augmented, truth, 0.02)) << " and within 0.5 % "
     << SettlingText(SettlingTime(augmented, truth, 0.005))
     << " on, and tracks the unmeasured integrator. The open-loop fit of the same data, for "
        "comparison: Huber K_p "
     << Percent(huber.Kp, truth.Kp) << ", K_i " << Percent(huber.Ki, truth.Ki)
     << " (the 0.05 m/s speed noise in the regressor, and driver #1's form against driver #2's "
        "data); least squares with the errors-in-variables correction K_p "
     << Percent(corrected.Kp, truth.Kp) << ", K_i " << Percent(corrected.Ki, truth.Ki) << ".\n\n"
     << "Predictions with each set of gains along the same drive (closed loop #2 with the smooth "
        "saturation, Function 1 at ds = 1 m, a start every km, I_0 from the true power by (5.9) "
        "with (4.17) inverted):\n\n"
     << "| gains | K_p | K_i | RMSE v, 3 km [m/s] | RMSE τ, 3 km [Nm] | RMSE v, 10 km [m/s] |\n"
     << "|---|---|---|---|---|---|\n";
  for (const Gains& g : gains) {
    prediction::ClosedLoop loop;
    loop.truck = context.truck.params;
    loop.driver = truth;
    loop.driver.Kp = g.Kp;
    loop.driver.Ki = g.Ki;
    loop.model = models::DriverModel::kModel2;
    const prediction::TrackingErrors near = prediction::CompareWithDrive(
        road, loop, drive, starts, 3000.0, 1.0, prediction::IntegratorKind::kThesisSmooth);
    const prediction::TrackingErrors far = prediction::CompareWithDrive(
        road, loop, drive, starts, 10000.0, 1.0, prediction::IntegratorKind::kThesisSmooth);
    md << "| " << g.name << " | " << FormatNumber(g.Kp, 5) << " | " << FormatNumber(g.Ki, 5)
       << " | " << FormatNumber(near.v_rmse, 3) << " | " << FormatNumber(near.tau_rmse, 3) << " | "
       << FormatNumber(far.v_rmse, 3) << " |\n";
  }
  md << "\nWith the true gains only the space-against-time discretization is left (the data are "
        "Euler in time at 0.1 s, the prediction Euler in space at 1 m).\n\n";
  return md.str();
}

}  // namespace longhaul::apps
