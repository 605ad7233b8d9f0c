// For the in-process DDS tests: a loopback domain of a test's own, and a
// bounded wait.
#pragma once

#include <chrono>
#include <optional>
#include <string>
#include <thread>

#include "corral/net/entity.h"
#include "corral/net/loopback.h"

namespace corral::net::testing {

// Polls `done` every 5 ms until it holds (true) or `timeout` passes (false).
template <class F>
bool WaitFor(F done, std::chrono::milliseconds timeout = std::chrono::milliseconds(10000)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

// The domain TestDomainId(salt) configured by LoopbackConfig with
// TestTag(salt); nothing, with the reason in *error.
inline std::optional<Domain> TestDomain(int salt, std::string* error) {
  LoopbackOptions options;
  options.tag = TestTag(salt);
  return Domain::Create(TestDomainId(salt), LoopbackConfig(options), error);
}

}  // namespace corral::net::testing
