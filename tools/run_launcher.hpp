// `attsim run`: one command runs a whole multi-process simulation (issue 7, DESIGN.md §5).
//
// Order of a run:
//  1. resolve the scenario (file over the embedded default, then --duration/--clock/--set) and
//     every enabled process's program; any error names the key and exits 2 before anything starts;
//  2. --isolated: enter a private network namespace (tools/run_isolation.hpp);
//  3. create the run directory, write scenario.yaml (resolved) there;
//  4. start every enabled process except the dynamics, wait for a HEARTBEAT from each (matched by
//     pid), then start the dynamics last and wait for its heartbeat: the dynamics owns sim time,
//     so nothing integrates before every participant is up (no extra handshake needed);
//  5. supervise (restart policy per process), show progress, until the dynamics has reached
//     run.duration (ATT_TRUTH / heartbeat) or exits 0, a process fails for good, the run stalls,
//     or SIGINT/SIGTERM;
//  6. wait (bounded) for the logger's LOG_PROGRESS to cover the final truth instant, stop the
//     processes (dynamics first, logger last; SIGTERM, then SIGKILL after a grace period);
//  7. write summary.json and print where everything is.
// Each process gets: COMMAND... --scenario RUN/scenario.yaml --clock C --run-dir RUN
// --lcm-url URL [--prefix P] --instance N (N = 1 + restarts), stdout and stderr in RUN/NAME.log.
#pragma once

#include <string>
#include <vector>

namespace attsim::tools {

// Exit codes of `attsim run` besides 0 (completed) and kConfigErrorExitCode (2).
constexpr int kRunFailedExitCode = 1;       // a process failed for good, a stall, a start failure
constexpr int kRunInterruptedExitCode = 130;  // SIGINT/SIGTERM ended the run (log and summary valid)

struct RunOptions {
  std::string scenario_file;       // "" = the embedded default
  std::vector<std::string> sets;   // key=value, applied after the file
  std::string clock;               // lockstep | realtime | "" (scenario's run.clock)
  double duration_s = -1.0;        // [s] sim time; < 0: the scenario's run.duration
  std::string out_dir;             // "" = runs/<UTC timestamp>
  bool isolated = false;           // private network namespace for the whole run
  std::string log_level = "warn";  // launcher's own log level (its LcmNode)
  std::string progress = "auto";   // auto | tty | plain | none
  double startup_timeout_s = 20.0;  // [s] wall time each process has to send its first heartbeat
  double stop_grace_s = 5.0;        // [s] SIGTERM to SIGKILL
  bool report = true;               // attsim report RUN (or RUN/NAME per spacecraft) at the end
  bool spy = false;                 // lcm-spy (attsim spy) on the run's bus while it runs
};

// Runs the simulation; returns the process exit code.
int runSimulation(const RunOptions& options);

}  // namespace attsim::tools
