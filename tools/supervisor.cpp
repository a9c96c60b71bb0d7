#include "tools/supervisor.hpp"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include "core/clock.hpp"

namespace attsim::tools {

RestartPolicy parseRestartPolicy(const std::string& text) {
  if (text == "never") return RestartPolicy::Never;
  if (text == "on-failure") return RestartPolicy::OnFailure;
  if (text == "always") return RestartPolicy::Always;
  throw std::invalid_argument("restart policy must be never, on-failure or always, not '" + text +
                              "'");
}

const char* restartPolicyName(RestartPolicy policy) {
  switch (policy) {
    case RestartPolicy::Never:
      return "never";
    case RestartPolicy::OnFailure:
      return "on-failure";
    case RestartPolicy::Always:
      return "always";
  }
  return "?";
}

std::string ExitRecord::describe() const {
  if (signal != 0) {
    const char* name = sigabbrev_np(signal);
    return std::string("killed by SIG") + (name != nullptr ? name : std::to_string(signal));
  }
  return "exit " + std::to_string(exit_code);
}

Supervisor::~Supervisor() {
  stopAll(2.0);
}

void Supervisor::add(ProcessSpec spec) {
  ProcessState state;
  state.spec = std::move(spec);
  processes_.push_back(std::move(state));
}

ProcessState* Supervisor::findMutable(const std::string& name) {
  for (auto& process : processes_) {
    if (process.spec.name == name) return &process;
  }
  return nullptr;
}

const ProcessState* Supervisor::find(const std::string& name) const {
  for (const auto& process : processes_) {
    if (process.spec.name == name) return &process;
  }
  return nullptr;
}

ProcessState* Supervisor::findByPid(pid_t pid) {
  for (auto& process : processes_) {
    if (process.pid == pid) return &process;
  }
  return nullptr;
}

bool Supervisor::anyRunning() const {
  for (const auto& process : processes_) {
    if (process.running()) return true;
  }
  return false;
}

bool Supervisor::start(const std::string& name, std::string* error) {
  ProcessState* process = findMutable(name);
  if (process == nullptr) {
    *error = "no process named " + name;
    return false;
  }
  if (process->running()) return true;
  process->instance = process->restarts + 1;
  return spawn(*process, error);
}

bool Supervisor::spawn(ProcessState& process, std::string* error) {
  // Everything the child needs is prepared before fork: after fork in a process with threads
  // (LCM's receive thread) only async-signal-safe calls are allowed until exec.
  std::vector<std::string> args = process.spec.argv;
  if (process.spec.pass_instance) {
    args.push_back("--instance");
    args.push_back(std::to_string(process.instance));
  }
  std::vector<char*> argv;
  for (auto& arg : args) argv.push_back(arg.data());
  argv.push_back(nullptr);
  const int log_fd =
      ::open(process.spec.log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0) {
    *error = "cannot open " + process.spec.log_path + ": " + std::strerror(errno);
    return false;
  }
  const int null_fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  cpu_set_t cpus;
  CPU_ZERO(&cpus);
  for (int cpu : process.spec.cpus) {
    if (cpu >= 0 && cpu < CPU_SETSIZE) CPU_SET(cpu, &cpus);
  }
  const bool set_cpus = CPU_COUNT(&cpus) > 0;
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    *error = std::string("fork failed: ") + std::strerror(errno);
    ::close(log_fd);
    if (null_fd >= 0) ::close(null_fd);
    return false;
  }
  if (pid == 0) {
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(126);  // the launcher died before prctl took effect
    // The launcher blocks nothing, but reset what a child must not inherit.
    ::signal(SIGINT, SIG_DFL);
    ::signal(SIGTERM, SIG_DFL);
    ::signal(SIGPIPE, SIG_DFL);
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
    if (null_fd >= 0) ::dup2(null_fd, STDIN_FILENO);
    ::dup2(log_fd, STDOUT_FILENO);
    ::dup2(log_fd, STDERR_FILENO);
    // LCM's sockets and anything else the launcher holds stay out of the child.
    if (::syscall(SYS_close_range, 3U, ~0U, 0U) != 0) {
      for (int fd = 3; fd < 4096; ++fd) ::close(fd);
    }
    if (set_cpus && ::sched_setaffinity(0, sizeof cpus, &cpus) != 0) {
      // Runs where the launcher may (the run goes on); said in the process's log.
      static const char kAffinity[] = "attsim run: sched_setaffinity refused; CPUs unchanged\n";
      [[maybe_unused]] const ssize_t ignored =
          ::write(STDERR_FILENO, kAffinity, sizeof kAffinity - 1);
    }
    ::execv(argv[0], argv.data());
    static const char kMessage[] = "attsim run: exec failed\n";
    [[maybe_unused]] const ssize_t ignored = ::write(STDERR_FILENO, kMessage, sizeof kMessage - 1);
    ::_exit(127);
  }
  ::setpgid(pid, pid);  // also from the parent: no race with an early kill(-pid)
  ::close(log_fd);
  if (null_fd >= 0) ::close(null_fd);
  process.pid = pid;
  process.started_s = monotonicNow();
  return true;
}

