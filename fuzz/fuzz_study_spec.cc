// Fuzz target: the study spec reader (estimation/study.h). A spec names other files (logs, a
// truck file), and errors about those name them, so here any InputError with a message counts as
// the project's own refusal; anything else escaping (or a crash, a hang, a sanitizer report) is a
// finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "estimation/study.h"
#include "fuzz/fuzz_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace longhaul;
  const std::string text(longhaul::fuzz::AsText(data, size));
  try {
    const StudySpec spec = ParseStudySpec(text, longhaul::fuzz::kSource);
    longhaul::fuzz::Check(!spec.estimators.empty() && !spec.data.empty(),
                          "a spec without estimators or data was accepted");
  } catch (const InputError& error) {
    longhaul::fuzz::Check(!error.message().empty(), "InputError without a message");
  }
  return 0;
}
