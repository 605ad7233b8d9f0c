// A team's DDS Security credentials, made with libcrypto.
#include "corral/net/credentials.h"

#include <fcntl.h>
#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <optional>
#include <set>
#include <sstream>
#include <system_error>

#include <openssl/bn.h>
#include <openssl/pem.h>
#include <openssl/x509v3.h>

#include "corral/net/security.h"
#include "corral/net/topics.h"
#include "openssl_util.h"

namespace corral::net {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::system_clock;

constexpr const char* kOrganization = "Corral";

// "YYYY-MM-DDTHH:MM:SS" in UTC, the permissions document's date form.
std::string XmlDate(Clock::time_point t) {
  const std::time_t s = Clock::to_time_t(t);
  std::tm tm{};
  gmtime_r(&s, &tm);
  char text[32];
  std::strftime(text, sizeof(text), "%Y-%m-%dT%H:%M:%S", &tm);
  return text;
}

std::string XmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string DomainsXml(const std::string& indent) {
  std::ostringstream xml;
  xml << indent << "<domains><id_range><min>" << kSecureDomainMin << "</min><max>"
      << kSecureDomainMax << "</max></id_range></domains>\n";
  return xml.str();
}

// A P-256 key: DDS Security's builtin authentication takes RSA-2048 or
// EC-prime256v1, and EC keys are made in a millisecond.
std::optional<ssl::Key> MakeKey(std::string* error) {
  ssl::Key key(EVP_EC_gen("P-256"));
  if (!key) *error = "making a P-256 key: " + ssl::LastError();
  return key ? std::optional<ssl::Key>(std::move(key)) : std::nullopt;
}

bool AddExtension(X509* cert, X509* issuer, int nid, const char* value) {
  X509V3_CTX ctx;
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value);
  if (!ext) return false;
  const bool ok = X509_add_ext(cert, ext, -1) == 1;
  X509_EXTENSION_free(ext);
  return ok;
}

// A certificate for `key` named CN=`common_name`,O=Corral, valid from
// `not_before` for `days`, signed by (issuer, issuer_key); self-signed (the
// CA) when issuer is null.
std::optional<ssl::Cert> MakeCertificate(const std::string& common_name, EVP_PKEY* key,
                                         X509* issuer, EVP_PKEY* issuer_key, long backdate_s,
                                         int days, std::string* error) {
  ssl::Cert cert(X509_new());
  const bool ca = issuer == nullptr;
  X509_NAME* name = X509_get_subject_name(cert.get());
  // A random 127-bit serial, so two runs never issue the same one.
  std::unique_ptr<BIGNUM, ssl::Deleter<BIGNUM, BN_free>> serial(BN_new());
  bool ok = X509_set_version(cert.get(), X509_VERSION_3) == 1 && serial &&
            BN_rand(serial.get(), 127, BN_RAND_TOP_ANY, BN_RAND_BOTTOM_ANY) == 1 &&
            BN_to_ASN1_INTEGER(serial.get(), X509_get_serialNumber(cert.get())) &&
            X509_gmtime_adj(X509_getm_notBefore(cert.get()), -backdate_s) &&
            X509_time_adj_ex(X509_getm_notAfter(cert.get()), days, 0, nullptr) &&
            X509_set_pubkey(cert.get(), key) == 1 &&
            X509_NAME_add_entry_by_txt(name, "O", MBSTRING_UTF8,
                                       reinterpret_cast<const unsigned char*>(kOrganization), -1,
                                       -1, 0) == 1 &&
            X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_UTF8,
                                       reinterpret_cast<const unsigned char*>(common_name.c_str()),
                                       -1, -1, 0) == 1 &&
            X509_set_issuer_name(cert.get(), ca ? name : X509_get_subject_name(issuer)) == 1;
  X509* signer = ca ? cert.get() : issuer;
  ok = ok && AddExtension(cert.get(), signer, NID_subject_key_identifier, "hash");
  if (ca) {
    ok = ok && AddExtension(cert.get(), signer, NID_basic_constraints, "critical,CA:TRUE") &&
         // digitalSignature too: the CA signs governance and permissions,
         // and S/MIME verification checks the signer's key usage.
         AddExtension(cert.get(), signer, NID_key_usage,
                      "critical,keyCertSign,cRLSign,digitalSignature");
  } else {
    ok =
        ok && AddExtension(cert.get(), signer, NID_basic_constraints, "critical,CA:FALSE") &&
        AddExtension(cert.get(), signer, NID_key_usage, "critical,digitalSignature,keyAgreement") &&
        AddExtension(cert.get(), signer, NID_authority_key_identifier, "keyid:always");
  }
  ok = ok && X509_sign(cert.get(), ca ? key : issuer_key, EVP_sha256()) > 0;
  if (!ok) {
    *error = "making the certificate of " + common_name + ": " + ssl::LastError();
    return std::nullopt;
  }
  return cert;
}

