// DDS Security on a loopback domain of its own: credentials are checked
// before DDS sees them, and among five net_peer processes publishing and
// listening at once, the two robots of team A hear each other while a robot
// of team B (another CA) and two participants without security hear nothing
// of them and reach nothing of them; the two insecure ones still hear each
// other, so they were on the domain all along. Every wait is bounded.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "corral/net/credentials.h"
#include "corral/net/loopback.h"
#include "corral/net/qos.h"
#include "corral/net/security.h"
#include "net/child.h"

namespace corral::net {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;
using testing::Child;

class SecurityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("corral-security-" + std::to_string(::getpid()) + "-" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
    TeamCredentialsOptions options;
    options.robots = {1, 2, 3};
    std::string error;
    // Two runs for the same team: two CAs.
    ASSERT_TRUE(WriteTeamCredentials(team_a(), options, false, &error)) << error;
    ASSERT_TRUE(WriteTeamCredentials(team_b(), options, false, &error)) << error;
  }
  void TearDown() override { fs::remove_all(root_); }

  fs::path team_a() const { return root_ / "team-a"; }
  fs::path team_b() const { return root_ / "team-b"; }

  fs::path root_;
};

TEST_F(SecurityTest, FindNamesTheMissingOrWrongFile) {
  std::string error;
  EXPECT_FALSE(Credentials::Find(root_ / "nowhere", "robot1", &error));
  EXPECT_NE(error.find("nowhere: no such credentials folder"), std::string::npos) << error;
  EXPECT_FALSE(Credentials::Find(team_a(), "robot7", &error));
  EXPECT_NE(error.find("robot7: no such identity"), std::string::npos) << error;

  fs::remove(team_a() / "robot2" / "permissions.p7s");
  EXPECT_FALSE(Credentials::Find(team_a(), "robot2", &error));
  EXPECT_NE(error.find("robot2/permissions.p7s: missing"), std::string::npos) << error;

  // Team B's robot 1 in team A's folder: its certificate is not A's.
  fs::copy(team_b() / "robot1", team_a() / "robot9");
  EXPECT_FALSE(Credentials::Find(team_a(), "robot9", &error));
  EXPECT_NE(error.find("robot9/cert.pem: not a valid certificate of"), std::string::npos) << error;

  // A's robot 3 with B's robot 3 key.
  fs::copy_file(team_b() / "robot3" / "key.pem", team_a() / "robot3" / "key.pem",
                fs::copy_options::overwrite_existing);
  EXPECT_FALSE(Credentials::Find(team_a(), "robot3", &error));
  EXPECT_NE(error.find("robot3/key.pem: not the key of"), std::string::npos) << error;

  const auto ok = Credentials::Find(team_a(), "robot1", &error);
  ASSERT_TRUE(ok) << error;
  EXPECT_EQ(ok->ca, fs::absolute(team_a() / "ca.pem"));
  int files = 0;
  for (const auto& [name, value] : ok->Properties()) {
    if (value.rfind("file:", 0) != 0) continue;
    EXPECT_TRUE(fs::exists(value.substr(5))) << name << " = " << value;
    ++files;
  }
  EXPECT_EQ(files, 6);
}

