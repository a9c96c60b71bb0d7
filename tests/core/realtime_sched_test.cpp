// core/realtime_sched: the launcher's --realtime-priority / --timer-slack-ns. Each case changes
// the scheduling of a thread of its own (scheduling is per thread), so the test process keeps
// its normal policy.
#include "core/realtime_sched.hpp"

#include <gtest/gtest.h>
#include <sched.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <string>
#include <thread>

namespace attsim {
namespace {

// Runs body on a fresh thread and waits for it (its scheduling dies with it).
template <class F>
void onOwnThread(F body) {
  std::thread thread(body);
  thread.join();
}

TEST(RealtimeSched, ValidateAcceptsOffAndLinuxFifoPrioritiesOnly) {
  RealtimeSchedOptions options;
  EXPECT_EQ(options.validate(), "");
  options.fifo_priority = 1;
  EXPECT_EQ(options.validate(), "");
  options.fifo_priority = 99;
  EXPECT_EQ(options.validate(), "");
  options.fifo_priority = 100;
  EXPECT_NE(options.validate().find("got 100"), std::string::npos) << options.validate();
  options.fifo_priority = -1;
  EXPECT_NE(options.validate(), "");
  options.fifo_priority = 0;
  options.timer_slack_ns = 2'000'000'000L;
  EXPECT_NE(options.validate(), "");
}

TEST(RealtimeSched, NothingRequestedChangesNothing) {
  onOwnThread([] {
    const std::string before = describeScheduling();
    EXPECT_TRUE(applyRealtimeSched(RealtimeSchedOptions{}).empty());
    EXPECT_EQ(describeScheduling(), before);
    EXPECT_EQ(sched_getscheduler(0), SCHED_OTHER);
  });
}

TEST(RealtimeSched, TimerSlackIsSetAndZeroMeansTheSmallestNotTheDefault) {
  onOwnThread([] {
    RealtimeSchedOptions options;
    options.timer_slack_ns = 1000;
    EXPECT_TRUE(applyRealtimeSched(options).empty());
    EXPECT_EQ(prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0), 1000);
    EXPECT_NE(describeScheduling().find("timer slack 1000 ns"), std::string::npos)
        << describeScheduling();
    // prctl(PR_SET_TIMERSLACK, 0) would restore the default (50 us); "0" asks for none.
    options.timer_slack_ns = 0;
    EXPECT_TRUE(applyRealtimeSched(options).empty());
    EXPECT_EQ(prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0), 1);
  });
}

// SCHED_FIFO needs root or CAP_SYS_NICE: where it is granted, threads and child processes
// created afterwards inherit it (what the launcher relies on); where it is refused, the reason
// says so and the policy stays.
TEST(RealtimeSched, FifoIsInheritedByLaterThreadsAndChildrenOrRefusedWithAReason) {
  onOwnThread([] {
    RealtimeSchedOptions options;
    options.fifo_priority = 1;  // the lowest: nothing on the machine is starved by this test
    const std::vector<std::string> problems = applyRealtimeSched(options);
    if (!problems.empty()) {
      ASSERT_EQ(problems.size(), 1u);
      EXPECT_NE(problems[0].find("refused"), std::string::npos) << problems[0];
      EXPECT_EQ(sched_getscheduler(0), SCHED_OTHER);
      GTEST_SKIP() << "SCHED_FIFO not permitted here: " << problems[0];
    }
    EXPECT_EQ(sched_getscheduler(0), SCHED_FIFO);
    EXPECT_EQ(describeScheduling().rfind("SCHED_FIFO priority 1", 0), 0u) << describeScheduling();
    int thread_policy = -1;
    std::thread([&] { thread_policy = sched_getscheduler(0); }).join();
    EXPECT_EQ(thread_policy, SCHED_FIFO);
    // raiseFifoPriority: one above, for this thread; a SCHED_OTHER thread is left alone.
    EXPECT_EQ(raiseFifoPriority(1), "");
    sched_param param{};
    ASSERT_EQ(sched_getparam(0, &param), 0);
    EXPECT_EQ(param.sched_priority, 2);
    // Lowered (the logger, by -1) and never below SCHED_FIFO's minimum of 1.
    EXPECT_EQ(raiseFifoPriority(-1), "");
    ASSERT_EQ(sched_getparam(0, &param), 0);
    EXPECT_EQ(param.sched_priority, 1);
    EXPECT_EQ(raiseFifoPriority(-1), "");
    ASSERT_EQ(sched_getparam(0, &param), 0);
    EXPECT_EQ(param.sched_priority, 1);
    EXPECT_EQ(sched_getscheduler(0), SCHED_FIFO);
    std::thread([] {
      sched_param other{};
      other.sched_priority = 0;
      ASSERT_EQ(sched_setscheduler(0, SCHED_OTHER, &other), 0);
      EXPECT_EQ(raiseFifoPriority(1), "");
      EXPECT_EQ(sched_getscheduler(0), SCHED_OTHER);
    }).join();
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) _exit(sched_getscheduler(0) == SCHED_FIFO ? 0 : 1);
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child not SCHED_FIFO";
  });
}

}  // namespace
}  // namespace attsim
