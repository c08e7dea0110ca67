// TLS for the control socket's TCP listener (OpenSSL through Boost.Asio),
// and the secret files it and the token depend on.
#pragma once

#include <boost/asio/ssl/context.hpp>
#include <filesystem>
#include <memory>
#include <string>

namespace rig::daemon {

/// Throws InputError("WHAT \"FILE\": ... chmod 600 FILE") when `file` is
/// readable or writable by group or others (a token or a private key).
void check_private_file(const std::filesystem::path& file, const std::string& what);

/// The first line of a token file, trailing space removed; the file must
/// be private (check_private_file). Throws InputError naming `what`.
std::string read_token_file(const std::filesystem::path& file, const std::string& what);

/// A TLS 1.2+ server context from a PEM certificate (chain) and its PEM
/// private key. Throws InputError naming the key ("[control] tls_cert"...).
std::shared_ptr<boost::asio::ssl::context> make_server_tls(const std::filesystem::path& cert,
                                                           const std::filesystem::path& key);

/// A TLS 1.2+ client context that trusts the PEM certificates in `ca`
/// and checks the peer's certificate. Throws InputError naming --tls-ca.
std::shared_ptr<boost::asio::ssl::context> make_client_tls(const std::filesystem::path& ca);

}  // namespace rig::daemon
