#pragma once
// Loopback ports for the processes tests start (servers, etcd).

namespace trajopt::testing {

// A TCP port on 127.0.0.1 that was free a moment ago.
int FreePort();

}  // namespace trajopt::testing
