// Test helpers for readers: check that an action throws InputError at a given place with a given
// message, and a scratch folder that is removed at the end of a test.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstddef>
#include <exception>
#include <filesystem>
#include <string>

#include "formats/errors.h"

namespace longhaul::testing {

// Success if `action()` throws InputError whose file, line and column are the given ones and
// whose message contains `text`; the failure says what was thrown instead.
template <typename Action>
::testing::AssertionResult ThrowsInputError(Action&& action, const std::string& file,
                                            std::size_t line, std::size_t column,
                                            const std::string& text) {
  try {
    action();
  } catch (const InputError& error) {
    if (error.file() == file && error.line() == line && error.column() == column &&
        error.message().find(text) != std::string::npos) {
      return ::testing::AssertionSuccess() << error.what();
    }
    return ::testing::AssertionFailure()
           << "threw \"" << error.what() << "\" (file '" << error.file() << "', line "
           << error.line() << ", column " << error.column() << "); expected " << file << ":" << line
           << ":" << column << " with a message containing \"" << text << "\"";
  } catch (const std::exception& other) {
    return ::testing::AssertionFailure() << "threw another exception: " << other.what();
  }
  return ::testing::AssertionFailure() << "did not throw";
}

// A fresh empty folder under the system's temporary folder, removed with its contents on exit.
class ScratchFolder {
 public:
  ScratchFolder() {
    const ::testing::TestInfo* test = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            ("longhaul_" + std::string(test->test_suite_name()) + "_" + test->name() + "_" +
             std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchFolder() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;

  const std::filesystem::path& path() const { return path_; }
  // The number of entries in the folder (to check that no temporary file was left behind).
  std::size_t EntryCount() const {
    std::size_t count = 0;
    for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(path_)) ++count;
    return count;
  }

 private:
  std::filesystem::path path_;
};

}  // namespace longhaul::testing
