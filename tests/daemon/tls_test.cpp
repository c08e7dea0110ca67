// The TCP listener over TLS (issue 12): a self-signed certificate made at
// test time (openssl CLI) on loopback; rigctl --tls-ca verifies the chain
// and the host of --tcp; the token is still required; plain TCP only with
// insecure = true.
#include "control_test_util.h"

namespace rig::daemon::test {
namespace {

constexpr const char* kToken = "tls-token-4567";

void make_private(const fs::path& p) {
  fs::permissions(p, fs::perms::owner_read | fs::perms::owner_write);
}

/// A self-signed EC certificate for `san` ("IP:127.0.0.1,DNS:rigd.test").
void make_cert(const fs::path& dir, const std::string& stem, const std::string& san) {
  auto [rc, out] =
      run({"/usr/bin/openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt",
           "ec_paramgen_curve:prime256v1", "-nodes", "-keyout",
           (dir / (stem + "-key.pem")).string(), "-out", (dir / (stem + ".pem")).string(), "-days",
           "2", "-subj", "/CN=rigd-test", "-addext", "subjectAltName=" + san},
          dir);
  ASSERT_EQ(rc, 0) << out;
  make_private(dir / (stem + "-key.pem"));
}

class Tls : public ::testing::Test {
 protected:
  void SetUp() override {
    rig = std::make_unique<RigFixture>("tls");
    ASSERT_NO_FATAL_FAILURE(make_cert(rig->dir, "server", "IP:127.0.0.1,DNS:rigd.test"));
    ASSERT_NO_FATAL_FAILURE(make_cert(rig->dir, "other", "IP:127.0.0.1"));
    tcp_port = free_port();
    write_private(rig->dir / "token", std::string(kToken) + "\n");
    rig->control_extra = "tcp = \"127.0.0.1:" + std::to_string(tcp_port) + "\"\ntoken_file = \"" +
                         (rig->dir / "token").string() + "\"\ntls_cert = \"" +
                         (rig->dir / "server.pem").string() + "\"\ntls_key = \"" +
                         (rig->dir / "server-key.pem").string() + "\"\n";
    rig->start_rigd();
    ASSERT_TRUE(listeners_up(*rig, tcp_port, false)) << rig->rigd->output();
  }
  std::pair<int, std::string> rigctl_tcp(const std::string& host, const std::string& ca,
                                         const std::string& token_file = "token") {
    std::vector<std::string> a = {bin("rigctl"), "--tcp", host + ":" + std::to_string(tcp_port),
                                  "--token-file", (rig->dir / token_file).string()};
    if (!ca.empty()) {
      a.push_back("--tls-ca");
      a.push_back((rig->dir / ca).string());
    }
    a.push_back("status");
    return run(a, rig->dir, 20s);
  }
  std::unique_ptr<RigFixture> rig;
  int tcp_port = 0;
};

// GIVEN rigd's TCP listener with a TLS certificate for 127.0.0.1
// WHEN rigctl connects with --tls-ca that certificate
// THEN status works; without --tls-ca, with another CA or with a host the
//      certificate does not name, rigctl fails saying why
TEST_F(Tls, RigctlVerifiesTheCertificateAndTheHost) {
  auto [rc, out] = rigctl_tcp("127.0.0.1", "server.pem");
  EXPECT_EQ(rc, 0) << out << rig->rigd->output();
  EXPECT_NE(out.find("not ready"), std::string::npos) << out;

  std::tie(rc, out) = rigctl_tcp("127.0.0.1", "");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("needs --tls-ca"), std::string::npos) << out;

  std::tie(rc, out) = rigctl_tcp("127.0.0.1", "other.pem");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("certificate verify failed"), std::string::npos) << out;

  std::tie(rc, out) = rigctl_tcp("localhost", "server.pem");  // the certificate names 127.0.0.1
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("TLS with rigd"), std::string::npos) << out;
}

// GIVEN the TLS listener
// WHEN rigctl brings a wrong token over TLS, or a client speaks plain TCP
// THEN the token is refused; the plain client gets nothing in clear, and a
//      silent one is closed by the handshake timeout
TEST_F(Tls, TheTokenIsStillRequiredAndNothingIsSentInClear) {
  write_private(rig->dir / "wrong", "not-the-token-1\n");
  auto [rc, out] = rigctl_tcp("127.0.0.1", "server.pem", "wrong");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("unauthorized"), std::string::npos) << out;
  auto plain = LineClient::tcp(tcp_port);
  ASSERT_TRUE(plain.ok());
  plain.send_raw("{\"cmd\":\"status\"}\n");
  EXPECT_TRUE(plain.read().is_null());  // no banner, closed
  // A connection that never starts the TLS handshake is closed after 2 s.
  auto silent = LineClient::tcp(tcp_port);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(silent.read().is_null());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 5s) << "not closed by the handshake timeout";
}

std::pair<int, std::string> check(const fs::path& dir, const std::string& control) {
  std::ofstream(dir / "rigd.toml")
      << "[control]\nunix = \"" << (dir / "s").string() << "\"\n"
      << "tcp = \"127.0.0.1:7700\"\ntoken_file = \"" << (dir / "token").string() << "\"\n"
      << control;
  return run({bin("rigd"), "--config", (dir / "rigd.toml").string(), "--check"}, dir);
}

// GIVEN tcp configured with neither TLS nor insecure, or bad TLS files
// WHEN rigd --check
// THEN exit 2 naming the key and the fix; insecure = true or TLS passes
TEST(TlsConfig, TcpNeedsTlsOrAnExplicitInsecure) {
  const fs::path dir = make_temp_dir("tls-cfg");
  write_private(dir / "token", std::string(kToken) + "\n");
  ASSERT_NO_FATAL_FAILURE(make_cert(dir, "server", "IP:127.0.0.1"));
  auto [rc, out] = check(dir, "");
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("[control] tcp"), std::string::npos) << out;
  EXPECT_NE(out.find("insecure = true"), std::string::npos) << out;
  EXPECT_NE(out.find("tls_cert and tls_key"), std::string::npos) << out;
  std::tie(rc, out) = check(dir, "insecure = true\n");
  EXPECT_EQ(rc, 0) << out;
  const std::string tls = "tls_cert = \"" + (dir / "server.pem").string() + "\"\ntls_key = \"" +
                          (dir / "server-key.pem").string() + "\"\n";
  std::tie(rc, out) = check(dir, tls);
  EXPECT_EQ(rc, 0) << out;
  std::tie(rc, out) = check(dir, "tls_cert = \"" + (dir / "token").string() + "\"\ntls_key = \"" +
                                     (dir / "server-key.pem").string() + "\"\n");
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("[control] tls_cert"), std::string::npos) << out;
  fs::permissions(dir / "server-key.pem", fs::perms::others_read, fs::perm_options::add);
  std::tie(rc, out) = check(dir, tls);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("[control] tls_key"), std::string::npos) << out;
  EXPECT_NE(out.find("chmod 600"), std::string::npos) << out;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace rig::daemon::test