// `text` signed by the CA as S/MIME multipart/signed, the signature detached
// and the content canonical text (CRLF), the signer's certificate included:
// what DDS Security takes for governance and permissions (as `openssl smime
// -sign -text` makes it).
std::optional<std::string> SignSmime(const std::string& text, X509* ca, EVP_PKEY* ca_key,
                                     std::string* error) {
  const int flags = PKCS7_DETACHED | PKCS7_TEXT;
  ssl::Bio in = ssl::MemoryBio(text);
  ssl::Pkcs7 p7(PKCS7_sign(ca, ca_key, nullptr, in.get(), flags));
  // The detached content is written again, from a fresh reader.
  ssl::Bio again = ssl::MemoryBio(text);
  ssl::Bio out(BIO_new(BIO_s_mem()));
  if (!p7 || SMIME_write_PKCS7(out.get(), p7.get(), again.get(), flags) != 1) {
    *error = ssl::LastError();
    return std::nullopt;
  }
  return ssl::BioText(out.get());
}

std::string PemCertificate(X509* cert) {
  ssl::Bio out(BIO_new(BIO_s_mem()));
  PEM_write_bio_X509(out.get(), cert);
  return ssl::BioText(out.get());
}

// PKCS#8, unencrypted: the robot starts unattended; the file's mode guards it.
std::string PemPrivateKey(EVP_PKEY* key) {
  ssl::Bio out(BIO_new(BIO_s_mem()));
  PEM_write_bio_PrivateKey(out.get(), key, nullptr, nullptr, 0, nullptr, nullptr);
  return ssl::BioText(out.get());
}

// Creates `path` (it must not exist) with `mode` and writes `text`.
bool WriteNew(const fs::path& path, const std::string& text, mode_t mode, std::string* error) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
  if (fd < 0) {
    *error = path.string() + ": cannot be created: " + std::strerror(errno);
    return false;
  }
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      *error = path.string() + ": cannot be written: " + std::strerror(errno);
      ::close(fd);
      return false;
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    *error = path.string() + ": cannot be written: " + std::strerror(errno);
    return false;
  }
  return true;
}

// A hidden name beside `target`: PARENT/.NAME<suffix>.
std::string Beside(const fs::path& target, const char* suffix) {
  std::string name = ".";
  name += target.filename().string();
  name += suffix;
  return (target.parent_path() / name).string();
}

