// The demo's uncertainty section (Section 5.4): on the default road, closed loop #2 with the
// Fig. 6.20 gains from its start, 65 km (cut at 64 km), the Table 5.1 perturbations. The Monte
// Carlo of Function 1 (hard saturation, 10 000 samples) gives the histograms of the final speed
// and torque (Figs. 5.3–5.4) with a normality check; the first-order propagation (5.10)–(5.18) is
// compared along the horizon with a Monte Carlo of its own model (smooth saturation (4.17),
// 2000 samples), and where they differ the report says why.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/demo.h"
#include "apps/plot.h"
#include "formats/measurement_log.h"
#include "prediction/road_plan.h"
#include "prediction/uncertainty.h"
#include "problems/default_road.h"

namespace longhaul::apps {
namespace {

using prediction::DistributionSummary;
using prediction::FirstOrderResult;
using prediction::MonteCarloResult;

constexpr std::size_t kHardSamples = 10000;   // the thesis's count
constexpr std::size_t kSmoothSamples = 2000;  // σ's standard error 1.6 %; its atan is scalar
constexpr std::size_t kBandEvery = 10;        // rows of the band file: every 10 m
constexpr std::size_t kBins = 40;
// As tests/prediction/test_uncertainty.cc: a row is unsaturated where no sample has |p| ≥ p_max
// there or within the 300 m before (the loop's transient after the limit has decayed).
constexpr double kSettling = 300.0;  // [m]

std::string Number(double value, int digits = 4) { return FormatNumber(value, digits); }

void WriteHistogram(const std::filesystem::path& path, const std::vector<double>& values,
                    const std::string& name, const std::string& comment) {
  const prediction::Histogram h = prediction::MakeHistogram(values, kBins);
  std::vector<double> centre, count;
  for (std::size_t b = 0; b < h.counts.size(); ++b) {
    centre.push_back(0.5 * (h.edges[b] + h.edges[b + 1]));
    count.push_back(static_cast<double>(h.counts[b]));
  }
  MeasurementLog log;
  log.AddColumn(name, centre);
  log.AddColumn("count", count);
  WriteLog(path, log, {comment});
}

PlotFigure HistogramFigure(const std::string& csv, const std::string& column,
                           const std::string& xlabel, const std::string& title,
                           const std::string& color) {
  PlotFigure figure;
  figure.title = title;
  figure.xlabel = xlabel;
  figure.width = 800;
  figure.panel_height = 320;
  PlotSeries bars;
  bars.data = csv;
  bars.x = column;
  bars.y = "count";
  bars.title = "10 000 predictions";
  bars.style = "boxes fs solid 0.6";
  bars.color = color;
  figure.panels = {{"predictions per bin", {bars}}};
  return figure;
}

PlotSeries Line(const std::string& y, const std::string& title, const std::string& style,
                const std::string& color) {
  return SeriesAlongRoad("uncertainty_bands.csv", y, title, style, color);
}

std::string Row(const std::string& name, const DistributionSummary& v,
                const DistributionSummary& tau, double seconds) {
  return "| " + name + " | " + Number(v.mean, 6) + " | " + Number(v.std, 3) + " | " +
         Number(v.skewness, 2) + " | " + Number(v.excess_kurtosis, 2) + " | " +
         Number(v.jarque_bera_p, 2) + " | " + Number(tau.mean, 5) + " | " + Number(tau.std, 4) +
         " | " + Number(tau.skewness, 2) + " | " + Number(tau.excess_kurtosis, 2) + " | " +
         Number(tau.jarque_bera_p, 2) + " | " + Number(seconds, 3) + " |\n";
}

// The first order's σ against the smooth Monte Carlo's: the largest relative differences.
struct BandComparison {
  double worst[4] = {0.0, 0.0, 0.0, 0.0};  // v, τ unsaturated; v, τ saturated
  std::size_t unsaturated = 0;             // rows free of the limit for 300 m
};

// uncertainty_bands.csv (every 10 m: the three methods' σ and means, the saturated fractions) and
// the comparison of the first order with the smooth Monte Carlo over every row.
BandComparison WriteBands(const DemoContext& context, const prediction::RoadPlan& plan,
                          const MonteCarloResult& hard, const MonteCarloResult& smooth,
                          const FirstOrderResult& linear) {
  constexpr int kColumns = 15;
  std::vector<double> columns[kColumns];
  const std::size_t rows = plan.s.size();
  const auto settling = static_cast<std::size_t>(kSettling / plan.ds);
  std::size_t since_saturated = rows;
  BandComparison comparison;
  std::size_t& unsaturated = comparison.unsaturated;
  double* worst = comparison.worst;
  for (std::size_t i = 0; i < rows; ++i) {
    since_saturated = smooth.saturated_fraction[i] > 0.0 ? 0 : since_saturated + 1;
    const double v = std::abs(linear.bands.v_std[i] / smooth.bands.v_std[i] - 1.0);
    const double tau = std::abs(linear.bands.tau_std[i] / smooth.bands.tau_std[i] - 1.0);
    const int at = since_saturated > settling ? 0 : 2;
    unsaturated += at == 0 ? 1 : 0;
    worst[at] = std::max(worst[at], v);
    worst[at + 1] = std::max(worst[at + 1], tau);
    if (i % kBandEvery != 0) continue;
    const double values[kColumns] = {plan.s[i],
                                     hard.bands.v_std[i],
                                     smooth.bands.v_std[i],
                                     linear.bands.v_std[i],
                                     hard.bands.tau_std[i],
                                     smooth.bands.tau_std[i],
                                     linear.bands.tau_std[i],
                                     smooth.saturated_fraction[i],
                                     linear.nominal.tau[i],
                                     hard.bands.v_mean[i],
                                     smooth.bands.v_mean[i],
                                     linear.nominal.v[i],
                                     hard.bands.tau_mean[i],
                                     smooth.bands.tau_mean[i],
                                     hard.saturated_fraction[i]};
    for (int c = 0; c < kColumns; ++c) columns[c].push_back(values[c]);
  }
  const char* names[kColumns] = {
      "s",           "v_std_mc",           "v_std_mc_smooth",        "v_std_linear",
      "tau_std_mc",  "tau_std_mc_smooth",  "tau_std_linear",         "saturated_fraction",
      "tau_nominal", "v_mean_mc",          "v_mean_mc_smooth",       "v_nominal",
      "tau_mean_mc", "tau_mean_mc_smooth", "saturated_fraction_hard"};
  MeasurementLog log;
  for (int c = 0; c < kColumns; ++c) log.AddColumn(names[c], std::move(columns[c]));
  WriteLog(context.out / "uncertainty_bands.csv", log,
           {"longhaul demo: sigma of speed and torque along 64 km of the default road, every 10 m: "
            "Monte Carlo (hard, 10000; smooth, 2000) and first order; saturated_fraction of the "
            "smooth Monte Carlo"});
  return comparison;
}

// fig_uncertainty_bands.png: σ of v and τ along the road by the three methods.
void DrawSigmaBands(const DemoContext& context) {
  PlotFigure bands;
  bands.title = "Spread of the prediction along the default road: Monte Carlo and first order";
  bands.xlabel = "distance s [km]";
  bands.panel_height = 230;
  bands.panels = {
      {"log10 sigma v [m/s]",
       {Line("(log10(column(\"v_std_mc\")))", "MC, hard", "lines lw 1", "#9ecae1"),
        Line("(log10(column(\"v_std_mc_smooth\")))", "MC, smooth", "lines lw 2", "#08519c"),
        Line("(log10(column(\"v_std_linear\")))", "first order", "lines dt 2 lw 2", "#e6550d")}},
      {"sigma tau [Nm]",
       {Line("tau_std_mc", "MC, hard", "lines lw 1", "#fdae6b"),
        Line("tau_std_mc_smooth", "MC, smooth", "lines lw 2", "#a63603"),
        Line("tau_std_linear", "first order", "lines dt 2 lw 2", "#3182bd")}},
      {"saturated samples",
       {Line("saturated_fraction", "fraction, MC smooth", "lines lw 1", "#636363")}},
  };
  RenderFigure(bands, context.out / "fig_uncertainty_bands.png");
}

// fig_uncertainty_mean_bands.png: the mean ± 2σ bands themselves.
void DrawMeanBands(const DemoContext& context) {
  // The mean ± 2σ bands themselves: the Monte Carlo's (smooth, the model the first order
  // linearizes) shaded, the first order's around the nominal prediction as lines.
  const auto band = [](const std::string& mean, const std::string& std, double sign) {
    return std::string("(column(\"") + mean + "\") " + (sign > 0 ? "+" : "-") + " 2*column(\"" +
           std + "\"))";
  };
  PlotSeries v_band = Line(band("v_mean_mc_smooth", "v_std_mc_smooth", -1), "MC smooth, mean ± 2σ",
                           "filledcurves fs transparent solid 0.35 noborder", "#6baed6");
  v_band.y2 = band("v_mean_mc_smooth", "v_std_mc_smooth", 1);
  PlotSeries tau_band =
      Line(band("tau_mean_mc_smooth", "tau_std_mc_smooth", -1), "MC smooth, mean ± 2σ",
           "filledcurves fs transparent solid 0.35 noborder", "#fdae6b");
  tau_band.y2 = band("tau_mean_mc_smooth", "tau_std_mc_smooth", 1);
  PlotFigure mean_bands;
  mean_bands.title = "Prediction ± 2σ along the default road: Monte Carlo and first order";
  mean_bands.xlabel = "distance s [km]";
  mean_bands.panel_height = 260;
  mean_bands.panels = {
      {"speed v [m/s]",
       {v_band, Line("v_nominal", "nominal = first-order mean", "lines lw 1", "#08519c"),
        Line(band("v_nominal", "v_std_linear", -1), "first order ± 2σ", "lines dt 2 lw 1",
             "#e6550d"),
        Line(band("v_nominal", "v_std_linear", 1), "", "lines dt 2 lw 1", "#e6550d")}},
      {"wheel torque tau [Nm]",
       {tau_band, Line("tau_nominal", "nominal = first-order mean", "lines lw 1", "#a63603"),
        Line(band("tau_nominal", "tau_std_linear", -1), "first order ± 2σ", "lines dt 2 lw 1",
             "#3182bd"),
        Line(band("tau_nominal", "tau_std_linear", 1), "", "lines dt 2 lw 1", "#3182bd")}},
  };
  RenderFigure(mean_bands, context.out / "fig_uncertainty_mean_bands.png");
}

}  // namespace

std::string DemoUncertainty(const DemoContext& context) {
  const prediction::RoadPlan plan = prediction::MakeRoadPlan(DefaultRoad(), {0.0, 65000.0, 1.0});
  prediction::ClosedLoop loop;
  loop.truck = context.truck.params;
  loop.model = models::DriverModel::kModel2;
  prediction::InitialState start;
  start.v = plan.vlim.front();
  start.I = prediction::IntegratorFromPower(loop, 6e4, 0.0);

  prediction::MonteCarloOptions options;
  options.seed = context.seed;
  options.samples = kHardSamples;
  Progress("demo", "uncertainty: Monte Carlo, 10000 predictions of 64 km (hard saturation)");
  const MonteCarloResult hard = prediction::RunMonteCarlo(plan, loop, start, {}, options);
  options.samples = kSmoothSamples;
  options.saturation = models::Saturation::kSmooth;
  Progress("demo", "uncertainty: Monte Carlo, 2000 predictions (smooth saturation)");
  const MonteCarloResult smooth = prediction::RunMonteCarlo(plan, loop, start, {}, options);
  const FirstOrderResult linear = prediction::PropagateFirstOrder(plan, loop, start);
  for (const std::string& message : {hard.message, smooth.message, linear.message}) {
    if (!message.empty()) throw std::runtime_error("the uncertainty demo failed: " + message);
  }

  // Histograms of the final values (Figs. 5.3-5.4).
  WriteHistogram(context.out / "uncertainty_final_v.csv", hard.final_v, "v",
                 "longhaul demo: final speed of 10000 Monte Carlo predictions, 40 bins");
  WriteHistogram(context.out / "uncertainty_final_tau.csv", hard.final_tau, "tau",
                 "longhaul demo: final torque of 10000 Monte Carlo predictions, 40 bins");
  RenderFigure(HistogramFigure("uncertainty_final_v.csv", "v", "final speed v [m/s]",
                               "Final speed at 64 km (cf. Fig. 5.3)", "#08519c"),
               context.out / "fig_uncertainty_final_v.png");
  RenderFigure(HistogramFigure("uncertainty_final_tau.csv", "tau", "final torque tau [Nm]",
                               "Final torque at 64 km (cf. Fig. 5.4)", "#a63603"),
               context.out / "fig_uncertainty_final_tau.png");

  // σ along the horizon, every 10 m, and the comparison where unsaturated.
  const std::size_t rows = plan.s.size();
  const BandComparison comparison = WriteBands(context, plan, hard, smooth, linear);
  const double* worst = comparison.worst;
  const std::size_t unsaturated = comparison.unsaturated;
  DrawSigmaBands(context);

  DrawMeanBands(context);

  // How far from normal the final values are, and how the two saturations' σ_v compare where free.
  double largest_moment = 0.0;
  for (const std::vector<double>* values :
       {&hard.final_v, &hard.final_tau, &smooth.final_v, &smooth.final_tau}) {
    const DistributionSummary d = prediction::Summarize(*values);
    largest_moment = std::max({largest_moment, std::abs(d.skewness), std::abs(d.excess_kurtosis)});
  }
  std::vector<double> ratios;
  for (std::size_t i = 0; i < rows; ++i) {
    if (smooth.saturated_fraction[i] == 0.0 && hard.saturated_fraction[i] == 0.0) {
      ratios.push_back(smooth.bands.v_std[i] / hard.bands.v_std[i]);
    }
  }
  std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
  const double median_ratio = ratios.empty() ? 0.0 : ratios[ratios.size() / 2];

  std::ostringstream md;
  md << "## Uncertainty of the prediction (thesis Section 5.4)\n\n"
     << "Closed loop #2 (5.6) with the Fig. 6.20 gains (K_b = 1 s) on the default road from its "
        "start, 64 km (the 65 km horizon cut at the road's end), v0 = the limit, 60 kW; the "
        "Table 5.1 perturbations (CdAf 1.29 m², C_roll 0.0012, W 1.25 m/s, v0 0.47 m/s, I0 "
        "K_i·0.30, and 5e-4 rad on the slope at every 1 m step), seed "
     << context.seed
     << ". The Monte Carlo runs Function 1 for every sample (`prediction/uncertainty.h`): "
        "the hard saturation as `longhaul predict`, and the smooth saturation (4.17) that the "
        "first-order propagation (5.10)–(5.18) linearizes.\n\n"
     << "| method | final v mean [m/s] | σ_v [m/s] | skew | ex. kurt. | JB p | final τ mean [Nm] | "
        "σ_τ [Nm] | skew | ex. kurt. | JB p | time [s] |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|---|\n"
     << Row("Monte Carlo, hard, 10 000", prediction::Summarize(hard.final_v),
            prediction::Summarize(hard.final_tau), hard.seconds)
     << Row("Monte Carlo, smooth, 2000", prediction::Summarize(smooth.final_v),
            prediction::Summarize(smooth.final_tau), smooth.seconds)
     << "| first order (smooth) | " << Number(linear.bands.v_mean.back(), 6) << " | "
     << Number(linear.bands.v_std.back(), 3) << " | | | | "
     << Number(linear.bands.tau_mean.back(), 5) << " | " << Number(linear.bands.tau_std.back(), 4)
     << " | | | | " << Number(linear.seconds, 3) << " |\n\n"
     << "JB p is the Jarque–Bera test's p-value (χ² with 2 degrees of freedom): below 0.01 the "
        "final values are measurably not normal at this sample size. The thesis found them "
        "\"close to normal\", and so they are here, though not exactly: no skewness or excess "
        "kurtosis above "
     << Number(largest_moment, 2) << " in magnitude.\n\n"
     << "![final speed](fig_uncertainty_final_v.png) ![final torque](fig_uncertainty_final_tau.png)"
        "\n\n"
     << "**First order against the Monte Carlo of the same model.** On the " << unsaturated
     << " of " << rows
     << " rows where no sample is at the power limit at the row or in the 300 m before it, "
        "the propagated σ is within "
     << Number(100 * worst[0], 2) << " % (speed) and " << Number(100 * worst[1], 2)
     << " % (torque) of the Monte Carlo's (its own standard error: 1.6 %). At and just after "
        "the limit they part, up to "
     << Number(100 * worst[2], 2) << " % and " << Number(100 * worst[3], 2)
     << " %: there each sample meets and leaves the limit at its own position and the spread "
        "becomes a mixture of saturated and free samples, which the linearization about the one "
        "nominal trajectory cannot represent (at the start, "
     << Number(100 * smooth.saturated_fraction[0], 2)
     << " % of the samples begin saturated, because σ_v0·K_p is about p_max). The hard-saturation "
        "loop differs from the smooth one "
        "itself: its σ_v where free is "
     << Number(median_ratio, 2)
     << "× smaller (median over the rows where neither saturates), since the smooth saturation's "
        "slope "
        "below 1 (0.94 at p = 0) feeds the back-calculation term and lets the speed error depend "
        "on the parameters.\n\n"
     << "![sigma bands](fig_uncertainty_bands.png)\n\n"
     << "![mean and 2 sigma bands](fig_uncertainty_mean_bands.png)\n\n"
     << "Data: [`uncertainty_bands.csv`](uncertainty_bands.csv) (every 10 m), "
        "[`uncertainty_final_v.csv`](uncertainty_final_v.csv), "
        "[`uncertainty_final_tau.csv`](uncertainty_final_tau.csv).\n\n";
  return md.str();
}

}  // namespace longhaul::apps
