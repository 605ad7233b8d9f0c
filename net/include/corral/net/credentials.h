// A team's DDS Security credentials made with OpenSSL (libcrypto): a team CA,
// a certificate and key per robot (and for `corral world` and `corral
// monitor`), and the
// governance and permissions documents signed by the CA as S/MIME, the folder
// layout of security.h.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace corral::net {

struct TeamCredentialsOptions {
  std::vector<int> robots;  // ids >= 1, unique; a robot<ID> identity each
  bool world = true;        // an identity for `corral world`, the simulator
  bool monitor = true;      // a subscribe-only identity for `corral monitor`
  int days = 365;           // validity of the certificates and permissions [days]
  // Backdates every validity so clocks a little behind still accept them.
  std::chrono::seconds backdate{3600};

  bool IsValid(std::string* error) const;
};

// The governance document: on domains kSecureDomainMin..kSecureDomainMax,
// only authenticated participants with permissions may join; discovery,
// liveliness and the corral/* topics' submessages and payloads are encrypted
// and authenticated (AES-GCM), readers and writers access-controlled.
std::string GovernanceXml();

// The topics identity `name` may publish: a robot its observations, estimate,
// status, velocity command and camera images; the world its truth; others
// none.
std::vector<std::string> PublishedTopics(const std::string& name);

// The permissions document of the identity whose certificate subject is
// `subject` (RFC 2253): on the same domains, publish `publish` and subscribe
// corral/*, everything else denied; valid from `not_before` to `not_after`.
std::string PermissionsXml(const std::string& grant, const std::string& subject,
                           const std::vector<std::string>& publish,
                           std::chrono::system_clock::time_point not_before,
                           std::chrono::system_clock::time_point not_after);

// Writes the team's credentials folder `dir` (security.h's layout) at once:
// everything goes into a fresh folder beside it, renamed to `dir` when
// complete. An existing `dir` is refused unless `force` (then replaced).
// Private keys are 0600, the folder 0700. False with *error (naming the file
// and reason) when nothing was written.
bool WriteTeamCredentials(const std::filesystem::path& dir, const TeamCredentialsOptions& options,
                          bool force, std::string* error);

}  // namespace corral::net
