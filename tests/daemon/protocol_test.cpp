// The control socket against a running rigd (no rig behind it): banner,
// malformed, oversized and unauthenticated requests get error replies and
// the daemon keeps serving; start is refused while the rig is unreachable.
#include <sys/stat.h>

#include "control_test_util.h"
#include "rig/daemon/version.h"

namespace rig::daemon::test {
namespace {

class Protocol : public ::testing::Test {
 protected:
  void SetUp() override {
    rig = std::make_unique<RigFixture>("proto");
    tcp_port = free_port();
    write_private(rig->dir / "token", "s3cret-token-123\n");
    rig->control_extra = "tcp = \"127.0.0.1:" + std::to_string(tcp_port) + "\"\ntoken_file = \"" +
                         (rig->dir / "token").string() + "\"\ninsecure = true\n";
    rig->start_rigd();  // no emulator: the rig stays unreachable
    for (int i = 0; i < 200 && !fs::exists(rig->socket()); ++i) std::this_thread::sleep_for(10ms);
    ASSERT_TRUE(fs::exists(rig->socket())) << rig->rigd->output();
    // Both listeners accept (the socket file appears at bind, before listen).
    ASSERT_TRUE(listeners_up(*rig, tcp_port)) << rig->rigd->output();
  }
  std::unique_ptr<RigFixture> rig;
  int tcp_port = 0;
};

TEST_F(Protocol, BannerThenStatusOnTheUnixSocket) {
  struct stat st {};
  ASSERT_EQ(::stat(rig->socket().c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0660);
  auto c = LineClient::unix_socket(rig->socket());
  ASSERT_TRUE(c.ok());
  const json b = c.read();
  EXPECT_EQ(b["protocol"], kProtocol);
  EXPECT_EQ(b["auth"], "none");
  const json s = c.request({{"cmd", "status"}, {"id", 7}});
  EXPECT_EQ(s["ok"], true);
  EXPECT_EQ(s["id"], 7);
  EXPECT_EQ(s["rig"]["ready"], false);
}

TEST_F(Protocol, MalformedRequestsGetErrorsAndTheSessionGoesOn) {
  auto c = LineClient::unix_socket(rig->socket());
  c.read();
  c.send_raw("this is not json\n");
  EXPECT_EQ(c.read()["error"], "bad_request");
  EXPECT_EQ(c.request({{"nocmd", 1}})["error"], "bad_request");
  EXPECT_EQ(c.request({1, 2, 3})["error"], "bad_request");
  EXPECT_EQ(c.request({{"cmd", "fly"}})["error"], "unknown_cmd");
  EXPECT_EQ(c.request({{"cmd", "start"}})["error"], "rig_not_ready");
  EXPECT_EQ(c.request({{"cmd", "abort"}})["error"], "no_run");
  EXPECT_EQ(c.request({{"cmd", "result"}, {"run", "../etc"}})["error"], "bad_request");
  EXPECT_EQ(c.request({{"cmd", "status"}})["ok"], true);
}

TEST_F(Protocol, OversizedLineIsRefusedAndTheDaemonIsUnaffected) {
  {
    auto c = LineClient::unix_socket(rig->socket());
    c.read();
    c.send_raw(std::string(kMaxRequestLine + 100, 'x'));
    EXPECT_EQ(c.read()["error"], "line_too_long");
    EXPECT_TRUE(c.read().is_null());  // closed
  }
  auto c2 = LineClient::unix_socket(rig->socket());
  c2.read();
  EXPECT_EQ(c2.request({{"cmd", "runs"}})["ok"], true);
}

TEST_F(Protocol, TcpNeedsTheToken) {
  auto c = LineClient::tcp(tcp_port);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c.read()["auth"], "token");
  EXPECT_EQ(c.request({{"cmd", "status"}})["error"], "unauthorized");
  EXPECT_EQ(c.request({{"cmd", "status"}, {"token", "s3cret-token-123"}})["ok"], true);
  EXPECT_EQ(c.request({{"cmd", "status"}})["ok"], true);  // the session is authenticated
  // A wrong token is answered (after the back-off) and the connection closed.
  auto w = LineClient::tcp(tcp_port);
  w.read();
  EXPECT_EQ(w.request({{"cmd", "status"}, {"token", "wrong-token-000"}})["error"], "unauthorized");
  EXPECT_TRUE(w.read().is_null());
}

TEST_F(Protocol, RigctlOverTcpWithTheTokenFile) {
  auto [rc, out] = run({bin("rigctl"), "--tcp", "127.0.0.1:" + std::to_string(tcp_port),
                        "--token-file", (rig->dir / "token").string(), "status"},
                       rig->dir);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("not ready"), std::string::npos) << out;
  write_private(rig->dir / "bad-token", "not-the-token\n");
  std::tie(rc, out) = run({bin("rigctl"), "--tcp", "127.0.0.1:" + std::to_string(tcp_port),
                           "--token-file", (rig->dir / "bad-token").string(), "status"},
                          rig->dir);
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("unauthorized"), std::string::npos) << out;
}

TEST_F(Protocol, ManyGarbageConnectionsLeaveItServing) {
  for (int i = 0; i < 50; ++i) {
    auto c = LineClient::unix_socket(rig->socket());
    c.send_raw("{\"cmd\":");  // half a request, then hang up
  }
  EXPECT_EQ(rig->request({{"cmd", "status"}})["ok"], true);
  EXPECT_TRUE(rig->rigd->running());
}

TEST(RigdCli, BadConfigExitsTwoNamingTheKey) {
  const fs::path dir = make_temp_dir("cli");
  std::ofstream(dir / "bad.toml") << "[plan]\ndwel_s = 3\n";
  auto [rc, out] = run({bin("rigd"), "--config", (dir / "bad.toml").string()}, dir);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("[plan] dwel_s"), std::string::npos) << out;
  std::tie(rc, out) = run({bin("rigd"), "--config", (dir / "missing.toml").string()}, dir);
  EXPECT_EQ(rc, 2) << out;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace rig::daemon::test
