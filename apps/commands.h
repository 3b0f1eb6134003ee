// The commands of `longhaul`, each registered on the application by its own function.
// A command's callback throws InputError for bad data (exit 1), OptionError for a bad option
// value (exit 2) and std::runtime_error for a failed computation or tool (exit 1); main() turns
// each into one `longhaul: error: ...` line.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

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

// A number for messages, reports and file comments with `significant` digits (%g).
std::string FormatNumber(double value, int significant = 10);

// Progress of long work, one line each on stderr (stdout stays for results).
void Progress(const std::string& command, const std::string& message);

}  // namespace longhaul::apps
