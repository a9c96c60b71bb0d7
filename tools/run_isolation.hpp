// --isolated: the whole run in a private network namespace whose only interface is loopback,
// with multicast routed on it (DESIGN.md §6; the same set-up as scripts/netns-run).
//
// Done in-process with unshare(2) rather than by re-executing under unshare(1): the launcher
// keeps its pid, so SIGTERM/SIGINT sent to it arrive directly (unshare(1) --fork ignores them in
// its waiting parent), and every child inherits the namespace. Root: CLONE_NEWNET. Otherwise a
// user namespace with the caller mapped to root (CLONE_NEWUSER | CLONE_NEWNET, like `unshare -rn`).
// Must be called while the process is single-threaded (before any LCM instance exists).
#pragma once

#include <string>
#include <sys/types.h>

namespace attsim::tools {

// Enters a new network namespace and sets up lo (up, multicast on, 224.0.0.0/4 route) by
// running `ip`. Sets ATTSIM_NETNS=1 in the environment. False with *error on failure.
bool enterPrivateNetworkNamespace(std::string* error);

// Joins the network namespace (and, when it has its own, the user namespace) of process pid,
// e.g. an isolated launcher found through its run directory. False with *error on failure.
bool joinNetworkNamespaceOf(pid_t pid, std::string* error);

// Attaches this process to the run in run_dir (written by `attsim run`): fills *lcm_url and
// *prefix from its scenario.yaml when they are empty, and joins the network namespace of an
// isolated run (launcher pid in launcher.json). Must run before any LCM instance is created.
bool attachToRunDir(const std::string& run_dir, std::string* lcm_url, std::string* prefix,
                    std::string* error);

}  // namespace attsim::tools
