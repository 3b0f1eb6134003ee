// The commands of `longhaul`, each registered on the application by its own function.
// A command's callback throws InputError for bad data (exit 1), OptionError for a bad option
// value (exit 2) and std::runtime_error for a failed computation or tool (exit 1); main() turns
// each into one `longhaul: error: ...` line.
#pragma once

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace longhaul::apps {

void AddConstructCommand(CLI::App& app);
void AddDemoCommand(CLI::App& app);
void AddMheCommand(CLI::App& app);
void AddSolveWindowCommand(CLI::App& app);
void AddCompareCommand(CLI::App& app);
void AddFitDriverCommand(CLI::App& app);
void AddDriverMheCommand(CLI::App& app);
void AddSimulateCommand(CLI::App& app);
void AddPredictCommand(CLI::App& app);
void AddUncertaintyCommand(CLI::App& app);
void AddEvaluateCommand(CLI::App& app);
void AddFitPredictorCommand(CLI::App& app);
void AddVectoLogCommand(CLI::App& app);
void AddEstimateCommand(CLI::App& app);
void AddStudyCommand(CLI::App& app);

// A number for messages, reports and file comments with `significant` digits (%g).
std::string FormatNumber(double value, int significant = 10);

// A number for a JSON summary: the value where finite, null otherwise (JSON has no NaN).
inline nlohmann::json JsonNumber(double value) {
  return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr);
}

// {name(p_j): JsonNumber(values(j))} over the estimated parameters p_j.
template <typename Parameter, typename Values, typename NameOf>
nlohmann::json NamedNumbers(const std::vector<Parameter>& parameters, const Values& values,
                            NameOf name) {
  nlohmann::json object = nlohmann::json::object();
  for (std::size_t j = 0; j < parameters.size(); ++j) {
    object[name(parameters[j])] = JsonNumber(values(static_cast<int>(j)));
  }
  return object;
}

// Progress of long work, one line each on stderr (stdout stays for results).
void Progress(const std::string& command, const std::string& message);

}  // namespace longhaul::apps