// Governance and permissions signed by another CA, or altered after
// signing, are refused before DDS sees them, naming the file; the good
// identity still joins a secure domain.
TEST_F(SecurityTest, FindRefusesForeignOrTamperedSignedDocuments) {
  const int salt = ::testing::UnitTest::GetInstance()->random_seed() + 51;
  std::string error;
  // A's robot 1 certificate and key, but B's (validly signed, by the wrong
  // CA) permissions.
  fs::copy_file(team_b() / "robot1" / "permissions.p7s", team_a() / "robot1" / "permissions.p7s",
                fs::copy_options::overwrite_existing);
  EXPECT_FALSE(Credentials::Find(team_a(), "robot1", &error));
  EXPECT_NE(error.find("robot1/permissions.p7s: not signed by " +
                       fs::absolute(team_a() / "ca.pem").string()),
            std::string::npos)
      << error;
  // A's robot 2 permissions with one letter of the signed text changed.
  const fs::path permissions = team_a() / "robot2" / "permissions.p7s";
  std::string text;
  {
    std::ifstream in(permissions, std::ios::binary);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  const size_t deny = text.find("<default>DENY</default>");
  ASSERT_NE(deny, std::string::npos);
  text.replace(deny, 23, "<default>ALLOW</default");
  std::ofstream(permissions, std::ios::binary | std::ios::trunc) << text;
  EXPECT_FALSE(Credentials::Find(team_a(), "robot2", &error));
  EXPECT_NE(error.find("robot2/permissions.p7s: not signed by"), std::string::npos) << error;
  // B's governance in A's folder: every identity is refused, naming it.
  fs::copy_file(team_a() / "governance.p7s", root_ / "governance.p7s");
  fs::copy_file(team_b() / "governance.p7s", team_a() / "governance.p7s",
                fs::copy_options::overwrite_existing);
  EXPECT_FALSE(Credentials::Find(team_a(), "robot3", &error));
  EXPECT_NE(error.find("governance.p7s: not signed by"), std::string::npos) << error;
  // A file that is no S/MIME document at all.
  std::ofstream(team_a() / "governance.p7s", std::ios::trunc) << "not signed\n";
  EXPECT_FALSE(Credentials::Find(team_a(), "robot3", &error));
  EXPECT_NE(error.find("governance.p7s: not an S/MIME signed document"), std::string::npos)
      << error;
  // Put back, robot 3's own files join a secure domain.
  fs::copy_file(root_ / "governance.p7s", team_a() / "governance.p7s",
                fs::copy_options::overwrite_existing);
  const auto good = Credentials::Find(team_a(), "robot3", &error);
  ASSERT_TRUE(good) << error;
  Qos qos;
  good->Apply(qos.get());
  EXPECT_TRUE(Participant::Create(TestDomainId(salt), &error, qos.get())) << error;
}

// Permissions are per topic: a robot's grant lets it publish its own topics
// but not the world's truth, which only the world's identity may publish
// (else a robot could move the simulated world). Each in its own process:
// a process keeps its first participant's permissions.
TEST_F(SecurityTest, OnlyTheWorldMayPublishTheTruth) {
  const int salt = ::testing::UnitTest::GetInstance()->random_seed() + 53;
  auto truth_writer = [&](const std::string& identity) {
    Child peer({CORRAL_NET_PEER, "--domain", std::to_string(TestDomainId(salt)), "--tag",
                TestTag(salt), "--robot", "1", "--mode", "truth", "--security", team_a().string(),
                "--identity", identity});
    EXPECT_TRUE(peer.started());
    const auto status = peer.WaitExit(milliseconds(20000));
    EXPECT_TRUE(status) << identity << ": net_peer did not finish";
    return status.value_or(-1);
  };
  EXPECT_EQ(truth_writer("world"), 0);
  EXPECT_EQ(truth_writer("robot1"), 1);
  EXPECT_EQ(truth_writer("monitor"), 1);
}

// "heard 2:57 4:120" -> {2: 57, 4: 120}.
std::map<int, int> ParseHeard(const std::string& line) {
  std::istringstream in(line);
  std::string word;
  std::map<int, int> heard;
  in >> word;
  EXPECT_EQ(word, "heard") << line;
  while (in >> word) {
    const size_t colon = word.find(':');
    heard[std::stoi(word.substr(0, colon))] = std::stoi(word.substr(colon + 1));
  }
  return heard;
}

TEST_F(SecurityTest, OnlyTheTeamsRobotsHearEachOther) {
  const int salt = ::testing::UnitTest::GetInstance()->random_seed() + 52;
  const std::string domain = std::to_string(TestDomainId(salt));
  const std::string tag = TestTag(salt);
  constexpr int kRunMs = 3000;
  // Robot id -> credentials folder ("" = no security).
  const std::map<int, std::string> peers = {
      {1, team_a()}, {2, team_a()}, {3, team_b()}, {4, ""}, {5, ""}};
  std::map<int, std::unique_ptr<Child>> children;
  for (const auto& [robot, dir] : peers) {
    std::vector<std::string> args = {CORRAL_NET_PEER,
                                     "--domain",
                                     domain,
                                     "--tag",
                                     tag,
                                     "--robot",
                                     std::to_string(robot),
                                     "--mode",
                                     "probe",
                                     "--timeout-ms",
                                     std::to_string(kRunMs)};
    if (!dir.empty()) args.insert(args.end(), {"--security", dir});
    children[robot] = std::make_unique<Child>(args);
    ASSERT_TRUE(children[robot]->started());
  }
  std::map<int, std::map<int, int>> heard;
  std::string report;  // every peer's line, for the failure messages
  for (auto& [robot, child] : children) {
    const auto status = child->WaitExit(milliseconds(kRunMs + 8000));
    ASSERT_TRUE(status) << "net_peer " << robot << " did not finish";
    ASSERT_EQ(*status, 0) << "net_peer " << robot << " failed";
    const std::string line = child->Output();
    report += "robot " + std::to_string(robot) + ": " + line;
    heard[robot] = ParseHeard(line);
  }
  auto count = [&](int listener, int speaker) {
    const auto it = heard[listener].find(speaker);
    return it == heard[listener].end() ? 0 : it->second;
  };
  // At 50 Hz for 3 s, a matched peer is heard ~100 times; 10 leaves room for
  // discovery and the handshake.
  constexpr int kMatched = 10;
  EXPECT_GE(count(1, 2), kMatched) << report;
  EXPECT_GE(count(2, 1), kMatched) << report;
  EXPECT_GE(count(4, 5), kMatched) << report;
  EXPECT_GE(count(5, 4), kMatched) << report;
  for (int secure : {1, 2}) {
    for (int outsider : {3, 4, 5}) {
      EXPECT_EQ(count(secure, outsider), 0) << report;
      EXPECT_EQ(count(outsider, secure), 0) << report;
    }
  }
  EXPECT_EQ(count(3, 4) + count(3, 5), 0) << report;
}

}  // namespace
}  // namespace corral::net
