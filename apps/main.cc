// longhaul: speed and wheel-torque prediction for a long-haul truck, and the identification of the
// models behind it. `longhaul --help` lists the commands; docs/cli.md describes them.
//
// Exit status: 0 success; 1 bad data or a failed computation; 2 bad usage. Errors are one line on
// stderr, `longhaul: error: ...`.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <iostream>
#include <new>

#include "apps/commands.h"
#include "apps/option_checks.h"
#include "formats/atomic_file.h"
#include "formats/errors.h"

namespace longhaul::apps {

std::string FormatNumber(double value, int significant) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.*g", significant, value);
  return buffer;
}

void Progress(const std::string& command, const std::string& message) {
  std::cerr << "longhaul " << command << ": " << message << std::endl;
}

}  // namespace longhaul::apps

namespace {

int Fail(int code, const std::string& message) {
  std::string line = message;
  for (char& c : line) {
    if (c == '\n') c = ' ';
  }
  std::cerr << "longhaul: error: " << line << std::endl;
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "longhaul: predicts the speed and wheel torque of a long-haul truck over the road ahead\n"
      "and identifies the truck and driver models behind the prediction.",
      "longhaul"};
  app.require_subcommand(1);
  app.fallthrough(false);
  longhaul::apps::AddConstructCommand(app);
  longhaul::apps::AddDemoCommand(app);
  longhaul::apps::AddMheCommand(app);
  longhaul::apps::AddSolveWindowCommand(app);
  longhaul::apps::AddCompareCommand(app);
  longhaul::apps::AddFitDriverCommand(app);
  longhaul::apps::AddDriverMheCommand(app);
  longhaul::apps::AddSimulateCommand(app);
  longhaul::apps::AddPredictCommand(app);
  longhaul::apps::AddUncertaintyCommand(app);
  longhaul::apps::AddEvaluateCommand(app);
  longhaul::apps::AddFitPredictorCommand(app);
  longhaul::apps::AddVectoLogCommand(app);
  longhaul::apps::AddEstimateCommand(app);
  longhaul::apps::AddStudyCommand(app);
  longhaul::apps::CheckNumberOptions(app);
  if (argc > 1 && argv[1][0] != '-') {
    std::string known;
    bool found = false;
    for (const CLI::App* command : app.get_subcommands({})) {
      found = found || command->get_name() == argv[1];
      known += (known.empty() ? "" : ", ") + command->get_name();
    }
    if (!found) {
      return Fail(2, std::string("unknown command '") + argv[1] + "' (commands: " + known +
                         "; see 'longhaul --help')");
    }
  }
  // The command's outputs as one write (apps/outputs.h): renamed into place when it succeeds,
  // removed when it throws.
  longhaul::OutputTransaction outputs;
  try {
    app.parse(argc, argv);
    outputs.Commit();
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    return Fail(2, std::string(e.what()) + " (see 'longhaul --help')");
  } catch (const longhaul::OptionError& e) {
    return Fail(2, e.what());
  } catch (const longhaul::InputError& e) {
    return Fail(1, e.what());
  } catch (const std::bad_alloc&) {
    return Fail(1, "out of memory");
  } catch (const std::exception& e) {
    return Fail(1, e.what());
  }
  return 0;
}
