#include "server/tls.h"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/x509.h>

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include <grpcpp/security/server_credentials.h>

namespace trajopt::server {
namespace {

struct X509Free {
  void operator()(X509* x) const { X509_free(x); }
};
struct KeyFree {
  void operator()(EVP_PKEY* k) const { EVP_PKEY_free(k); }
};
struct BioFree {
  void operator()(BIO* b) const { BIO_free(b); }
};
using X509Ptr = std::unique_ptr<X509, X509Free>;

StatusOr<std::string> ReadFile(const std::string& path, std::string_view flag) {
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    return InvalidArgument("TLS_FILE_UNREADABLE", fmt::format("{} '{}': cannot read it: {}", flag,
                                                              path, std::strerror(errno)));
  }
  std::stringstream bytes;
  bytes << file.rdbuf();
  return bytes.str();
}

std::unique_ptr<BIO, BioFree> MemoryBio(const std::string& pem) {
  return std::unique_ptr<BIO, BioFree>(BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())));
}

// Never asks for a passphrase: OpenSSL's default callback would prompt on
// the terminal of a server that has none.
int NoPassphrase(char*, int, int, void*) { return 0; }

// Every certificate in the PEM text, in order.
StatusOr<std::vector<X509Ptr>> Certificates(const std::string& pem, std::string_view flag,
                                            const std::string& path) {
  std::vector<X509Ptr> certificates;
  auto bio = MemoryBio(pem);
  while (X509* certificate = PEM_read_bio_X509(bio.get(), nullptr, NoPassphrase, nullptr)) {
    certificates.emplace_back(certificate);
  }
  ERR_clear_error();  // the read past the last certificate fails by design
  if (certificates.empty()) {
    return InvalidArgument("TLS_INVALID_PEM",
                           fmt::format("{} '{}': no PEM certificate in it", flag, path));
  }
  return certificates;
}

Status CheckValidNow(const X509* certificate, const std::string& path) {
  if (X509_cmp_current_time(X509_get0_notAfter(certificate)) < 0) {
    return InvalidArgument("TLS_CERT_EXPIRED",
                           fmt::format("--tls-cert '{}': the certificate has expired", path));
  }
  if (X509_cmp_current_time(X509_get0_notBefore(certificate)) > 0) {
    return InvalidArgument("TLS_CERT_NOT_YET_VALID",
                           fmt::format("--tls-cert '{}': the certificate is not valid yet", path));
  }
  return absl::OkStatus();
}

}  // namespace

StatusOr<std::shared_ptr<grpc::ServerCredentials>> ServerCredentialsFor(const TlsFiles& files) {
  if (!files.enabled()) return grpc::InsecureServerCredentials();
  if (files.cert.empty() || files.key.empty()) {
    return InvalidArgument("INVALID_FLAG",
                           "--tls-cert and --tls-key go together (and --tls-client-ca needs both)");
  }
  TRAJOPT_ASSIGN_OR_RETURN(std::string cert_pem, ReadFile(files.cert, "--tls-cert"));
  TRAJOPT_ASSIGN_OR_RETURN(std::string key_pem, ReadFile(files.key, "--tls-key"));
  TRAJOPT_ASSIGN_OR_RETURN(std::vector<X509Ptr> chain,
                           Certificates(cert_pem, "--tls-cert", files.cert));
  TRAJOPT_RETURN_IF_ERROR(CheckValidNow(chain.front().get(), files.cert));
  auto key_bio = MemoryBio(key_pem);
  std::unique_ptr<EVP_PKEY, KeyFree> key(
      PEM_read_bio_PrivateKey(key_bio.get(), nullptr, NoPassphrase, nullptr));
  ERR_clear_error();
  if (key == nullptr) {
    return InvalidArgument(
        "TLS_INVALID_PEM",
        fmt::format("--tls-key '{}': no unencrypted PEM private key in it", files.key));
  }
  if (X509_check_private_key(chain.front().get(), key.get()) != 1) {
    ERR_clear_error();
    return InvalidArgument("TLS_KEY_MISMATCH",
                           fmt::format("--tls-key '{}' is not the key of the certificate in "
                                       "--tls-cert '{}'",
                                       files.key, files.cert));
  }

  grpc::SslServerCredentialsOptions options(GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
  options.pem_key_cert_pairs.push_back({key_pem, cert_pem});
  if (!files.client_ca.empty()) {
    TRAJOPT_ASSIGN_OR_RETURN(options.pem_root_certs, ReadFile(files.client_ca, "--tls-client-ca"));
    TRAJOPT_RETURN_IF_ERROR(
        Certificates(options.pem_root_certs, "--tls-client-ca", files.client_ca).status());
    options.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  return grpc::SslServerCredentials(options);
}

}  // namespace trajopt::server
