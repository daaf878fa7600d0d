#pragma once
// The fixture of the command-line tests: every test gets a fresh directory, which is the working
// directory of the `pliant` process it runs (stdin from /dev/null, stdout and stderr captured).

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace pliant::test {

namespace fs = std::filesystem;

/// Exit code and captured output of one process.
struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

/// The whole file at `p` (empty when it cannot be read).
inline std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// `s` single-quoted for /bin/sh.
inline std::string ShellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

/// A fresh directory per test under the system temp directory, removed afterwards.
class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info->test_suite_name()) + "." + info->name();
    for (char& c : name) {
      if (c == '/') c = '_';
    }
    dir_ = fs::temp_directory_path() / ("pliant_app_tests_" + std::to_string(getpid())) / name;
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
    fs::remove(dir_.parent_path(), ec);  // only succeeds once empty
  }

  /// Writes `bytes` to `name` in the test directory; returns the name (relative to it).
  std::string Write(const std::string& name, const std::string& bytes) {
    std::ofstream(dir_ / name, std::ios::binary) << bytes;
    return name;
  }

  /// Runs `exe args...` in the test directory; the capture files are removed afterwards.
  RunResult RunExe(const std::string& exe, const std::vector<std::string>& args) {
    std::string cmd = "cd " + ShellQuote(dir_.string()) + " && " + ShellQuote(exe);
    for (const std::string& a : args) cmd += " " + ShellQuote(a);
    cmd += " >" + ShellQuote((dir_ / ".stdout").string()) + " 2>" +
           ShellQuote((dir_ / ".stderr").string()) + " </dev/null";
    const int status = std::system(cmd.c_str());
    RunResult r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = ReadAll(dir_ / ".stdout");
    r.err = ReadAll(dir_ / ".stderr");
    fs::remove(dir_ / ".stdout");
    fs::remove(dir_ / ".stderr");
    return r;
  }

  /// Regular files in the test directory, sorted.
  std::vector<std::string> Files() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) {
      if (e.is_regular_file()) names.push_back(e.path().filename().string());
    }
    std::sort(names.begin(), names.end());
    return names;
  }

  fs::path dir_;
};

}  // namespace pliant::test
