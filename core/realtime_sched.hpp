// Operating-system settings for --clock realtime runs (issue 9): SCHED_FIFO priority and timer
// slack. Applied to the calling thread and inherited by every
// thread and child process created after (the launcher applies them to itself before it starts
// the processes, so LCM's receive threads get them too). No LCM, no logging: the caller reports
// the problems returned.
//
// Why (measured with `perf sched` on the 2-core machine, bench/README.md): under SCHED_OTHER the
// realtime tail is run-queue delay — a woken process (either of its two threads: main loop and
// LCM's receive thread) waits behind other runnable tasks for milliseconds; SCHED_FIFO tasks
// preempt every SCHED_OTHER task at wake-up.
#pragma once

#include <string>
#include <vector>

namespace attsim {

struct RealtimeSchedOptions {
  int fifo_priority = 0;     // [-] SCHED_FIFO priority 1..99; 0: keep the current policy
  long timer_slack_ns = -1;  // [ns] PR_SET_TIMERSLACK; < 0: keep (SCHED_FIFO ignores slack)

  // Empty if usable, else what is wrong (priority outside 0..99, slack above 1 s).
  std::string validate() const;
};

// Applies every requested setting it can. Returns one line per setting the OS refused (e.g.
// "SCHED_FIFO priority 50 refused: Operation not permitted (needs root or CAP_SYS_NICE, or an
// RLIMIT_RTPRIO of at least 50)"); empty when everything asked for was applied.
std::vector<std::string> applyRealtimeSched(const RealtimeSchedOptions& options);

// If the calling thread runs at SCHED_FIFO, raises its priority by `by` (lowers it for by < 0;
// kept within SCHED_FIFO's 1..99) for it and the threads it creates afterwards; SCHED_OTHER
// threads are left alone. Returns the OS's refusal, empty otherwise.
std::string raiseFifoPriority(int by);

// The calling thread's scheduling, for logs: e.g. "SCHED_FIFO priority 50, timer slack 50000 ns".
std::string describeScheduling();

}  // namespace attsim
