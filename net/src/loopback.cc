// Cyclone DDS configuration for one machine.
#include "corral/net/loopback.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "corral/net/qos.h"

namespace corral::net {

std::string LoopbackConfig(const LoopbackOptions& o) {
  // The tag goes into XML text unescaped.
  const bool tag_ok = std::all_of(o.tag.begin(), o.tag.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.';
  });
  if (!tag_ok || o.max_processes < 1 || o.participant_lease.count() <= 0) {
    std::fprintf(
        stderr,
        "corral::net::LoopbackConfig: tag \"%s\" must be letters, digits, '-', '_' or '.', "
        "max_processes >= 1 and participant_lease > 0\n",
        o.tag.c_str());
    std::abort();
  }
  std::ostringstream xml;
  // Unicast discovery needs a participant index per process; Cyclone then
  // sends SPDP to each index up to MaxAutoParticipantIndex on the peer.
  xml << "<CycloneDDS><Domain>"
      << "<General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
      << "<AllowMulticast>false</AllowMulticast></General>"
      << "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
      << "<MaxAutoParticipantIndex>" << o.max_processes - 1 << "</MaxAutoParticipantIndex>"
      << "<Peers><Peer address=\"127.0.0.1\"/></Peers>";
  if (!o.tag.empty()) xml << "<Tag>" << o.tag << "</Tag>";
  xml << "<LeaseDuration>" << o.participant_lease.count() << "ms</LeaseDuration>"
      << "</Discovery></Domain></CycloneDDS>";
  return xml.str();
}

uint32_t TestDomainId(int salt) {
  return 1 + static_cast<uint32_t>(
                 (static_cast<unsigned>(getpid()) * 31u + static_cast<unsigned>(salt)) % 200u);
}

std::string TestTag(int salt) {
  return "corral-test-" + std::to_string(getpid()) + "-" + std::to_string(salt);
}

std::optional<Participant> JoinDomain(uint32_t domain_id,
                                      const std::optional<std::string>& loopback_tag,
                                      std::optional<Domain>* domain, std::string* error,
                                      const Credentials* credentials) {
  if (loopback_tag) {
    LoopbackOptions loopback;
    loopback.tag = *loopback_tag;
    *domain = Domain::Create(domain_id, LoopbackConfig(loopback), error);
    if (!*domain) return std::nullopt;
  }
  if (!credentials) return Participant::Create(domain_id, error);
  Qos qos;
  credentials->Apply(qos.get());
  auto participant = Participant::Create(domain_id, error, qos.get());
  // Cyclone says only "Error"; its log (CYCLONEDDS_URI tracing) says why.
  if (!participant && error) {
    *error += " with the credentials " + credentials->certificate.string() +
              " (Cyclone DDS's trace, <Tracing><Category>security</Category>, names the cause)";
  }
  return participant;
}

}  // namespace corral::net
