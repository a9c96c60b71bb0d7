// attsim log info | export | replay (DESIGN.md §5). The work is in logger/log_tools.hpp and
// tools/log_replay.hpp; this file is the command line.
#include <iostream>
#include <optional>
#include <string>

#include "logger/log_tools.hpp"
#include "tools/commands.hpp"
#include "tools/log_replay.hpp"

namespace attsim::tools {
namespace {

struct LogInfoArgs {
  std::string log_path;
  bool json = false;
};

struct ExportArgs {
  std::string log_path;
  std::string csv_dir;
  std::string channels = ".*";
  double from_s = 0.0;
  double to_s = 0.0;
};

std::optional<double> optionalIf(const CLI::App* app, const char* name, double value) {
  return app->count(name) > 0 ? std::optional<double>(value) : std::nullopt;
}

}  // namespace

void addLogCommands(CLI::App& app, int* exit_code) {
  // attsim log info LOG
  CLI::App* log = app.add_subcommand("log", "inspect an LCM event log");
  log->require_subcommand(1);
  auto info_args = std::make_shared<LogInfoArgs>();
  CLI::App* info = log->add_subcommand(
      "info", "duration, channels, types, counts, rates, sequence gaps, sim-time span");
  info->add_option("LOG", info_args->log_path, "event log (split parts LOG.1 ... are read too)")
      ->required();
  info->add_flag("--json", info_args->json, "print JSON instead of a table");
  info->callback([info_args, exit_code] {
    try {
      const logger::LogSummary summary = logger::summarizeLog(info_args->log_path);
      std::cout << (info_args->json ? logger::logSummaryJson(summary) + "\n"
                                    : logger::formatLogSummary(summary));
      *exit_code = 0;
    } catch (const std::exception& e) {
      std::cerr << "attsim log info: " << e.what() << "\n";
      *exit_code = 1;
    }
  });

  // attsim export LOG --csv DIR
  auto export_args = std::make_shared<ExportArgs>();
  CLI::App* exporter =
      app.add_subcommand("export", "export an event log, one CSV per channel (17 digits)");
  exporter->add_option("LOG", export_args->log_path, "event log")->required();
  exporter->add_option("--csv", export_args->csv_dir, "output directory")->required();
  exporter->add_option("--channels", export_args->channels, "regex of channels to export");
  exporter->add_option("--from", export_args->from_s, "first sim time to export [s]");
  exporter->add_option("--to", export_args->to_s, "last sim time to export [s]");
  exporter->callback([export_args, exporter, exit_code] {
    try {
      logger::ExportOptions options;
      options.channel_regex = export_args->channels;
      options.from_sim_s = optionalIf(exporter, "--from", export_args->from_s);
      options.to_sim_s = optionalIf(exporter, "--to", export_args->to_s);
      const logger::ExportResult result =
          logger::exportCsv(export_args->log_path, export_args->csv_dir, options);
      std::cout << "wrote " << result.rows << " rows to " << result.files.size() << " files in "
                << export_args->csv_dir;
      if (result.skipped_unknown > 0) {
        std::cout << "; skipped " << result.skipped_unknown << " events of non-attsim types";
      }
      if (result.skipped_bad > 0) {
        std::cout << "; skipped " << result.skipped_bad << " undecodable attsim events";
      }
      std::cout << "\n";
      *exit_code = 0;
    } catch (const std::exception& e) {
      std::cerr << "attsim export: " << e.what() << "\n";
      *exit_code = 1;
    }
  });

  // attsim replay LOG
  auto replay_args = std::make_shared<ReplayOptions>();
  auto replay_from = std::make_shared<double>(0.0);
  auto replay_to = std::make_shared<double>(0.0);
  CLI::App* replay =
      app.add_subcommand("replay", "republish an event log on the bus, payloads unchanged");
  replay->add_option("LOG", replay_args->log_path, "event log")->required();
  replay->add_option("--lcm-url", replay_args->lcm_url, "LCM URL (default $LCM_DEFAULT_URL)");
  replay->add_option("--channels", replay_args->channel_regex, "regex of channels to replay");
  auto* speed = replay->add_option("--speed", replay_args->speed,
                                   "pace by the logged timestamps, X times real time");
  replay->add_flag("--fast", replay_args->fast, "as fast as possible")->excludes(speed);
  replay->add_option("--from", *replay_from, "first sim time to replay [s]");
  replay->add_option("--to", *replay_to, "last sim time to replay [s]");
  // attsim replay LOG --verify COMPONENT
  auto verify_args = std::make_shared<VerifyOptions>();
  auto* verify =
      replay->add_option("--verify", verify_args->component,
                         "instead of replaying: start COMPONENT (controller, gyro, star-tracker) "
                         "in lockstep on the log's scenario, feed it the logged inputs and "
                         "compare its outputs with the logged ones; exit 0 identical, "
                         "1 diverged, 2 could not verify");
  verify->check(CLI::IsMember({"controller", "gyro", "star-tracker"}));
  replay
      ->add_option("--program", verify_args->program,
                   "--verify: the program to start (default processes.<component>.command "
                   "of the logged scenario)")
      ->needs(verify);
  replay
      ->add_option("--set", verify_args->sets,
                   "--verify: override a scenario key of the component: key=value "
                   "(repeatable)")
      ->allow_extra_args(false)
      ->needs(verify);
  replay
      ->add_option("--timeout", verify_args->output_timeout_s,
                   "--verify: longest wait for one output [s of wall time]")
      ->check(CLI::PositiveNumber)
      ->needs(verify);
  replay
      ->add_option("--component-log-level", verify_args->log_level,
                   "--verify: --log-level of the component")
      ->needs(verify);
  replay->callback([replay_args, replay_from, replay_to, replay, verify, verify_args, exit_code] {
    if (verify->count() > 0) {
      try {
        VerifyOptions options = *verify_args;
        options.log_path = replay_args->log_path;
        options.lcm_url = replay_args->lcm_url;
        const VerifyResult result = verifyComponent(options);
        std::cout << formatVerifyResult(options, result);
        *exit_code = result.identical ? 0 : 1;
      } catch (const std::exception& e) {
        std::cerr << "attsim replay --verify: " << e.what() << "\n";
        *exit_code = 2;
      }
      return;
    }
    try {
      ReplayOptions options = *replay_args;
      options.from_sim_s = optionalIf(replay, "--from", *replay_from);
      options.to_sim_s = optionalIf(replay, "--to", *replay_to);
      const ReplayResult result = replayLog(options);
      std::cout << "published " << result.published << " events (skipped " << result.skipped
                << ") in " << result.wall_s << " s\n";
      *exit_code = 0;
    } catch (const std::exception& e) {
      std::cerr << "attsim replay: " << e.what() << "\n";
      *exit_code = 1;
    }
  });
}

}  // namespace attsim::tools
