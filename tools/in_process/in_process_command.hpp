// `attsim run --in-process`: the scenario's dynamics, sensors and controller in one process, no
// LCM (tools/in_process/in_process_runner.hpp), with the same scenario resolution as `attsim run`
// (file over the embedded default, then --set, then --duration). Prints sim time, wall time, the
// real-time factor and the pointing / estimation figures; with an output directory it also
// writes DIR/summary.json (the figures, "mode": "in-process") and DIR/control.csv (one row per
// control instant: true attitude and rate, pointing and estimation errors, NEES, torque).
// There is no bus, so no log.lcm: `attsim run` without --in-process is the way to get one.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

namespace attsim {

struct InProcessCommandOptions {
  std::string scenario_file;      // "" = the embedded default
  std::vector<std::string> sets;  // key=value, applied after the file
  double duration_s = -1.0;       // [s] sim time; < 0: the scenario's run.duration
  std::string out_dir;            // "" = print only, write nothing
};

// Returns the exit code: 0 done, 2 (kConfigErrorExitCode) bad scenario (one line on err naming
// the key), 1 the output could not be written.
int runInProcessCommand(const InProcessCommandOptions& options, std::ostream& out,
                        std::ostream& err);

}  // namespace attsim
