// Cyclone DDS configuration for one machine.
#include "corral/net/loopback.h"

#include <unistd.h>

#include <sstream>

namespace corral::net {

std::string LoopbackConfig(const LoopbackOptions& o) {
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
  return 1 + static_cast<uint32_t>((static_cast<unsigned>(getpid()) * 31u +
                                    static_cast<unsigned>(salt)) %
                                   200u);
}

std::string TestTag(int salt) {
  return "corral-test-" + std::to_string(getpid()) + "-" + std::to_string(salt);
}

}  // namespace corral::net
