// The sections of `longhaul demo`. Each section runs one capability on the embedded default,
// writes its data and figures into the output folder and returns its part of report.md
// (Markdown, starting with a "## " heading). Sections run in the order of DemoSections().
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "formats/truck_file.h"

namespace longhaul::apps {

struct DemoContext {
  std::filesystem::path out;  // the output folder (exists)
  std::uint64_t seed = 1;     // seed of every random draw
  TruckFile truck;            // the Table 6.1 truck
};

// Where the VECTO data are: compiled in (apps/CMakeLists.txt), overridable by the environment
// variable LONGHAUL_VECTO_DIR. Sections that use them are skipped with a note where it is absent.
std::filesystem::path DemoVectoFolder();

struct DemoSection {
  std::string name;  // for progress lines
  std::function<std::string(const DemoContext&)> run;
};

// Constructed rich and poor data (Section 6.1) with their figures (Figs. 6.1, 6.7).
std::string DemoConstructedData(const DemoContext& context);

// Truck-parameter MHE on the constructed data (Figs. 6.2, 6.6, 6.8) with the table of errors.
std::string DemoMhe(const DemoContext& context);

// The reference plant on the default road (Figs. B.1-B.4, 4.1) and against VECTO.
std::string DemoPlant(const DemoContext& context);

// The driver #1 open-loop fit on constructed closed-loop data (Figs. 6.15-6.18).
std::string DemoDriverFit(const DemoContext& context);

// Closed-loop driver identification, the thesis method and the augmented MHE (Fig. 6.19), with
// predictions from the identified gains.
std::string DemoDriverMhe(const DemoContext& context);

// Predictions against the reference plant at 1-65 km and the sensitivity of Section 6.5.1
// (Figs. 6.20-6.24).
std::string DemoPrediction(const DemoContext& context);

// The Monte Carlo and the first-order propagation of the prediction's uncertainty (Section
// 5.4, Figs. 5.3-5.4) on the default road.
std::string DemoUncertainty(const DemoContext& context);

// One MHE window by every back end (SQP, Ceres, Ipopt) against one RTI step: accuracy, time,
// scaling with N, robustness from poor initial guesses (issue 4).
std::string DemoSolvers(const DemoContext& context);

// Drivers #1, #2 and #3 (defaults) predicting the reference plant's drive and VECTO's
// reference-loading trace: the evaluation's table and a Fig. 6.20-style stretch (issue 12).
std::string DemoDriveEvaluation(const DemoContext& context);

// Every section, in report order.
std::vector<DemoSection> DemoSections();

}  // namespace longhaul::apps
