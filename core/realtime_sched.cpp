#include "core/realtime_sched.hpp"

#include <sched.h>
#include <sys/prctl.h>
#include <sys/resource.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace attsim {
namespace {

constexpr long kMaxTimerSlackNs = 1'000'000'000L;  // [ns] more than 1 s of slack is a typo

}  // namespace

std::string RealtimeSchedOptions::validate() const {
  const int max_priority = sched_get_priority_max(SCHED_FIFO);  // 99 on Linux
  if (fifo_priority < 0 || fifo_priority > max_priority) {
    return "realtime priority must be 0 (off) or 1.." + std::to_string(max_priority) + ", got " +
           std::to_string(fifo_priority);
  }
  if (timer_slack_ns > kMaxTimerSlackNs) {
    return "timer slack must be at most " + std::to_string(kMaxTimerSlackNs) + " ns, got " +
           std::to_string(timer_slack_ns);
  }
  return {};
}

std::vector<std::string> applyRealtimeSched(const RealtimeSchedOptions& options) {
  std::vector<std::string> problems;
  if (options.fifo_priority > 0) {
    sched_param param{};
    param.sched_priority = options.fifo_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &param) != 0) {
      const int error = errno;
      std::string why = "SCHED_FIFO priority " + std::to_string(options.fifo_priority) +
                        " refused: " + std::strerror(error);
      if (error == EPERM) {
        rlimit limit{};
        getrlimit(RLIMIT_RTPRIO, &limit);
        why += " (needs root or CAP_SYS_NICE, or RLIMIT_RTPRIO >= " +
               std::to_string(options.fifo_priority) + "; RLIMIT_RTPRIO is " +
               (limit.rlim_cur == RLIM_INFINITY ? std::string("unlimited")
                                                : std::to_string(limit.rlim_cur)) +
               "); running at the normal priority";
      }
      problems.push_back(why);
    }
  }
  if (options.timer_slack_ns >= 0) {
    // 0 would mean "back to the default slack" for prctl: the smallest real request is 1 ns.
    const unsigned long slack =
        options.timer_slack_ns == 0 ? 1UL : static_cast<unsigned long>(options.timer_slack_ns);
    if (prctl(PR_SET_TIMERSLACK, slack, 0, 0, 0) != 0) {
      problems.push_back(std::string("PR_SET_TIMERSLACK refused: ") + std::strerror(errno));
    }
  }
  return problems;
}

std::string raiseFifoPriority(int by) {
  if (sched_getscheduler(0) != SCHED_FIFO) return {};
  sched_param param{};
  if (sched_getparam(0, &param) != 0) return std::string("sched_getparam: ") + std::strerror(errno);
  const int wanted = std::clamp(param.sched_priority + by, sched_get_priority_min(SCHED_FIFO),
                                sched_get_priority_max(SCHED_FIFO));
  if (wanted == param.sched_priority) return {};
  param.sched_priority = wanted;
  if (sched_setscheduler(0, SCHED_FIFO, &param) != 0) {
    return "SCHED_FIFO priority " + std::to_string(wanted) + " refused: " + std::strerror(errno);
  }
  return {};
}

std::string describeScheduling() {
  const int policy = sched_getscheduler(0);
  sched_param param{};
  sched_getparam(0, &param);
  std::string text;
  switch (policy) {
    case SCHED_FIFO:
      text = "SCHED_FIFO priority " + std::to_string(param.sched_priority);
      break;
    case SCHED_RR:
      text = "SCHED_RR priority " + std::to_string(param.sched_priority);
      break;
    case SCHED_OTHER:
      text = "SCHED_OTHER nice " + std::to_string(getpriority(PRIO_PROCESS, 0));
      break;
    default:
      text = "policy " + std::to_string(policy);
  }
  const int slack = prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0);
  if (slack >= 0) text += ", timer slack " + std::to_string(slack) + " ns";
  return text;
}

}  // namespace attsim