// Everything into `tmp` (an empty folder).
bool WriteAll(const fs::path& tmp, const TeamCredentialsOptions& o, std::string* error) {
  const auto now = Clock::now();
  const auto not_before = now - o.backdate;
  const auto not_after = now + std::chrono::hours(24) * o.days;
  const long backdate_s = static_cast<long>(o.backdate.count());

  auto ca_key = MakeKey(error);
  if (!ca_key) return false;
  auto ca =
      MakeCertificate("Corral team CA", ca_key->get(), nullptr, nullptr, backdate_s, o.days, error);
  if (!ca) return false;
  const std::string governance = GovernanceXml();
  auto governance_p7s = SignSmime(governance, ca->get(), ca_key->get(), error);
  if (!governance_p7s) {
    *error = "signing governance.xml: " + *error;
    return false;
  }
  if (!WriteNew(tmp / "ca.pem", PemCertificate(ca->get()), 0644, error) ||
      !WriteNew(tmp / "ca_key.pem", PemPrivateKey(ca_key->get()), 0600, error) ||
      !WriteNew(tmp / "governance.xml", governance, 0644, error) ||
      !WriteNew(tmp / "governance.p7s", *governance_p7s, 0644, error)) {
    return false;
  }

  std::vector<std::string> identities;
  for (int id : o.robots) identities.push_back(RobotIdentity(id));
  if (o.world) identities.push_back(kWorldIdentity);
  if (o.monitor) identities.push_back(kMonitorIdentity);
  for (const std::string& name : identities) {
    const fs::path folder = tmp / name;
    std::error_code ec;
    if (!fs::create_directory(folder, ec)) {
      *error = folder.string() + ": cannot be created: " + ec.message();
      return false;
    }
    auto key = MakeKey(error);
    if (!key) return false;
    auto cert =
        MakeCertificate(name, key->get(), ca->get(), ca_key->get(), backdate_s, o.days, error);
    if (!cert) return false;
    const std::string permissions = PermissionsXml(name, ssl::SubjectName(cert->get()),
                                                   PublishedTopics(name), not_before, not_after);
    auto permissions_p7s = SignSmime(permissions, ca->get(), ca_key->get(), error);
    if (!permissions_p7s) {
      *error = "signing " + name + "/permissions.xml: " + *error;
      return false;
    }
    if (!WriteNew(folder / "cert.pem", PemCertificate(cert->get()), 0644, error) ||
        !WriteNew(folder / "key.pem", PemPrivateKey(key->get()), 0600, error) ||
        !WriteNew(folder / "permissions.xml", permissions, 0644, error) ||
        !WriteNew(folder / "permissions.p7s", *permissions_p7s, 0644, error)) {
      return false;
    }
  }
  return true;
}

}  // namespace

bool TeamCredentialsOptions::IsValid(std::string* error) const {
  if (robots.empty()) {
    *error = "no robots";
    return false;
  }
  if (std::set<int>(robots.begin(), robots.end()).size() != robots.size() ||
      *std::min_element(robots.begin(), robots.end()) < 1) {
    *error = "robot ids must be unique and >= 1";
    return false;
  }
  if (days < 1 || days > 36500) {
    *error = "days must be in [1, 36500], not " + std::to_string(days);
    return false;
  }
  if (backdate.count() < 0) {
    *error = "backdate must be >= 0";
    return false;
  }
  return true;
}

std::string GovernanceXml() {
  std::ostringstream xml;
  xml << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
         "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/"
         "omg_shared_ca_governance.xsd\">\n"
      << "  <domain_access_rules>\n"
      << "    <domain_rule>\n"
      << DomainsXml("      ")
      << "      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
      << "      <enable_join_access_control>true</enable_join_access_control>\n"
      << "      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>\n"
      << "      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>\n"
      // Submessages are encrypted per topic below; the whole message again
      // would only cost time.
      << "      <rtps_protection_kind>NONE</rtps_protection_kind>\n"
      << "      <topic_access_rules>\n"
      << "        <topic_rule>\n"
      << "          <topic_expression>" << kSecureTopics << "</topic_expression>\n"
      << "          <enable_discovery_protection>true</enable_discovery_protection>\n"
      << "          <enable_liveliness_protection>true</enable_liveliness_protection>\n"
      << "          <enable_read_access_control>true</enable_read_access_control>\n"
      << "          <enable_write_access_control>true</enable_write_access_control>\n"
      << "          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>\n"
      << "          <data_protection_kind>ENCRYPT</data_protection_kind>\n"
      << "        </topic_rule>\n"
      << "      </topic_access_rules>\n"
      << "    </domain_rule>\n"
      << "  </domain_access_rules>\n"
      << "</dds>\n";
  return xml.str();
}

