// attsim report RUNDIR (DESIGN.md §5). The work is in tools/report_builder.hpp; this file is the
// command line.
#include <iostream>
#include <memory>
#include <string>

#include "tools/commands.hpp"
#include "tools/report_builder.hpp"

namespace attsim::tools {
namespace {

struct ReportArgs {
  std::string run_dir;
  std::string gnuplot = "gnuplot";
};

}  // namespace

void addReportCommands(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<ReportArgs>();
  CLI::App* report = app.add_subcommand(
      "report",
      "draw the plots of a run directory (gnuplot PNGs in RUNDIR/report/) and RUNDIR/report.html");
  report->add_option("RUNDIR", args->run_dir, "run directory (log.lcm, scenario.yaml)")
      ->required()
      ->check(CLI::ExistingDirectory);
  report->add_option("--gnuplot", args->gnuplot, "gnuplot program to run");
  report->callback([args, exit_code] {
    try {
      ReportOptions options;
      options.gnuplot = args->gnuplot;
      const ReportResult result = buildReport(args->run_dir, options);
      int drawn = 0;
      for (const ReportPlot& plot : result.plots) {
        if (plot.drawn) {
          ++drawn;
        } else {
          std::cout << plot.name << ": " << plot.note << "\n";
        }
      }
      std::cout << "wrote " << result.html_path << " with " << drawn << " of "
                << result.plots.size() << " plots\n";
      *exit_code = 0;
    } catch (const std::exception& e) {
      std::cerr << "attsim report: " << e.what() << "\n";
      *exit_code = 1;
    }
  });
}

}  // namespace attsim::tools
