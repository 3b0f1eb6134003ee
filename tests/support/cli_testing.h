// Running the `longhaul` binary from a test: exit code, stdout, stderr, scratch folders, and the
// one-line error format. LONGHAUL_CLI (the binary's path) is defined by tests/apps/CMakeLists.txt.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include "formats/atomic_file.h"

namespace longhaul::testing {

struct CliResult {
  int code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs `longhaul ARGUMENTS` through the shell, capturing stdout and stderr.
inline CliResult RunCli(const std::string& arguments) {
  namespace fs = std::filesystem;
  static int calls = 0;
  const fs::path err_file =
      fs::path(::testing::TempDir()) /
      ("cli_err_" + std::to_string(::getpid()) + "_" + std::to_string(++calls) + ".txt");
  const std::string command =
      std::string("'") + LONGHAUL_CLI + "' " + arguments + " 2> '" + err_file.string() + "'";
  CliResult result;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) return result;
  std::array<char, 4096> buffer;
  std::size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) {
    result.out.append(buffer.data(), n);
  }
  const int status = ::pclose(pipe);
  result.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.err = ReadWholeFile(err_file);
  fs::remove(err_file);
  return result;
}

// A path single-quoted for the shell command line RunCli builds.
inline std::string Q(const std::filesystem::path& path) { return "'" + path.string() + "'"; }

// A fresh, empty folder named after the test and this process: ctest runs every test of a suite
// in its own process, two at a time, so a folder shared by name would be emptied under a running
// neighbour. The folders are removed when the process ends.
inline std::filesystem::path Scratch(const std::string& name) {
  namespace fs = std::filesystem;
  struct Folders {
    std::vector<fs::path> paths;
    ~Folders() {
      std::error_code ignored;
      for (const fs::path& path : paths) fs::remove_all(path, ignored);
    }
  };
  static Folders created;
  const fs::path folder =
      fs::path(::testing::TempDir()) / ("longhaul_cli_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(folder);
  fs::create_directories(folder);
  created.paths.push_back(folder);
  return folder;
}

// stderr's last line has the form "longhaul: error: ..." and contains `fragment`; no other line
// is an error line (progress lines may come before it).
inline void ExpectOneErrorLine(const CliResult& r, const std::string& fragment) {
  const std::size_t last = r.err.rfind("longhaul: error: ");
  ASSERT_NE(last, std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("longhaul: error: "), last) << "more than one error line: " << r.err;
  EXPECT_EQ(std::count(r.err.begin() + static_cast<long>(last), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(fragment, last), std::string::npos)
      << "expected '" << fragment << "' in " << r.err;
}

// A CSV file the commands write, as columns: '#' comments, a header, rows of numbers. (Not
// ParseLog: a prediction is sampled in s, so its t is not uniform.)
struct Table {
  std::vector<std::string> names;
  std::map<std::string, std::vector<double>> columns;
  std::size_t rows() const { return columns.empty() ? 0 : columns.begin()->second.size(); }
  const std::vector<double>& Column(const std::string& name) const { return columns.at(name); }
};

inline Table ReadTable(const std::filesystem::path& path) {
  std::istringstream text(ReadWholeFile(path));
  Table table;
  std::string line;
  while (std::getline(text, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> fields;
    std::stringstream row(line);
    for (std::string field; std::getline(row, field, ',');) fields.push_back(field);
    if (table.names.empty()) {
      table.names = fields;
      continue;
    }
    for (std::size_t j = 0; j < fields.size(); ++j) {
      table.columns[table.names[j]].push_back(std::strtod(fields[j].c_str(), nullptr));
    }
  }
  return table;
}

}  // namespace longhaul::testing
