#include "rig/daemon/tls.h"

#include <openssl/err.h>
#include <sys/stat.h>

#include <cstdio>
#include <fstream>

#include "rig/proto/run_format.h"

namespace rig::daemon {

namespace ssl = boost::asio::ssl;

namespace {
/// OpenSSL's reason for the newest error, e.g. "no start line".
std::string openssl_reason(const boost::system::system_error& e) {
  const unsigned long code = ERR_get_error();
  ERR_clear_error();
  if (code != 0) {
    if (const char* r = ERR_reason_error_string(code)) return r;
  }
  return e.code().message();
}

std::shared_ptr<ssl::context> base_context(ssl::context::method m) {
  auto ctx = std::make_shared<ssl::context>(m);
  ctx->set_options(ssl::context::default_workarounds | ssl::context::no_sslv2 |
                   ssl::context::no_sslv3 | ssl::context::no_tlsv1 | ssl::context::no_tlsv1_1 |
                   ssl::context::single_dh_use);
  return ctx;
}
}  // namespace

void check_private_file(const std::filesystem::path& file, const std::string& what) {
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0)
    throw InputError(what + " \"" + file.string() + "\" cannot be read; check the path");
  if (!S_ISREG(st.st_mode))
    throw InputError(what + " \"" + file.string() + "\" is not a regular file");
  if ((st.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    throw InputError(what + " \"" + file.string() + "\" is accessible by group or others (mode " +
                     mode + "); it holds a secret: run chmod 600 " + file.string());
  }
}

std::string read_token_file(const std::filesystem::path& file, const std::string& what) {
  check_private_file(file, what);
  std::ifstream in(file);
  if (!in)
    throw InputError(what + " \"" + file.string() + "\" cannot be read; check path and mode");
  std::string token;
  std::getline(in, token);
  while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back()))) token.pop_back();
  return token;
}

std::shared_ptr<ssl::context> make_server_tls(const std::filesystem::path& cert,
                                              const std::filesystem::path& key) {
  auto ctx = base_context(ssl::context::tls_server);
  try {
    ctx->use_certificate_chain_file(cert.string());
  } catch (const boost::system::system_error& e) {
    throw InputError("[control] tls_cert \"" + cert.string() +
                     "\": not a readable PEM certificate (" + openssl_reason(e) +
                     "); give the server's certificate chain in PEM");
  }
  check_private_file(key, "[control] tls_key");
  try {
    ctx->use_private_key_file(key.string(), ssl::context::pem);
  } catch (const boost::system::system_error& e) {
    throw InputError("[control] tls_key \"" + key.string() +
                     "\": not a readable PEM private key, or not the key of tls_cert (" +
                     openssl_reason(e) + ")");
  }
  return ctx;
}

std::shared_ptr<ssl::context> make_client_tls(const std::filesystem::path& ca) {
  auto ctx = base_context(ssl::context::tls_client);
  try {
    ctx->load_verify_file(ca.string());
  } catch (const boost::system::system_error& e) {
    throw InputError("--tls-ca \"" + ca.string() + "\": not a readable PEM certificate (" +
                     openssl_reason(e) + ")");
  }
  ctx->set_verify_mode(ssl::verify_peer);
  return ctx;
}

}  // namespace rig::daemon