bool Supervisor::tryReap(ProcessState& process, int options, std::vector<SupervisorEvent>* events) {
  int status = 0;
  struct rusage usage {};
  if (::wait4(process.pid, &status, options, &usage) != process.pid) return false;
  reap(process, status, usage, events);
  return true;
}

void Supervisor::reap(ProcessState& process, int status, const struct rusage& usage,
                      std::vector<SupervisorEvent>* events) {
  ExitRecord record;
  record.pid = process.pid;
  record.instance = process.instance;
  if (WIFEXITED(status)) record.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) record.signal = WTERMSIG(status);
  auto seconds = [](const timeval& t) {
    return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec);
  };
  record.cpu_user_s = seconds(usage.ru_utime);
  record.cpu_system_s = seconds(usage.ru_stime);
  record.wall_s = monotonicNow();
  record.during_stop = stopping_;
  process.exits.push_back(record);
  process.pid = -1;
  // Whatever the child left in its group goes with it.
  ::kill(-record.pid, SIGKILL);

  SupervisorEvent event;
  event.name = process.spec.name;
  event.exit = record;
  if (!stopping_) {
    const bool wants_restart =
        process.spec.restart == RestartPolicy::Always ||
        (process.spec.restart == RestartPolicy::OnFailure && record.failed());
    if (!wants_restart) {
      if (record.failed()) {
        process.gave_up = true;
      } else {
        process.finished = true;
      }
    } else if (process.restarts >= process.spec.max_restarts) {
      process.gave_up = record.failed() || process.spec.restart == RestartPolicy::Always;
      process.finished = !process.gave_up;
    } else {
      ++process.restarts;
      process.instance = process.restarts + 1;
      std::string error;
      if (spawn(process, &error)) {
        event.restarted = true;
      } else {
        event.start_error = error;
        process.gave_up = true;
      }
    }
  }
  events->push_back(std::move(event));
}

std::vector<SupervisorEvent> Supervisor::poll() {
  std::vector<SupervisorEvent> events;
  for (auto& process : processes_) {
    if (!process.running()) continue;
    tryReap(process, WNOHANG, &events);
  }
  return events;
}

void Supervisor::stop(const std::vector<std::string>& names, double grace_s) {
  stopping_ = true;
  std::vector<ProcessState*> targets;
  for (const auto& name : names) {
    ProcessState* process = findMutable(name);
    if (process != nullptr && process->running()) targets.push_back(process);
  }
  for (auto* process : targets) ::kill(-process->pid, SIGTERM);
  const double deadline_s = monotonicNow() + grace_s;
  std::vector<SupervisorEvent> ignored;
  auto reapTargets = [&] {
    bool any = false;
    for (auto* process : targets) {
      if (!process->running()) continue;
      if (!tryReap(*process, WNOHANG, &ignored)) any = true;
    }
    return any;
  };
  while (reapTargets() && monotonicNow() < deadline_s) ::usleep(10'000);
  for (auto* process : targets) {
    if (!process->running()) continue;
    ::kill(-process->pid, SIGKILL);
    tryReap(*process, 0, &ignored);
  }
}

void Supervisor::stopAll(double grace_s) {
  std::vector<std::string> names;
  for (const auto& process : processes_) names.push_back(process.spec.name);
  stop(names, grace_s);
}

std::string selfDirectory() {
  char buffer[PATH_MAX];
  const ssize_t n = ::readlink("/proc/self/exe", buffer, sizeof buffer - 1);
  if (n <= 0) return ".";
  std::string path(buffer, static_cast<std::size_t>(n));
  const auto slash = path.rfind('/');
  return slash == std::string::npos ? "." : path.substr(0, slash);
}

namespace {
bool isExecutable(const std::string& path) {
  return !path.empty() && ::access(path.c_str(), X_OK) == 0;
}
}  // namespace

std::string resolveProgram(const std::string& name) {
  if (name.empty()) return "";
  if (name.find('/') != std::string::npos) return isExecutable(name) ? name : "";
  // Next to attsim first: a build tree or an install prefix runs its own binaries, not older
  // ones on PATH. The build tree keeps component binaries in their folders (build/dynamics/...),
  // so those sibling folders of tools/ are searched too.
  const std::string self = selfDirectory();
  std::vector<std::string> candidates{self + "/" + name};
  for (const char* folder : {"dynamics", "sensors", "controller", "logger", "tools"}) {
    candidates.push_back(self + "/../" + folder + "/" + name);
  }
  for (const auto& candidate : candidates) {
    if (isExecutable(candidate)) {
      char resolved[PATH_MAX];
      if (::realpath(candidate.c_str(), resolved) != nullptr) return resolved;
      return candidate;
    }
  }
  const char* path_env = std::getenv("PATH");
  std::string path = path_env != nullptr ? path_env : "/usr/local/bin:/usr/bin:/bin";
  std::size_t begin = 0;
  while (begin <= path.size()) {
    const auto end = path.find(':', begin);
    const std::string dir =
        path.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
    const std::string candidate = (dir.empty() ? "." : dir) + "/" + name;
    if (isExecutable(candidate)) return candidate;
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  return "";
}

}  // namespace attsim::tools
