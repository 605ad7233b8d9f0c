// DDS Security (OMG DDS Security 1.1: PKI authentication, access control,
// AES-GCM encryption) with the Cyclone DDS builtin plugins, from a team's
// credentials folder as `corral keys` writes it:
//
//   DIR/ca.pem, DIR/ca_key.pem          the team CA (identity and permissions CA)
//   DIR/governance.xml, governance.p7s  the domain rules, signed by the CA
//   DIR/<NAME>/cert.pem, key.pem        an identity: robot<ID>, world or monitor
//   DIR/<NAME>/permissions.xml, .p7s    its grants, signed by the CA
//
// A robot needs ca.pem, governance.p7s and its own folder; ca_key.pem stays
// with whoever makes the credentials.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <dds/dds.h>

namespace corral::net {

// The topics the governance protects and every identity may subscribe to;
// each identity publishes only its own (credentials.h).
inline constexpr const char* kSecureTopics = "corral/*";
// The domain ids the governance and permissions cover: all that Cyclone's
// access control parses (0-230; the tools' `--domain` takes up to 232).
inline constexpr uint32_t kSecureDomainMin = 0;
inline constexpr uint32_t kSecureDomainMax = 230;

// The identity folder of robot `id` ("robot<ID>"), of `corral world` (the
// simulator: the only one that may publish the world's truth) and of
// `corral monitor` and `corral record` (they publish nothing).
std::string RobotIdentity(int id);
inline constexpr const char* kWorldIdentity = "world";
inline constexpr const char* kMonitorIdentity = "monitor";

// One identity's files in a credentials folder, as absolute paths.
struct Credentials {
  std::filesystem::path ca;           // DIR/ca.pem
  std::filesystem::path governance;   // DIR/governance.p7s
  std::filesystem::path certificate;  // DIR/NAME/cert.pem
  std::filesystem::path private_key;  // DIR/NAME/key.pem
  std::filesystem::path permissions;  // DIR/NAME/permissions.p7s

  // The files of identity `name` in `dir`, checked before DDS sees them: each
  // present and readable, the certificate signed by ca.pem and valid now, the
  // key its own, governance.p7s and permissions.p7s signed by ca.pem and
  // unchanged since, and the plugins installed. Nothing, with *error naming the
  // file and the reason, otherwise.
  static std::optional<Credentials> Find(const std::filesystem::path& dir, const std::string& name,
                                         std::string* error);

  // The participant QoS properties that turn DDS Security on: the three
  // plugins (by full path: Debian keeps them off the library path) and
  // these files as file: URIs.
  std::vector<std::pair<std::string, std::string>> Properties() const;
  // Sets Properties() on a participant QoS.
  void Apply(dds_qos_t* qos) const;
};

// Where this build found the Cyclone DDS security plugins (auth, access
// control, crypto).
std::vector<std::filesystem::path> SecurityPlugins();

}  // namespace corral::net
