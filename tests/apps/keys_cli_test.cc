// `corral keys`: every certificate verifies against the team CA and the
// signed documents verify as S/MIME against it with the XML beside them as
// content (checked here with libcrypto, independently of the writer); bad
// input writes nothing; `corral node` and `corral monitor` refuse missing or
// invalid credentials with the file's name, and the monitor joins with valid
// ones.
#include <sys/stat.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>

#include "command_test.h"
#include "corral/net/loopback.h"
#include "file_edit.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const fs::path kSample = fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";

constexpr const char* kTeam = R"(name: keys-3
object: {polygon: [[0.3, 0], [-0.15, 0.26], [-0.15, -0.26]], pose: [0, 0, 0]}
robots:
  - {id: 4, pose: [0.55, 0.0, 0.0], footprint: point}
  - {id: 2, pose: [-0.3, 0.5, 1.0], footprint: point}
  - {id: 7, pose: [-0.3, -0.5, 2.0], footprint: point}
)";

using testing::ReadText;

std::string WithoutCr(std::string s) {
  s.erase(std::remove(s.begin(), s.end(), '\r'), s.end());
  return s;
}

struct StoreFree {
  void operator()(X509_STORE* s) const { X509_STORE_free(s); }
};
struct CertFree {
  void operator()(X509* c) const { X509_free(c); }
};
using StorePtr = std::unique_ptr<X509_STORE, StoreFree>;
using CertPtr = std::unique_ptr<X509, CertFree>;

CertPtr ReadCert(const fs::path& path) {
  FILE* f = std::fopen(path.c_str(), "r");
  if (!f) return nullptr;
  CertPtr cert(PEM_read_X509(f, nullptr, nullptr, nullptr));
  std::fclose(f);
  return cert;
}

StorePtr TrustOnly(const fs::path& ca) {
  StorePtr store(X509_STORE_new());
  CertPtr cert = ReadCert(ca);
  if (!cert || X509_STORE_add_cert(store.get(), cert.get()) != 1) return nullptr;
  return store;
}

bool VerifiesAgainst(X509_STORE* store, X509* cert) {
  X509_STORE_CTX* ctx = X509_STORE_CTX_new();
  const bool ok = X509_STORE_CTX_init(ctx, store, cert, nullptr) == 1 && X509_verify_cert(ctx) == 1;
  X509_STORE_CTX_free(ctx);
  return ok;
}

// The content of an S/MIME signed document when its signature verifies
// against `store` (text mode, as DDS Security reads it); nullopt otherwise.
std::optional<std::string> VerifiedContent(X509_STORE* store, const std::string& smime) {
  BIO* in = BIO_new_mem_buf(smime.data(), static_cast<int>(smime.size()));
  BIO* content = nullptr;
  PKCS7* p7 = SMIME_read_PKCS7(in, &content);
  BIO* out = BIO_new(BIO_s_mem());
  std::optional<std::string> text;
  if (p7 && content && PKCS7_verify(p7, nullptr, store, content, out, PKCS7_TEXT) == 1) {
    char* data = nullptr;
    const long n = BIO_get_mem_data(out, &data);
    text = std::string(data, static_cast<size_t>(n));
  }
  BIO_free(out);
  BIO_free(content);
  PKCS7_free(p7);
  BIO_free(in);
  return text;
}

std::string CommonName(X509* cert) {
  char cn[256] = {};
  X509_NAME_get_text_by_NID(X509_get_subject_name(cert), NID_commonName, cn, sizeof(cn));
  return cn;
}

std::string Rfc2253(X509* cert) {
  BIO* out = BIO_new(BIO_s_mem());
  X509_NAME_print_ex(out, X509_get_subject_name(cert), 0, XN_FLAG_RFC2253);
  char* data = nullptr;
  const long n = BIO_get_mem_data(out, &data);
  std::string s(data, static_cast<size_t>(n));
  BIO_free(out);
  return s;
}

unsigned Mode(const fs::path& path) {
  struct stat st {};
  ::stat(path.c_str(), &st);
  return st.st_mode & 0777;
}

// The names in a folder (temporary folders beside DIR would show here).
std::set<std::string> Names(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
  return names;
}

class KeysTest : public testing::CommandTest {
 protected:
  void SetUp() override {
    CommandTest::SetUp();
    std::ofstream(root_ / "team.yaml") << kTeam;
  }
  int Keys(const fs::path& out, std::vector<std::string> more = {}) {
    std::vector<std::string> args = {"keys", (root_ / "team.yaml").string(), "--out", out.string()};
    args.insert(args.end(), more.begin(), more.end());
    return Run(args);
  }
};

