// Cyclone DDS configured for one machine: bound to 127.0.0.1, multicast off,
// unicast discovery of the local participant indices, and a discovery tag so
// that two runs on the same domain id still never see each other. For tests,
// benchmarks and single-machine demos.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include "corral/net/entity.h"
#include "corral/net/security.h"

namespace corral::net {

struct LoopbackOptions {
  // Participants must carry the same tag to discover each other; empty = none.
  // Letters, digits, '-', '_' and '.' only.
  std::string tag;
  // The participant lease, after which a silent (killed) process's entities
  // are dropped by its peers. Cyclone's default is 10 s.
  std::chrono::milliseconds participant_lease{2000};
  // Processes per machine on this domain (each takes one participant index):
  // the largest shipped team (20 robots), its world, a recorder and monitors.
  // Each SPDP round sends one datagram per index.
  int max_processes = 32;
};

// A configuration XML for Domain::Create or the CYCLONEDDS_URI variable.
// Precondition: a valid tag, max_processes >= 1, participant_lease > 0.
std::string LoopbackConfig(const LoopbackOptions& options = {});

// A domain id in [1, 200] derived from the process id and `salt` (one per
// test), and a tag naming both, so concurrent test runs stay apart; pass both
// to a child process that must join.
uint32_t TestDomainId(int salt);
std::string TestTag(int salt);

// A tool's participant on `domain_id`: with a loopback tag, on a domain
// configured by LoopbackConfig (created into *domain, which must outlive the
// participant); without, as CYCLONEDDS_URI or Cyclone's defaults say.
// With `credentials` (may be null), DDS Security on: it meets only
// participants whose credentials the same team CA signed. Nothing, with the
// reason in *error, when DDS refuses.
std::optional<Participant> JoinDomain(uint32_t domain_id,
                                      const std::optional<std::string>& loopback_tag,
                                      std::optional<Domain>* domain, std::string* error,
                                      const Credentials* credentials = nullptr);

}  // namespace corral::net
