// `--security DIR` of the commands that join DDS (node, monitor).
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>

#include "corral/net/security.h"

namespace corral {

// Identity `name`'s credentials from `dir` into *credentials (nothing when
// `dir` is absent); false, with the reason on `err`, when they cannot be used
// on `domain`.
inline bool LoadCredentials(const std::optional<std::filesystem::path>& dir,
                            const std::string& name, uint32_t domain,
                            std::optional<net::Credentials>* credentials, std::ostream& err) {
  if (!dir) return true;
  if (domain < net::kSecureDomainMin || domain > net::kSecureDomainMax) {
    err << "--domain " << domain << ": the governance covers domains " << net::kSecureDomainMin
        << "-" << net::kSecureDomainMax << " only\n";
    return false;
  }
  std::string error;
  *credentials = net::Credentials::Find(*dir, name, &error);
  if (!*credentials) err << "--security: " << error << "\n";
  return credentials->has_value();
}

}  // namespace corral
