// `attsim report RUNDIR` (DESIGN.md §5, issue 8 item 3): plots of a finished run, drawn by
// gnuplot from the run's event log (RUNDIR/log.lcm) and resolved scenario (RUNDIR/scenario.yaml),
// and RUNDIR/report.html showing them with the figures of RUNDIR/summary.json (if present).
//
// For every plot NAME, RUNDIR/report/ holds NAME.dat (whitespace columns, first column sim time
// [s]), NAME.gp (the gnuplot script, runnable by hand: `cd RUNDIR/report && gnuplot NAME.gp`) and
// NAME.png. A plot whose channels are missing from the log is skipped with a note in the HTML.
// No LCM transport (lcm::LogFile through logger/log_file.hpp only).
#pragma once

#include <string>
#include <vector>

#include "core/allan.hpp"

namespace attsim::tools {

struct ReportOptions {
  std::string gnuplot = "gnuplot";  // program run for every .gp script (looked up on PATH)
};

struct ReportPlot {
  std::string name;   // file stem: report/NAME.png
  std::string title;  // heading in the HTML
  bool drawn = false;
  std::string note;  // why it was skipped, or a remark shown under the image
};

// Figures the plots are drawn from, kept so tests can check them against physics.
struct ReportFigures {
  // Gyro error Allan deviation per body axis (GYRO minus ATT_TRUTH angle increments).
  std::vector<AllanPoint> gyro_allan[3];
  double gyro_period_s = 0.0;   // [s] configured gyro sample period
  double gyro_arw = 0.0;        // [rad/sqrt(s)] configured sigma_v
  double gyro_rrw = 0.0;        // [rad/s^1.5] configured sigma_u
  std::size_t estimate_samples = 0;         // [-] initialised ATT_ESTIMATE matched with ATT_TRUTH
  std::size_t estimate_inside_3sigma = 0;   // [-] of those, all three axes inside +-3 sigma
  std::size_t pointing_samples = 0;         // [-] ATT_REFERENCE matched with ATT_TRUTH
};

struct ReportResult {
  std::string html_path;
  std::vector<ReportPlot> plots;  // in the order shown
  ReportFigures figures;
};

// Builds RUNDIR/report/ and RUNDIR/report.html. Throws std::runtime_error when the log or the
// scenario cannot be read or gnuplot fails on a script; missing channels only skip plots.
ReportResult buildReport(const std::string& run_dir, const ReportOptions& options = {});

}  // namespace attsim::tools
