#include "tools/run_isolation.hpp"

#include <fcntl.h>
#include <sched.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <filesystem>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/scenario.hpp"

namespace attsim::tools {

namespace {

bool writeFile(const std::string& path, const std::string& text, std::string* error) {
  std::ofstream out(path);
  out << text;
  out.close();
  if (!out) {
    *error = "cannot write " + path + ": " + std::strerror(errno);
    return false;
  }
  return true;
}

// Runs `ip args...` and waits; stdout/stderr are the launcher's.
bool runIp(std::vector<std::string> args, std::string* error) {
  std::string text = "ip";
  for (const auto& arg : args) text += " " + arg;
  args.insert(args.begin(), "ip");
  std::vector<char*> argv;
  for (auto& arg : args) argv.push_back(arg.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    *error = std::string("fork: ") + std::strerror(errno);
    return false;
  }
  if (pid == 0) {
    ::execvp("ip", argv.data());
    ::_exit(127);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    *error = "`" + text + "` failed inside the new network namespace";
    return false;
  }
  return true;
}

}  // namespace

bool enterPrivateNetworkNamespace(std::string* error) {
  const uid_t uid = ::geteuid();
  const gid_t gid = ::getegid();
  if (uid == 0) {
    if (::unshare(CLONE_NEWNET) != 0) {
      *error = std::string("unshare(CLONE_NEWNET): ") + std::strerror(errno);
      return false;
    }
  } else {
    if (::unshare(CLONE_NEWUSER | CLONE_NEWNET) != 0) {
      *error = std::string("unshare(CLONE_NEWUSER|CLONE_NEWNET): ") + std::strerror(errno) +
               " (unprivileged user namespaces disabled?)";
      return false;
    }
    // Map the caller to root in the new user namespace (what `unshare -r` does).
    if (!writeFile("/proc/self/setgroups", "deny", error) ||
        !writeFile("/proc/self/uid_map", "0 " + std::to_string(uid) + " 1", error) ||
        !writeFile("/proc/self/gid_map", "0 " + std::to_string(gid) + " 1", error)) {
      return false;
    }
  }
  if (!runIp({"link", "set", "lo", "up"}, error) ||
      !runIp({"link", "set", "lo", "multicast", "on"}, error) ||
      !runIp({"route", "add", "224.0.0.0/4", "dev", "lo"}, error)) {
    return false;
  }
  ::setenv("ATTSIM_NETNS", "1", 1);
  return true;
}

bool joinNetworkNamespaceOf(pid_t pid, std::string* error) {
  const std::string base = "/proc/" + std::to_string(pid) + "/ns/";
  struct stat own_user {};
  struct stat their_user {};
  if (::stat("/proc/self/ns/user", &own_user) == 0 &&
      ::stat((base + "user").c_str(), &their_user) == 0 && own_user.st_ino != their_user.st_ino) {
    const int fd = ::open((base + "user").c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0 || ::setns(fd, CLONE_NEWUSER) != 0) {
      *error = "cannot join the user namespace of pid " + std::to_string(pid) + ": " +
               std::strerror(errno);
      if (fd >= 0) ::close(fd);
      return false;
    }
    ::close(fd);
  }
  const int fd = ::open((base + "net").c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0 || ::setns(fd, CLONE_NEWNET) != 0) {
    *error = "cannot join the network namespace of pid " + std::to_string(pid) + ": " +
             std::strerror(errno);
    if (fd >= 0) ::close(fd);
    return false;
  }
  ::close(fd);
  return true;
}


bool attachToRunDir(const std::string& run_dir, std::string* lcm_url, std::string* prefix,
                    std::string* error) {
  if (run_dir.empty()) return true;
  const std::filesystem::path dir(run_dir);
  try {
    const Scenario scenario = Scenario::load((dir / "scenario.yaml").string());
    if (lcm_url->empty()) *lcm_url = scenario.getString("run.lcm_url");
    if (prefix->empty()) *prefix = scenario.getString("run.prefix");
  } catch (const ScenarioError& e) {
    *error = e.what();
    return false;
  }
  std::ifstream in(dir / "launcher.json");
  if (!in) return true;
  const nlohmann::json launcher = nlohmann::json::parse(in, nullptr, false);
  if (launcher.is_object() && launcher.value("isolated", false)) {
    const pid_t pid = launcher.value("pid", 0);
    if (pid <= 0 || !joinNetworkNamespaceOf(pid, error)) {
      if (error->empty()) *error = "no launcher pid in launcher.json";
      *error = "the run in " + run_dir + " is isolated and its namespace cannot be joined: " +
               *error + " (has it ended?)";
      return false;
    }
  }
  return true;
}

}  // namespace attsim::tools