std::vector<std::string> PublishedTopics(const std::string& name) {
  if (name == kWorldIdentity) return {TopicTraits<corral_WorldTruth>::kName};
  if (name.rfind("robot", 0) == 0) {
    return {TopicTraits<corral_Observations>::kName, TopicTraits<corral_TeamEstimate>::kName,
            TopicTraits<corral_RobotStatus>::kName, TopicTraits<corral_VelocityCommand>::kName,
            TopicTraits<corral_CameraImage>::kName};
  }
  return {};
}

std::string PermissionsXml(const std::string& grant, const std::string& subject,
                           const std::vector<std::string>& publish, Clock::time_point not_before,
                           Clock::time_point not_after) {
  std::ostringstream xml;
  xml << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
         "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/"
         "omg_shared_ca_permissions.xsd\">\n"
      << "  <permissions>\n"
      << "    <grant name=\"" << XmlEscape(grant) << "\">\n"
      << "      <subject_name>" << XmlEscape(subject) << "</subject_name>\n"
      << "      <validity>\n"
      << "        <not_before>" << XmlDate(not_before) << "</not_before>\n"
      << "        <not_after>" << XmlDate(not_after) << "</not_after>\n"
      << "      </validity>\n"
      << "      <allow_rule>\n"
      << DomainsXml("        ");
  if (!publish.empty()) {
    xml << "        <publish><topics>";
    for (const std::string& topic : publish) xml << "<topic>" << XmlEscape(topic) << "</topic>";
    xml << "</topics></publish>\n";
  }
  xml << "        <subscribe><topics><topic>" << kSecureTopics << "</topic></topics></subscribe>\n"
      << "      </allow_rule>\n"
      << "      <default>DENY</default>\n"
      << "    </grant>\n"
      << "  </permissions>\n"
      << "</dds>\n";
  return xml.str();
}

bool WriteTeamCredentials(const fs::path& dir, const TeamCredentialsOptions& options, bool force,
                          std::string* error) {
  std::string why;
  if (!options.IsValid(&why)) {
    *error = dir.string() + ": " + why;
    return false;
  }
  std::error_code ec;
  const bool exists = fs::symlink_status(dir, ec).type() != fs::file_type::not_found;
  if (exists && !force) {
    *error = dir.string() + ": exists; pass --force to replace it";
    return false;
  }
  if (exists && !fs::is_directory(fs::symlink_status(dir, ec))) {
    *error = dir.string() + ": exists and is not a folder";
    return false;
  }
  const fs::path absolute = fs::absolute(dir, ec).lexically_normal();
  const fs::path target = absolute.has_filename() ? absolute : absolute.parent_path();
  const fs::path parent = target.parent_path();
  if (!fs::is_directory(parent, ec)) {
    *error = parent.string() + ": no such folder (for " + dir.string() + ")";
    return false;
  }
  // mkdtemp's folder is 0700: nobody else sees the keys while they are written.
  std::string pattern = Beside(target, ".tmp-XXXXXX");
  if (!mkdtemp(pattern.data())) {
    *error = pattern + ": cannot be created: " + std::strerror(errno);
    return false;
  }
  const fs::path tmp = pattern;
  if (!WriteAll(tmp, options, error)) {
    fs::remove_all(tmp, ec);
    return false;
  }
  // Replacing: the old folder steps aside first, so `dir` is always either
  // the old credentials or the new ones.
  std::optional<fs::path> old;
  if (exists) {
    std::string aside = Beside(target, ".old-XXXXXX");
    if (!mkdtemp(aside.data()) || ::rename(target.c_str(), aside.c_str()) != 0) {
      *error = target.string() + ": cannot be replaced: " + std::strerror(errno);
      fs::remove_all(tmp, ec);
      return false;
    }
    old = aside;
  }
  if (::rename(tmp.c_str(), target.c_str()) != 0) {
    *error = target.string() + ": cannot be created: " + std::strerror(errno);
    if (old) ::rename(old->c_str(), target.c_str());
    fs::remove_all(tmp, ec);
    return false;
  }
  if (old) fs::remove_all(*old, ec);
  return true;
}

}  // namespace corral::net
