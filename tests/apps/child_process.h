// Child `corral` processes for the multi-process CLI tests: spawned with
// stdout in a file, killed (SIGKILL) when the test ends or overruns.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace corral::testing {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// An executable other than `corral`.
struct Program {
  std::string path;
};

// A child `corral SUBCOMMAND ...` (or `PROGRAM ...`) with stdout in a file
// (and stderr too when `err` is given); killed when destroyed.
class ChildProcess {
 public:
  ChildProcess(const std::vector<std::string>& args, const fs::path& out,
               const std::string& subcommand = "node", const fs::path& err = {}) {
    std::vector<std::string> all = {CORRAL_BINARY, subcommand};
    all.insert(all.end(), args.begin(), args.end());
    Spawn(all, out, err);
  }
  ChildProcess(const Program& program, const std::vector<std::string>& args, const fs::path& out,
               const fs::path& err = {}) {
    std::vector<std::string> all = {program.path};
    all.insert(all.end(), args.begin(), args.end());
    Spawn(all, out, err);
  }
  ~ChildProcess() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  bool started() const { return pid_ > 0; }
  void Signal(int sig) const { ::kill(pid_, sig); }
  // The exit status (128 + the signal when killed), or -1 when it has not
  // exited by the deadline.
  int WaitUntil(Clock::time_point deadline) {
    while (!exited_ && Clock::now() < deadline) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        exited_ = true;
        status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return exited_ ? status_ : -1;
  }

 private:
  void Spawn(std::vector<std::string> argv_strings, const fs::path& out, const fs::path& err) {
    std::vector<char*> argv;
    for (std::string& a : argv_strings) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (!err.empty()) {
      posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err.c_str(),
                                       O_WRONLY | O_CREAT | O_TRUNC, 0644);
    }
    if (posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&actions);
  }

  pid_t pid_ = -1;
  bool exited_ = false;
  int status_ = -1;
};

// The last non-empty line of a child's output, parsed (JSON is YAML).
inline YAML::Node LastJsonLine(const fs::path& out) {
  std::ifstream in(out);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
  }
  return last.empty() ? YAML::Node() : YAML::Load(last);
}

}  // namespace corral::testing