TEST_F(KeysTest, CertificatesAndSignedDocumentsVerifyAgainstTheCa) {
  const fs::path dir = root_ / "keys";
  ASSERT_EQ(Keys(dir, {"--days", "30"}), kExitOk) << err_.str();
  EXPECT_THAT(out_.str(), HasSubstr("robot2, robot4, robot7"));
  EXPECT_EQ(Names(root_), (std::set<std::string>{"keys", "team.yaml"})) << "temporaries left";
  EXPECT_EQ(Names(dir),
            (std::set<std::string>{"ca.pem", "ca_key.pem", "governance.xml", "governance.p7s",
                                   "robot2", "robot4", "robot7", "world", "monitor"}));
  EXPECT_EQ(Mode(dir / "ca_key.pem"), 0600u);
  StorePtr store = TrustOnly(dir / "ca.pem");
  ASSERT_TRUE(store);

  // A second run: another CA, which nothing of the first may verify against.
  const fs::path other = root_ / "other";
  ASSERT_EQ(Keys(other), kExitOk) << err_.str();
  StorePtr other_store = TrustOnly(other / "ca.pem");
  ASSERT_TRUE(other_store);

  const std::string governance = ReadText(dir / "governance.xml");
  EXPECT_THAT(governance, HasSubstr("<allow_unauthenticated_participants>false<"));
  EXPECT_THAT(governance, HasSubstr("<enable_join_access_control>true<"));
  EXPECT_THAT(governance, HasSubstr("<topic_expression>corral/*<"));
  EXPECT_THAT(governance, HasSubstr("<data_protection_kind>ENCRYPT<"));
  EXPECT_THAT(governance, HasSubstr("<min>0</min><max>230</max>"));
  const std::string governance_p7s = ReadText(dir / "governance.p7s");
  EXPECT_THAT(governance_p7s, HasSubstr("multipart/signed"));
  const auto content = VerifiedContent(store.get(), governance_p7s);
  ASSERT_TRUE(content) << "governance.p7s does not verify against ca.pem";
  EXPECT_EQ(WithoutCr(*content), governance);
  EXPECT_FALSE(VerifiedContent(other_store.get(), governance_p7s)) << "verified by another CA";
  // One character of the signed XML changed: the signature must fail.
  std::string tampered = governance_p7s;
  const size_t at = tampered.find("<allow_unauthenticated_participants>false");
  ASSERT_NE(at, std::string::npos);
  tampered.replace(at + 36, 5, "true ");
  EXPECT_FALSE(VerifiedContent(store.get(), tampered)) << "a tampered governance verified";

  for (const std::string name : {"robot2", "robot4", "robot7", "world", "monitor"}) {
    SCOPED_TRACE(name);
    CertPtr cert = ReadCert(dir / name / "cert.pem");
    ASSERT_TRUE(cert);
    EXPECT_EQ(CommonName(cert.get()), name);
    EXPECT_TRUE(VerifiesAgainst(store.get(), cert.get()));
    EXPECT_FALSE(VerifiesAgainst(other_store.get(), cert.get()));
    int days = 0, seconds = 0;
    ASSERT_EQ(ASN1_TIME_diff(&days, &seconds, nullptr, X509_get0_notAfter(cert.get())), 1);
    // --days 30 from when it was made, a moment ago.
    const long left_s = days * 86400L + seconds;
    EXPECT_LE(left_s, 30 * 86400L);
    EXPECT_GT(left_s, 30 * 86400L - 60);

    FILE* f = std::fopen((dir / name / "key.pem").c_str(), "r");
    ASSERT_TRUE(f);
    EVP_PKEY* key = PEM_read_PrivateKey(f, nullptr, nullptr, nullptr);
    std::fclose(f);
    ASSERT_TRUE(key);
    EXPECT_EQ(X509_check_private_key(cert.get(), key), 1);
    EVP_PKEY_free(key);
    EXPECT_EQ(Mode(dir / name / "key.pem"), 0600u);

    const std::string permissions = ReadText(dir / name / "permissions.xml");
    EXPECT_THAT(permissions, HasSubstr("<subject_name>" + Rfc2253(cert.get()) + "</subject_name>"));
    // Each publishes its own topics only; every one subscribes to all.
    const std::string publish =
        name == "monitor" ? ""
        : name == "world"
            ? "<publish><topics><topic>corral/world_truth</topic></topics></publish>"
            : "<publish><topics><topic>corral/observations</topic><topic>corral/team_estimate"
              "</topic><topic>corral/status</topic><topic>corral/cmd_vel</topic><topic>"
              "corral/camera</topic></topics></publish>";
    if (publish.empty()) {
      EXPECT_EQ(permissions.find("<publish>"), std::string::npos);
    } else {
      EXPECT_THAT(permissions, HasSubstr(publish));
    }
    EXPECT_THAT(permissions, HasSubstr("<subscribe><topics><topic>corral/*</topic>"));
    const auto granted = VerifiedContent(store.get(), ReadText(dir / name / "permissions.p7s"));
    ASSERT_TRUE(granted) << "permissions.p7s does not verify against ca.pem";
    EXPECT_EQ(WithoutCr(*granted), permissions);
  }
}

