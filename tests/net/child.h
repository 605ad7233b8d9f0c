// A child process for the multi-process tests (fork/exec), its stdout kept,
// SIGKILLed and reaped on destruction if still running.
#pragma once

#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace corral::net::testing {

class Child {
 public:
  explicit Child(const std::vector<std::string>& args) {
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    int out[2];
    if (pipe(out) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      close(out[0]);
      close(out[1]);
      execv(argv[0], argv.data());
      std::perror("execv");
      _exit(127);
    }
    close(out[1]);
    stdout_ = out[0];
  }
  ~Child() {
    Kill();
    if (stdout_ >= 0) close(stdout_);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  bool started() const { return pid_ > 0; }
  void Kill() {
    if (pid_ <= 0) return;
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }
  // The exit status, or nullopt if it is still running after `timeout`.
  std::optional<int> WaitExit(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return std::nullopt;
  }
  // Everything the child wrote on stdout; call once it exited (a pipe holds
  // 64 KiB, far more than the peers print).
  std::string Output() {
    std::string text;
    char buffer[4096];
    ssize_t n;
    while (stdout_ >= 0 && (n = read(stdout_, buffer, sizeof(buffer))) > 0) text.append(buffer, n);
    return text;
  }

 private:
  pid_t pid_ = -1;
  int stdout_ = -1;
};

}  // namespace corral::net::testing
