#pragma once
// TLS on the gRPC port (--tls-cert, --tls-key) and mutual TLS
// (--tls-client-ca). The files are read and checked with OpenSSL when the
// server starts, so that a missing file, a PEM that does not parse, a key
// that is not the certificate's or an expired certificate stops the start
// with a message naming the flag and the file; gRPC alone would start and
// fail every handshake later, or abort.

#include <memory>
#include <string>

#include <grpcpp/security/server_credentials.h>

#include "engine/common/status.h"

namespace trajopt::server {

struct TlsFiles {
  std::string cert;  // PEM certificate chain, leaf first (--tls-cert); empty: plaintext
  std::string key;   // PEM private key of the leaf, unencrypted (--tls-key)
  // PEM CA certificates. When set, every client must present a certificate
  // that chains to one of them, or its handshake fails (mutual TLS).
  std::string client_ca;

  bool enabled() const { return !cert.empty() || !key.empty() || !client_ca.empty(); }
};

// Insecure credentials when no file is named; otherwise TLS credentials, or
// INVALID_ARGUMENT naming the flag and file: INVALID_FLAG (a certificate
// without its key, or the reverse; a client CA without a certificate),
// TLS_FILE_UNREADABLE, TLS_INVALID_PEM (no certificate, or no unencrypted
// key, in the file), TLS_KEY_MISMATCH, TLS_CERT_EXPIRED,
// TLS_CERT_NOT_YET_VALID.
StatusOr<std::shared_ptr<grpc::ServerCredentials>> ServerCredentialsFor(const TlsFiles& files);

}  // namespace trajopt::server