TEST_F(KeysTest, BadInputIsRefusedAndWritesNothing) {
  const fs::path dir = root_ / "keys";
  EXPECT_EQ(Run({"keys", (root_ / "none.yaml").string(), "--out", dir.string()}), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("none.yaml"));
  std::ofstream(root_ / "empty.yaml") << "name: nobody\nobject: {polygon: [[1, 0], [0, 1], [-1, "
                                         "-1]], pose: [0, 0, 0]}\nrobots: []\n";
  EXPECT_EQ(Run({"keys", (root_ / "empty.yaml").string(), "--out", dir.string()}), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("empty.yaml"));
  EXPECT_THAT(err_.str(), HasSubstr("robots"));
  EXPECT_EQ(Names(root_), (std::set<std::string>{"team.yaml", "empty.yaml"}));

  fs::create_directory(dir);
  std::ofstream(dir / "mine.txt") << "not credentials";
  EXPECT_EQ(Keys(dir), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr(dir.string() + ": exists; pass --force"));
  EXPECT_EQ(Names(dir), (std::set<std::string>{"mine.txt"}));
  EXPECT_EQ(Keys(dir, {"--force"}), kExitOk) << err_.str();
  EXPECT_FALSE(fs::exists(dir / "mine.txt"));
  EXPECT_TRUE(fs::exists(dir / "robot4" / "permissions.p7s"));
  EXPECT_EQ(Names(root_), (std::set<std::string>{"team.yaml", "empty.yaml", "keys"}));
  EXPECT_NE(Keys(root_ / "short", {"--days", "0"}), kExitOk);
  EXPECT_THAT(err_.str(), HasSubstr("--days"));
  EXPECT_FALSE(fs::exists(root_ / "short"));
}

TEST_F(KeysTest, NodeAndMonitorRefuseMissingOrInvalidCredentials) {
  const fs::path none = root_ / "nowhere";
  EXPECT_EQ(Run({"monitor", "--security", none.string(), "--duration", "0.1"}), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("--security: " + none.string() + ": no such credentials"));
  EXPECT_EQ(Run({"node", "--id", "1", "--camera", "dataset:" + kSample.string(), "--security",
                 none.string()}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr(none.string() + ": no such credentials"));

  const fs::path dir = root_ / "keys";
  ASSERT_EQ(Run({"keys", (kSample / "team.yaml").string(), "--out", dir.string()}), kExitOk)
      << err_.str();
  EXPECT_EQ(Run({"monitor", "--security", dir.string(), "--domain", "231", "--duration", "0.1"}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("--domain 231: the governance covers domains 0-230"));
  fs::remove(dir / "robot1" / "cert.pem");
  EXPECT_EQ(Run({"node", "--id", "1", "--camera", "dataset:" + kSample.string(), "--security",
                 dir.string()}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr((dir / "robot1" / "cert.pem").string() + ": missing"));
  // Another team's monitor key.
  ASSERT_EQ(Keys(root_ / "other"), kExitOk) << err_.str();
  fs::copy_file(root_ / "other" / "monitor" / "key.pem", dir / "monitor" / "key.pem",
                fs::copy_options::overwrite_existing);
  EXPECT_EQ(Run({"monitor", "--security", dir.string(), "--duration", "0.1"}), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr((dir / "monitor" / "key.pem").string() + ": not the key of"));
}

TEST_F(KeysTest, MonitorJoinsWithItsCredentials) {
  const fs::path dir = root_ / "keys";
  ASSERT_EQ(Keys(dir), kExitOk) << err_.str();
  // Its subscribe-only permissions must still let it read both topics.
  EXPECT_EQ(
      Run({"monitor", "--security", dir.string(), "--domain", std::to_string(net::TestDomainId(91)),
           "--loopback", net::TestTag(91), "--duration", "0.3", "--json"}),
      kExitOk)
      << err_.str();
}

}  // namespace
}  // namespace corral
