// `attsim run` and `attsim cmd` (issue 7). The launcher itself is tools/run_launcher.cpp.
#include <CLI/CLI.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "attsim/sim_command_t.hpp"
#include "attsim/sim_control_t.hpp"
#include "core/channels.hpp"
#include "core/lcm_node.hpp"
#include "core/quaternion.hpp"
#include "core/realtime_sched.hpp"
#include "core/scenario.hpp"
#include "tools/commands.hpp"
#include "tools/in_process/in_process_command.hpp"
#include "tools/run_isolation.hpp"
#include "tools/run_launcher.hpp"

namespace attsim::tools {

namespace {

namespace fs = std::filesystem;

// After publishing, `attsim cmd` stays this long to answer resend requests (lockstep consumers
// subscribe in order and ask for what they missed).
constexpr double kCommandLingerS = 0.5;

struct CmdOptions {
  std::string lcm_url;
  std::string prefix;
  std::string run_dir;
  std::string target;
  std::vector<double> to;    // q_ib, scalar-last
  std::vector<double> axis;  // slew: rotation axis (inertial); track spin: axis_i
  double angle_deg = 0.0;
  std::string reference = "nadir";
  double rate_rad_s = 0.0;
  double step_s = 0.0;
};

std::optional<Quaternion> targetAttitude(const CmdOptions& o, std::string* error) {
  if (o.to.size() == 4) {
    const Quaternion q(o.to[0], o.to[1], o.to[2], o.to[3]);
    if (std::abs(q.norm() - 1.0) > 1e-6) {
      *error = "--to must be a unit quaternion (scalar-last), norm is " + std::to_string(q.norm());
      return std::nullopt;
    }
    return q.normalized().canonical();
  }
  if (o.axis.size() == 3) {
    const Vec3 axis(o.axis[0], o.axis[1], o.axis[2]);
    if (axis.norm() == 0.0) {
      *error = "--axis must not be zero";
      return std::nullopt;
    }
    // The target attitude is the rotation by the angle about the axis, from the inertial frame.
    return Quaternion::fromAxisAngle(axis.normalized(), o.angle_deg * M_PI / 180.0).canonical();
  }
  return std::nullopt;
}

bool applyRunDir(CmdOptions& o, std::string* error) {
  return attachToRunDir(o.run_dir, &o.lcm_url, &o.prefix, error);
}

template <class Msg>
int publishOnce(CmdOptions& o, const std::string& channel, const Msg& msg) {
  std::string error;
  if (!applyRunDir(o, &error)) {
    std::cerr << "attsim cmd: " << error << std::endl;
    return 1;
  }
  NodeConfig config;
  config.process_name = "attsim-cmd";
  config.lcm_url = o.lcm_url;
  config.prefix = o.prefix;
  config.heartbeat_period_s = 0.0;
  try {
    LcmNode node(config);
    if (node.publish(channel, msg) < 0) {
      std::cerr << "attsim cmd: cannot encode the message" << std::endl;
      return 1;
    }
    node.spinUntil([] { return false; }, kCommandLingerS);
    std::cout << "attsim cmd: published " << node.channelName(channel) << " on " << node.url()
              << std::endl;
  } catch (const NodeError& e) {
    std::cerr << "attsim cmd: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}

void addCommonCmdOptions(CLI::App& sub, CmdOptions& o) {
  sub.add_option("--lcm-url", o.lcm_url, "LCM URL (default: the run's, else LCM's default)");
  sub.add_option("--prefix", o.prefix, "channel prefix of the simulation");
  sub.add_option("--run-dir", o.run_dir,
                 "run directory of a running `attsim run` (finds its URL, prefix and, when "
                 "isolated, its network namespace)");
}

void addGuidanceVerb(CLI::App& cmd, const std::string& verb, const std::string& help,
                     const std::shared_ptr<CmdOptions>& o, int* exit_code) {
  CLI::App* sub = cmd.add_subcommand(verb, help);
  addCommonCmdOptions(*sub, *o);
  sub->add_option("--target", o->target, "process or spacecraft addressed (default: all)");
  if (verb == "slew" || verb == "hold") {
    sub->add_option("--to", o->to, "target q_ib as q1,q2,q3,q4 (scalar-last)")
        ->delimiter(',')
        ->expected(4);
  }
  if (verb == "slew") {
    sub->add_option("--axis", o->axis, "rotation axis x,y,z (inertial) for --angle-deg")
        ->delimiter(',')
        ->expected(3);
    sub->add_option("--angle-deg", o->angle_deg, "rotation angle [deg] about --axis");
  }
  if (verb == "track") {
    sub->add_option("--reference", o->reference, "nadir | spin")
        ->check(CLI::IsMember({"nadir", "spin"}));
    sub->add_option("--axis", o->axis, "spin axis x,y,z (inertial)")->delimiter(',')->expected(3);
    sub->add_option("--rate", o->rate_rad_s, "spin rate [rad/s]");
  }
  sub->callback([o, verb, exit_code] {
    sim_command_t msg{};
    msg.target = o->target;
    msg.verb = verb;
    msg.q_ib[3] = 1.0;
    std::string error;
    if (verb == "slew" || verb == "hold") {
      const std::optional<Quaternion> q = targetAttitude(*o, &error);
      if (!error.empty()) {
        std::cerr << "attsim cmd " << verb << ": " << error << std::endl;
        *exit_code = kConfigErrorExitCode;
        return;
      }
      if (verb == "slew" && !q) {
        std::cerr << "attsim cmd slew: give --to Q or --axis X,Y,Z --angle-deg A" << std::endl;
        *exit_code = kConfigErrorExitCode;
        return;
      }
      if (q) q->toArray(msg.q_ib);
      // hold without --to: all zeros tells the controller "hold the current attitude".
      if (!q) msg.q_ib[3] = 0.0;
    }
    if (verb == "track") {
      msg.reference = o->reference;
      if (o->axis.size() == 3) {
        const Vec3 axis = Vec3(o->axis[0], o->axis[1], o->axis[2]).normalized();
        for (int i = 0; i < 3; ++i) msg.axis_i[i] = axis[i];
      }
      msg.rate_rad_s = o->rate_rad_s;
    }
    *exit_code = publishOnce(*o, channels::kSimCommand, msg);
  });
}

void addControlVerb(CLI::App& cmd, const std::string& verb, std::int8_t action,
                    const std::string& help, const std::shared_ptr<CmdOptions>& o, int* exit_code) {
  CLI::App* sub = cmd.add_subcommand(verb, help);
  addCommonCmdOptions(*sub, *o);
  if (action == sim_control_t::ACTION_STEP) {
    sub->add_option("--sim-s", o->step_s, "simulation time to advance [s]")->required();
  }
  sub->callback([o, action, exit_code] {
    sim_control_t msg{};
    msg.action = action;
    msg.step_sim_utime = static_cast<std::int64_t>(std::llround(o->step_s * 1e6));
    *exit_code = publishOnce(*o, channels::kSimControl, msg);
  });
}

// --realtime-priority / --timer-slack-ns (owner: rt): applied to this process before it starts
// any other, so every process of the run (and its LCM receive thread) inherits them. Realtime
// runs only: a SCHED_FIFO lockstep run is CPU-bound and would starve the rest of the machine.
// False (said on stderr) when the options cannot be used; an OS refusal is a warning, not an error.
bool applyRunScheduling(const RunOptions& run, const RealtimeSchedOptions& sched) {
  if (sched.fifo_priority <= 0 && sched.timer_slack_ns < 0) return true;
  if (const std::string problem = sched.validate(); !problem.empty()) {
    std::cerr << "attsim run: " << problem << std::endl;
    return false;
  }
  std::string clock = run.clock;
  if (clock.empty()) {
    try {
      clock = Scenario::load(run.scenario_file, run.sets).getString("run.clock");
    } catch (const ScenarioError&) {
      return true;  // runSimulation reports the scenario error
    }
  }
  if (clock != "realtime") {
    std::cerr << "attsim run: --realtime-priority and --timer-slack-ns are for --clock realtime "
                 "(this run is "
              << clock << ")" << std::endl;
    return false;
  }
  for (const std::string& problem : applyRealtimeSched(sched)) {
    std::cerr << "attsim run: WARNING: " << problem << std::endl;
  }
  std::cerr << "attsim run: processes start with " << describeScheduling() << std::endl;
  return true;
}

}  // namespace

void addRunCommands(CLI::App& app, int* exit_code) {
  auto run_options = std::make_shared<RunOptions>();
  CLI::App* run = app.add_subcommand(
      "run",
      "run a whole simulation: start every process of the scenario, supervise them, write a run "
      "directory (scenario.yaml, log.lcm, summary.json, one NAME.log per process, report.html)");
  run->add_option("scenario", run_options->scenario_file,
                  "scenario YAML file (default: the embedded default scenario)");
  // No CLI::ExistingFile check: a missing file is a scenario error like any other (one line
  // naming the file, exit 2), not CLI11's two-line usage error with exit 105.
  run->add_option("--clock", run_options->clock, "clock mode (default: the scenario's run.clock)")
      ->check(CLI::IsMember({"lockstep", "realtime"}));
  run->add_option("--duration", run_options->duration_s, "simulation time to run [s]")
      ->check(CLI::NonNegativeNumber);
  run->add_option("--out", run_options->out_dir, "run directory (default: runs/<UTC time>)");
  run->add_option("--set", run_options->sets, "override a scenario key: key=value (repeatable)")
      ->allow_extra_args(false);
  run->add_flag("--isolated", run_options->isolated,
                "run everything in a private network namespace (multicast on loopback)");
  run->add_flag("--no-report{false}", run_options->report,
                "do not draw the report (attsim report) at the end of the run");
  run->add_flag("--spy", run_options->spy,
                "watch the run with lcm-spy (attsim spy) on its bus, inside its namespace when "
                "--isolated; stopped at the end of the run");
  run->add_option("--progress", run_options->progress,
                  "progress display: auto (bar on a terminal, plain lines otherwise), tty, plain, "
                  "none")
      ->check(CLI::IsMember({"auto", "tty", "plain", "none"}));
  run->add_option("--startup-timeout", run_options->startup_timeout_s,
                  "wall time [s] each process has to report its first HEARTBEAT");
  run->add_option("--stop-grace", run_options->stop_grace_s,
                  "wall time [s] between SIGTERM and SIGKILL when stopping a process");
  // --in-process (owner: perf): the same scenario with every model in this one process, no LCM.
  auto in_process = std::make_shared<bool>(false);
  run->add_flag("--in-process", *in_process,
                "run dynamics, sensors and controller in this one process with no LCM (lockstep "
                "timing, as fast as the CPU allows); with --out DIR writes DIR/summary.json and "
                "DIR/control.csv, no log.lcm");
  auto sched = std::make_shared<RealtimeSchedOptions>();
  run->add_option("--realtime-priority", sched->fifo_priority,
                  "realtime runs: start every process at SCHED_FIFO with this priority (1-99; "
                  "the dynamics goes one above, the logger one below; needs root or "
                  "CAP_SYS_NICE; a refusal is a warning)");
  run->add_option("--timer-slack-ns", sched->timer_slack_ns,
                  "realtime runs: timer slack of every process [ns] (Linux default 50000; "
                  "SCHED_FIFO has none)");
  run->callback([run_options, in_process, sched, exit_code] {
    if (*in_process) {
      if (run_options->clock == "realtime" || run_options->isolated) {
        std::cerr << "attsim run: --in-process has no bus and no wall clock: it cannot be combined "
                     "with --clock realtime or --isolated"
                  << std::endl;
        *exit_code = kConfigErrorExitCode;
        return;
      }
      InProcessCommandOptions o;
      o.scenario_file = run_options->scenario_file;
      o.sets = run_options->sets;
      o.duration_s = run_options->duration_s;
      o.out_dir = run_options->out_dir;
      *exit_code = runInProcessCommand(o, std::cout, std::cerr);
      return;
    }
    if (!applyRunScheduling(*run_options, *sched)) {
      *exit_code = kConfigErrorExitCode;
      return;
    }
    *exit_code = runSimulation(*run_options);
  });

  CLI::App* cmd = app.add_subcommand(
      "cmd", "command a running simulation (publishes SIM_COMMAND or SIM_CONTROL)");
  cmd->require_subcommand(1);
  auto cmd_options = std::make_shared<CmdOptions>();
  addGuidanceVerb(*cmd, "slew", "slew to an attitude (--to Q | --axis X,Y,Z --angle-deg A)",
                  cmd_options, exit_code);
  addGuidanceVerb(*cmd, "hold", "hold an attitude (--to Q; default: the current one)", cmd_options,
                  exit_code);
  addGuidanceVerb(*cmd, "track", "track a reference (--reference nadir | spin --axis --rate)",
                  cmd_options, exit_code);
  addGuidanceVerb(*cmd, "detumble", "null the body rate", cmd_options, exit_code);
  addGuidanceVerb(*cmd, "idle", "no control torque", cmd_options, exit_code);
  addControlVerb(*cmd, "pause", sim_control_t::ACTION_PAUSE, "pause simulation time", cmd_options,
                 exit_code);
  addControlVerb(*cmd, "resume", sim_control_t::ACTION_RESUME, "resume simulation time",
                 cmd_options, exit_code);
  addControlVerb(*cmd, "stop", sim_control_t::ACTION_STOP, "end the run", cmd_options, exit_code);
  addControlVerb(*cmd, "step", sim_control_t::ACTION_STEP,
                 "advance simulation time by --sim-s, then pause", cmd_options, exit_code);
}

}  // namespace attsim::tools
