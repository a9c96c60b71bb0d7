#include "tools/in_process/in_process_command.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <ostream>

#include "core/scenario.hpp"
#include "tools/in_process/in_process_runner.hpp"

namespace attsim {

namespace {

constexpr double kArcsecPerRad = 1.0 / units::kRadPerArcsec;

std::string shortest(double value) {  // shortest text that reads back as the same double
  char buffer[32];
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buffer, sizeof buffer, "%.*g", precision, value);
    if (std::strtod(buffer, nullptr) == value) break;
  }
  return buffer;
}

bool writeOutputs(const std::string& dir, const InProcessResult& r, std::ostream& err) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) {
    err << "attsim run --in-process: cannot create " << dir << ": " << ec.message() << "\n";
    return false;
  }
  const InProcessSummary& s = r.summary;
  nlohmann::json j;
  j["mode"] = "in-process";
  j["sim_seconds"] = r.sim_seconds;
  j["wall_seconds"] = r.wall_seconds;
  j["real_time_factor"] = r.wall_seconds > 0.0 ? r.sim_seconds / r.wall_seconds : 0.0;
  j["control_instants"] = s.samples;
  j["pointing_rms_rad"] = {s.pointing_rms_b.x(), s.pointing_rms_b.y(), s.pointing_rms_b.z()};
  j["pointing_max_rad"] = s.pointing_max_rad;
  j["estimation_rms_rad"] = {s.estimation_rms_b.x(), s.estimation_rms_b.y(),
                             s.estimation_rms_b.z()};
  j["mean_nees"] = s.mean_nees;
  j["fraction_within_3sigma"] = s.fraction_within_3sigma;
  j["max_wheel_speed_fraction"] = s.max_wheel_speed_fraction;
  j["final_rate_rad_s"] = s.final_rate_rad_s;
  j["star_tracker_rejected"] = r.star_tracker_rejected;
  j["star_tracker_invalid"] = r.star_tracker_invalid;
  j["messages_rejected"] = r.messages_rejected;
  std::ofstream summary(fs::path(dir) / "summary.json");
  summary << j.dump(2) << "\n";
  // Control instants: the true attitude and the errors, every number exact (round-trips).
  std::ofstream csv(fs::path(dir) / "control.csv");
  csv << "t_s,mode,q1,q2,q3,q4,wx,wy,wz,pointing_x,pointing_y,pointing_z,estimation_x,"
         "estimation_y,estimation_z,nees,torque_x,torque_y,torque_z\n";
  for (const StepRecord& rec : r.records) {
    csv << shortest(rec.t_s) << ',' << static_cast<int>(rec.mode);
    for (int i = 0; i < 4; ++i) csv << ',' << shortest(rec.q_true_ib.coeffs()[i]);
    for (int i = 0; i < 3; ++i) csv << ',' << shortest(rec.omega_b[i]);
    for (int i = 0; i < 3; ++i) csv << ',' << shortest(rec.pointing_error_b[i]);
    for (int i = 0; i < 3; ++i) csv << ',' << shortest(rec.estimation_error_b[i]);
    csv << ',' << shortest(rec.nees);
    for (int i = 0; i < 3; ++i) csv << ',' << shortest(rec.torque_b[i]);
    csv << '\n';
  }
  if (!summary || !csv) {
    err << "attsim run --in-process: cannot write " << dir << "\n";
    return false;
  }
  return true;
}

}  // namespace

int runInProcessCommand(const InProcessCommandOptions& options, std::ostream& out,
                        std::ostream& err) {
  std::vector<std::string> sets = options.sets;
  if (options.duration_s >= 0.0) sets.push_back("run.duration=" + shortest(options.duration_s));
  InProcessResult result;
  try {
    const Scenario scenario = Scenario::load(options.scenario_file, sets);
    InProcessOptions run_options;
    run_options.keep_records = !options.out_dir.empty();
    result = runInProcess(scenario, run_options);
  } catch (const ScenarioError& e) {
    err << e.what() << "\n";
    return kConfigErrorExitCode;
  } catch (const std::invalid_argument& e) {  // a model's validate() on a resolved value
    err << "attsim run --in-process: " << e.what() << "\n";
    return kConfigErrorExitCode;
  }
  const InProcessSummary& s = result.summary;
  const double rtf = result.wall_seconds > 0.0 ? result.sim_seconds / result.wall_seconds : 0.0;
  char line[256];
  std::snprintf(line, sizeof line, "in-process: %.3f s simulated in %.3f s wall (%.0fx real time)\n",
                result.sim_seconds, result.wall_seconds, rtf);
  out << line;
  std::snprintf(line, sizeof line,
                "pointing RMS [arcsec] %.3f %.3f %.3f, estimation RMS [arcsec] %.3f %.3f %.3f, "
                "mean NEES %.2f\n",
                s.pointing_rms_b.x() * kArcsecPerRad, s.pointing_rms_b.y() * kArcsecPerRad,
                s.pointing_rms_b.z() * kArcsecPerRad, s.estimation_rms_b.x() * kArcsecPerRad,
                s.estimation_rms_b.y() * kArcsecPerRad, s.estimation_rms_b.z() * kArcsecPerRad,
                s.mean_nees);
  out << line;
  if (!options.out_dir.empty()) {
    if (!writeOutputs(options.out_dir, result, err)) return 1;
    out << "in-process: wrote " << options.out_dir << "/summary.json and control.csv\n";
  }
  return 0;
}

}  // namespace attsim
