// A fixture for tests of `corral` subcommands: a fresh temporary folder per
// test and Run(), which calls RunMain and captures stdout and stderr.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "corral/apps/commands.h"

namespace corral::testing {

class CommandTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = std::filesystem::temp_directory_path() /
            ("corral-" + std::to_string(::getpid()) + "-" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(root_);
    std::filesystem::create_directories(root_);
  }
  void TearDown() override { std::filesystem::remove_all(root_); }

  // `corral ARGS...`; the exit status, with out_ and err_ holding the output.
  int Run(const std::vector<std::string>& args) {
    out_.str("");
    err_.str("");
    std::vector<const char*> argv{"corral"};
    for (const std::string& a : args) argv.push_back(a.c_str());
    return RunMain(static_cast<int>(argv.size()), argv.data(), out_, err_);
  }

  std::filesystem::path root_;
  std::ostringstream out_, err_;
};

}  // namespace corral::testing
