// DDS Security credentials checked and turned into participant QoS.
#include "corral/net/security.h"

#include <unistd.h>

#include <openssl/pem.h>
#include <openssl/pkcs7.h>

#include "openssl_util.h"

namespace corral::net {
namespace {

namespace fs = std::filesystem;

constexpr const char* kHint = " (`corral keys TEAM.yaml --out DIR` makes a team's credentials)";

bool Readable(const fs::path& path, std::string* error) {
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    *error = path.string() + ": missing" + kHint;
    return false;
  }
  if (!fs::is_regular_file(path, ec) || ::access(path.c_str(), R_OK) != 0) {
    *error = path.string() + ": not a readable file";
    return false;
  }
  return true;
}

ssl::Bio OpenFile(const fs::path& path) { return ssl::Bio(BIO_new_file(path.c_str(), "r")); }

std::optional<ssl::Cert> ReadCertificate(const fs::path& path, std::string* error) {
  ssl::Bio in = OpenFile(path);
  ssl::Cert cert(in ? PEM_read_bio_X509(in.get(), nullptr, nullptr, nullptr) : nullptr);
  if (!cert) {
    *error = path.string() + ": not a PEM certificate: " + ssl::LastError();
    return std::nullopt;
  }
  return cert;
}

// Whether `path` is an S/MIME document (governance or permissions) signed by
// `ca` itself, with its content unchanged since: the signer is looked for
// among `ca` alone (PKCS7_NOINTERN), so a document signed by any other
// certificate, even one it carries, is refused.
bool SignedBy(const fs::path& path, const fs::path& ca_path, X509* ca, std::string* error) {
  ssl::Bio in = OpenFile(path);
  BIO* content = nullptr;
  ssl::Pkcs7 p7(in ? SMIME_read_PKCS7(in.get(), &content) : nullptr);
  ssl::Bio content_holder(content);
  if (!p7) {
    *error = path.string() + ": not an S/MIME signed document: " + ssl::LastError();
    return false;
  }
  ssl::Store store(X509_STORE_new());
  STACK_OF(X509)* signers = sk_X509_new_null();
  ssl::Bio sink(BIO_new(BIO_s_null()));
  const bool ok = store && signers && sink && sk_X509_push(signers, ca) > 0 &&
                  PKCS7_verify(p7.get(), signers, store.get(), content, sink.get(),
                               PKCS7_NOINTERN | PKCS7_NOVERIFY) == 1;
  sk_X509_free(signers);
  if (!ok) {
    *error = path.string() + ": not signed by " + ca_path.string() +
             " (signed by another CA, or altered since): " + ssl::LastError();
    return false;
  }
  return true;
}

}  // namespace

std::string RobotIdentity(int id) { return "robot" + std::to_string(id); }

std::vector<fs::path> SecurityPlugins() {
  return {CORRAL_DDS_SECURITY_AUTH, CORRAL_DDS_SECURITY_AC, CORRAL_DDS_SECURITY_CRYPTO};
}

std::optional<Credentials> Credentials::Find(const fs::path& dir, const std::string& name,
                                             std::string* error) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    *error = dir.string() + ": no such credentials folder" + kHint;
    return std::nullopt;
  }
  const fs::path root = fs::absolute(dir, ec).lexically_normal();
  if (!fs::is_directory(root / name, ec)) {
    *error = (root / name).string() + ": no such identity in the credentials folder" + kHint;
    return std::nullopt;
  }
  Credentials c;
  c.ca = root / "ca.pem";
  c.governance = root / "governance.p7s";
  c.certificate = root / name / "cert.pem";
  c.private_key = root / name / "key.pem";
  c.permissions = root / name / "permissions.p7s";
  for (const fs::path& p : {c.ca, c.governance, c.certificate, c.private_key, c.permissions}) {
    if (!Readable(p, error)) return std::nullopt;
  }
  for (const fs::path& p : SecurityPlugins()) {
    if (!fs::exists(p, ec)) {
      *error = p.string() + ": the DDS Security plugin is missing (Debian: libddsc0debian)";
      return std::nullopt;
    }
  }
  // DDS would refuse these only with a bare error code; say which file is wrong.
  auto ca = ReadCertificate(c.ca, error);
  auto cert = ca ? ReadCertificate(c.certificate, error) : std::nullopt;
  if (!cert) return std::nullopt;
  ssl::Store store(X509_STORE_new());
  ssl::StoreContext context(X509_STORE_CTX_new());
  if (!store || !context || X509_STORE_add_cert(store.get(), ca->get()) != 1 ||
      X509_STORE_CTX_init(context.get(), store.get(), cert->get(), nullptr) != 1) {
    *error = c.certificate.string() + ": " + ssl::LastError();
    return std::nullopt;
  }
  if (X509_verify_cert(context.get()) != 1) {
    *error = c.certificate.string() + ": not a valid certificate of " + c.ca.string() + ": " +
             X509_verify_cert_error_string(X509_STORE_CTX_get_error(context.get()));
    return std::nullopt;
  }
  if (!SignedBy(c.governance, c.ca, ca->get(), error) ||
      !SignedBy(c.permissions, c.ca, ca->get(), error)) {
    return std::nullopt;
  }
  ssl::Bio key_in = OpenFile(c.private_key);
  ssl::Key key(key_in ? PEM_read_bio_PrivateKey(key_in.get(), nullptr, nullptr, nullptr) : nullptr);
  if (!key) {
    *error = c.private_key.string() + ": not an unencrypted PEM private key: " + ssl::LastError();
    return std::nullopt;
  }
  if (X509_check_private_key(cert->get(), key.get()) != 1) {
    ERR_clear_error();
    *error = c.private_key.string() + ": not the key of " + c.certificate.string();
    return std::nullopt;
  }
  return c;
}

std::vector<std::pair<std::string, std::string>> Credentials::Properties() const {
  const std::vector<fs::path> plugins = SecurityPlugins();
  auto uri = [](const fs::path& p) { return "file:" + p.string(); };
  return {
      {"dds.sec.auth.library.path", plugins[0].string()},
      {"dds.sec.auth.library.init", "init_authentication"},
      {"dds.sec.auth.library.finalize", "finalize_authentication"},
      {"dds.sec.access.library.path", plugins[1].string()},
      {"dds.sec.access.library.init", "init_access_control"},
      {"dds.sec.access.library.finalize", "finalize_access_control"},
      {"dds.sec.crypto.library.path", plugins[2].string()},
      {"dds.sec.crypto.library.init", "init_crypto"},
      {"dds.sec.crypto.library.finalize", "finalize_crypto"},
      {"dds.sec.auth.identity_ca", uri(ca)},
      {"dds.sec.auth.identity_certificate", uri(certificate)},
      {"dds.sec.auth.private_key", uri(private_key)},
      {"dds.sec.access.permissions_ca", uri(ca)},
      {"dds.sec.access.governance", uri(governance)},
      {"dds.sec.access.permissions", uri(permissions)},
  };
}

void Credentials::Apply(dds_qos_t* qos) const {
  for (const auto& [name, value] : Properties()) dds_qset_prop(qos, name.c_str(), value.c_str());
}

}  // namespace corral::net
