// Supervisor: starts the processes of a run, restarts them by policy and stops them all
// (issue 7, step 2). No LCM here; the launcher (tools/run_launcher.cpp) drives it.
//
// Every child
//  - gets its own process group (setpgid), so a terminal's Ctrl-C reaches only the launcher,
//    which then stops the children in order (dynamics first, logger last) and nothing is cut off
//    mid-write; stop signals go to the whole group, so a child's own children go too;
//  - asks the kernel for PR_SET_PDEATHSIG(SIGTERM): if the launcher dies in any way (SIGKILL,
//    crash), every child gets SIGTERM, which every attsim process handles by stopping cleanly
//    (protocol.md "Every process"). SIGTERM rather than SIGKILL keeps the logger's file valid;
//  - has stdin on /dev/null, stdout and stderr appended to its log file, no other inherited fds.
//
// Single-threaded use: call everything from one thread (the one that forks, since the kernel ties
// PDEATHSIG to the forking thread).
#pragma once

#include <sys/resource.h>
#include <sys/types.h>

#include <cstdint>
#include <string>
#include <vector>

namespace attsim::tools {

enum class RestartPolicy {
  Never,      // an exit ends the process for the run
  OnFailure,  // restart after a non-zero exit or a signal, up to max_restarts
  Always,     // restart after any exit while the run goes on, up to max_restarts
};

// "never" | "on-failure" | "always"; throws std::invalid_argument otherwise.
RestartPolicy parseRestartPolicy(const std::string& text);
const char* restartPolicyName(RestartPolicy policy);

struct ProcessSpec {
  std::string name;               // scenario key under processes, e.g. "controller"
  std::vector<std::string> argv;  // resolved program path first; "--instance N" is appended
  RestartPolicy restart = RestartPolicy::OnFailure;
  int max_restarts = 3;       // [-] restarts allowed over the run
  std::string log_path;       // stdout and stderr are appended here
  bool pass_instance = true;  // append "--instance N" (N = 1 + restarts so far)
  std::vector<int> cpus;      // CPUs the child may run on (set before exec); empty: the launcher's
};

// One end of one child.
struct ExitRecord {
  pid_t pid = -1;
  int instance = 0;
  int exit_code = -1;         // when it exited normally, else -1
  int signal = 0;             // when a signal ended it, else 0
  double wall_s = 0.0;        // [s] monotonic time it was reaped
  bool during_stop = false;   // reaped while the supervisor was stopping it
  double cpu_user_s = 0.0;    // [s] CPU time the child used in user mode (wait4's rusage; its
  double cpu_system_s = 0.0;  // [s]   reaped descendants included) and in the kernel
  bool failed() const { return exit_code != 0; }
  std::string describe() const;  // "exit 3", "killed by SIGKILL"
};

struct ProcessState {
  ProcessSpec spec;
  pid_t pid = -1;          // running child, or -1
  int instance = 0;        // 1 + restarts of the current (or last) child; 0 = never started
  int restarts = 0;        // [-] restarts done
  bool gave_up = false;    // it failed and may not be restarted (policy or limit)
  bool finished = false;   // it ended and will not be restarted (exit 0 under on-failure/never)
  double started_s = 0.0;  // [s] monotonic start of the current child
  std::vector<ExitRecord> exits;
  bool running() const { return pid > 0; }
};

// What poll() saw happen.
struct SupervisorEvent {
  std::string name;
  ExitRecord exit;
  bool restarted = false;   // a new child was started for it
  std::string start_error;  // the restart failed to start
};

class Supervisor {
 public:
  Supervisor() = default;
  ~Supervisor();  // stops whatever is still running (SIGTERM, 2 s, SIGKILL)
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  void add(ProcessSpec spec);
  // Starts the named process (first instance). False with *error when fork/exec set-up failed
  // (a program that cannot be executed shows as exit 127 on the next poll()).
  bool start(const std::string& name, std::string* error);
  // Reaps every child that ended and restarts it by its policy (unless stopping). Non-blocking.
  std::vector<SupervisorEvent> poll();
  // No restarts from now on (the run is ending).
  void beginStopping() { stopping_ = true; }
  // SIGTERM to the named processes' groups, waits up to grace_s for them, then SIGKILL.
  void stop(const std::vector<std::string>& names, double grace_s);
  // stop() of everything still running.
  void stopAll(double grace_s);

  const std::vector<ProcessState>& processes() const { return processes_; }
  const ProcessState* find(const std::string& name) const;
  ProcessState* findByPid(pid_t pid);
  bool anyRunning() const;

 private:
  ProcessState* findMutable(const std::string& name);
  bool spawn(ProcessState& process, std::string* error);
  void reap(ProcessState& process, int status, const struct rusage& usage,
            std::vector<SupervisorEvent>* events);
  // waitpid with the child's resource usage; reaps and returns true when it has ended.
  bool tryReap(ProcessState& process, int options, std::vector<SupervisorEvent>* events);

  std::vector<ProcessState> processes_;
  bool stopping_ = false;
};

// Resolves a command name the way `attsim run` does: a name with a '/' is taken as a path; a
// bare name is looked up next to the running attsim binary first, then on PATH. Returns the
// executable's path, or "" when none is found.
std::string resolveProgram(const std::string& name);

// Directory of the running executable (/proc/self/exe).
std::string selfDirectory();

}  // namespace attsim::tools
