// Guard for anything that sends LCM traffic in a test: it must run inside a private network
// namespace made by the test (scripts/netns-run, DESIGN.md §6), never on the host network.
#pragma once

#include <string>

namespace attsim {

// True when the calling process's network namespace has no interface but loopback.
// Uses if_nameindex() (netlink, the caller's namespace). /sys/class/net is NOT used: it shows
// the namespace of whoever mounted /sys, so after a bare `unshare -n` it still lists eth0.
// On false, *reason (if given) names the interfaces found.
bool isPrivateNetworkNamespace(std::string* reason = nullptr);

// For test drivers: prints a clear message to stderr and exits with status 3 unless
// isPrivateNetworkNamespace(). who names the program in the message.
void requirePrivateNetworkNamespaceOrExit(const std::string& who);

}  // namespace attsim
