#include "core/network_namespace.hpp"

#include <net/if.h>

#include <cstdio>
#include <cstdlib>

namespace attsim {

bool isPrivateNetworkNamespace(std::string* reason) {
  struct if_nameindex* interfaces = if_nameindex();
  if (interfaces == nullptr) {
    if (reason != nullptr) *reason = "if_nameindex() failed";
    return false;
  }
  bool only_loopback = true;
  std::string names;
  for (const struct if_nameindex* it = interfaces; it->if_index != 0 && it->if_name != nullptr;
       ++it) {
    if (!names.empty()) names += ", ";
    names += it->if_name;
    if (std::string(it->if_name) != "lo") only_loopback = false;
  }
  if_freenameindex(interfaces);
  if (!only_loopback && reason != nullptr) {
    *reason = "network interfaces other than lo are visible: " + names;
  }
  return only_loopback;
}

void requirePrivateNetworkNamespaceOrExit(const std::string& who) {
  std::string reason;
  if (isPrivateNetworkNamespace(&reason)) return;
  std::fprintf(stderr,
               "%s: refusing to run: not in a private network namespace (%s).\n"
               "Run it as: scripts/netns-run -- %s ...  (tests never send LCM traffic on the "
               "host network, DESIGN.md section 6)\n",
               who.c_str(), reason.c_str(), who.c_str());
  std::exit(3);
}

}  // namespace attsim
