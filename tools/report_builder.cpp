// `attsim report`: see report_builder.hpp.
#include "tools/report_builder.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "attsim/actuator_command_t.hpp"
#include "attsim/attitude_estimate_t.hpp"
#include "attsim/attitude_reference_t.hpp"
#include "attsim/attitude_truth_t.hpp"
#include "attsim/gyro_t.hpp"
#include "core/channels.hpp"
#include "core/quaternion.hpp"
#include "core/scenario.hpp"
#include "logger/log_file.hpp"
#include "logger/log_tools.hpp"

namespace attsim::tools {
namespace {

namespace fs = std::filesystem;

constexpr double kArcsecPerRad = 180.0 / M_PI * 3600.0;
constexpr double kDegPerRad = 180.0 / M_PI;
constexpr double kMicrosPerSecond = 1e6;
constexpr double kMilliNewtonMetrePerNewtonMetre = 1e3;
// Headroom above the largest plotted value so a curve does not sit on the frame.
constexpr double kRangeHeadroom = 1.2;
// Allan deviation points per decade of averaging time (the usual density of a gyro data sheet).
constexpr int kAllanPointsPerDecade = 10;

// Everything the plots need, decoded from the log and keyed by header.sim_utime (a resent copy of
// a message replaces the first one: in lockstep both carry the same bytes).
struct RunData {
  std::map<std::int64_t, attitude_truth_t> truth;
  std::map<std::int64_t, gyro_t> gyro;
  std::map<std::int64_t, attitude_estimate_t> estimate;
  std::map<std::int64_t, attitude_reference_t> reference;
  std::map<std::int64_t, actuator_command_t> command;
  std::int64_t decode_errors = 0;
};

template <typename Message>
bool decodeInto(const logger::LoggedEvent& event, std::map<std::int64_t, Message>* out) {
  Message msg;
  if (msg.decode(event.data.data(), 0, static_cast<int>(event.data.size())) < 0) return false;
  (*out)[msg.header.sim_utime] = msg;
  return true;
}

RunData readRun(const std::string& log_path, const std::string& prefix) {
  RunData data;
  logger::LogFileReader reader(log_path);
  logger::LoggedEvent event;
  while (reader.next(&event)) {
    bool ok = true;
    if (event.channel == prefix + channels::kAttTruth) {
      ok = decodeInto(event, &data.truth);
    } else if (event.channel == prefix + channels::kGyro) {
      ok = decodeInto(event, &data.gyro);
    } else if (event.channel == prefix + channels::kAttEstimate) {
      ok = decodeInto(event, &data.estimate);
    } else if (event.channel == prefix + channels::kAttReference) {
      ok = decodeInto(event, &data.reference);
    } else if (event.channel == prefix + channels::kActuatorCmd) {
      ok = decodeInto(event, &data.command);
    }
    if (!ok) ++data.decode_errors;
  }
  return data;
}

double seconds(std::int64_t sim_utime) {
  return static_cast<double>(sim_utime) / kMicrosPerSecond;
}

void writeText(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

std::string num(double value) {
  if (!std::isfinite(value)) return "NaN";
  std::ostringstream s;
  s << std::setprecision(10) << value;
  return s.str();
}

std::string htmlEscape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

// Runs `gnuplot NAME.gp` in dir; its messages go to NAME.gnuplot.log. Throws on failure.
void runGnuplot(const std::string& gnuplot, const fs::path& dir, const std::string& name) {
  const std::string script = name + ".gp";
  const std::string log = (dir / (name + ".gnuplot.log")).string();
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed for gnuplot");
  if (pid == 0) {
    if (::chdir(dir.c_str()) != 0 || !std::freopen(log.c_str(), "w", stderr) ||
        !std::freopen(log.c_str(), "a", stdout)) {
      ::_exit(126);
    }
    ::execlp(gnuplot.c_str(), gnuplot.c_str(), script.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::ifstream in(log);
    std::stringstream messages;
    messages << in.rdbuf();
    throw std::runtime_error(gnuplot + " failed on " + (dir / script).string() + " (status " +
                             std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) +
                             "): " + messages.str());
  }
}

// The start of every script: PNG of a fixed size, channel names printed as they are.
std::string scriptHead(const std::string& name, int width, int height) {
  std::ostringstream gp;
  gp << "set terminal pngcairo noenhanced size " << width << "," << height
     << " font 'Sans,10'\n"
     << "set output '" << name << ".png'\n"
     << "set grid\n"
     << "set key top right opaque box\n";
  return gp.str();
}

class ReportWriter {
 public:
  ReportWriter(fs::path dir, ReportOptions options)
      : dir_(std::move(dir)), options_(std::move(options)) {}

  // Writes NAME.dat and NAME.gp and runs gnuplot.
  void draw(ReportPlot* plot, const std::string& data, const std::string& script) {
    writeText(dir_ / (plot->name + ".dat"), data);
    writeText(dir_ / (plot->name + ".gp"), script);
    runGnuplot(options_.gnuplot, dir_, plot->name);
    plot->drawn = true;
  }

 private:
  fs::path dir_;
  ReportOptions options_;
};

ReportPlot makePlot(const std::string& name, const std::string& title) {
  ReportPlot plot;
  plot.name = name;
  plot.title = title;
  return plot;
}

std::string missing(const std::vector<std::pair<std::string, bool>>& needs) {
  std::string names;
  for (const auto& [channel, present] : needs) {
    if (present) continue;
    names += (names.empty() ? "" : ", ") + channel;
  }
  return names.empty() ? "" : "skipped: no " + names + " messages in the log";
}

// True pointing error: ATT_TRUTH vs ATT_REFERENCE at the same sim time, the error rotation
// vector of attitudeErrorVector (q_true = q_ref ⊗ δq(δθ)), per axis of the reference frame.
ReportPlot pointingPlot(const RunData& run, const std::string& prefix, ReportWriter* writer,
                        ReportFigures* figures) {
  ReportPlot plot = makePlot("pointing_error", "True pointing error (truth vs reference)");
  plot.note = missing({{prefix + channels::kAttTruth, !run.truth.empty()},
                       {prefix + channels::kAttReference, !run.reference.empty()}});
  if (!plot.note.empty()) return plot;
  std::ostringstream dat;
  dat << "# t_s |dtheta_x| |dtheta_y| |dtheta_z| |dtheta| [arcsec]\n";
  for (const auto& [t, ref] : run.reference) {
    const auto truth = run.truth.find(t);
    if (truth == run.truth.end()) continue;
    const Vec3 err = attitudeErrorVector(Quaternion::fromArray(ref.q_ib),
                                         Quaternion::fromArray(truth->second.q_ib)) *
                     kArcsecPerRad;
    dat << num(seconds(t)) << ' ' << num(std::abs(err.x())) << ' ' << num(std::abs(err.y()))
        << ' ' << num(std::abs(err.z())) << ' ' << num(err.norm()) << '\n';
    ++figures->pointing_samples;
  }
  if (figures->pointing_samples == 0) {
    plot.note = "skipped: no ATT_REFERENCE message has an ATT_TRUTH at the same sim time";
    return plot;
  }
  std::ostringstream gp;
  gp << scriptHead(plot.name, 1100, 600) << "set logscale y\n"
     << "set format y '%.0e'\n"
     << "set xlabel 'sim time [s]'\nset ylabel 'pointing error [arcsec]'\n"
     << "set title 'true pointing error per axis, |attitudeErrorVector(q_ref, q_true)|'\n"
     << "plot '" << plot.name << ".dat' u 1:2 w l lw 1.5 t 'x', '' u 1:3 w l lw 1.5 t 'y', "
     << "'' u 1:4 w l lw 1.5 t 'z', '' u 1:5 w l lw 1 dt 2 lc 'black' t 'total angle'\n";
  writer->draw(&plot, dat.str(), gp.str());
  return plot;
}

// Estimation error δθ = attitudeErrorVector(q_est, q_true) (the MEKF's error state: q_true =
// q_est ⊗ δq(δθ)) with the estimator's own ±3σ per axis.
ReportPlot estimationPlot(const RunData& run, const std::string& prefix, ReportWriter* writer,
                          ReportFigures* figures) {
  ReportPlot plot = makePlot("estimation_error", "Estimation error with the estimator's ±3σ");
  plot.note = missing({{prefix + channels::kAttTruth, !run.truth.empty()},
                       {prefix + channels::kAttEstimate, !run.estimate.empty()}});
  if (!plot.note.empty()) return plot;
  std::ostringstream dat;
  dat << "# t_s dtheta_x dtheta_y dtheta_z 3sigma_x 3sigma_y 3sigma_z [arcsec] state\n";
  double range = 0.0;      // largest |error| or 3σ while tracking: the y range
  double any_range = 0.0;  // the same over every initialised estimate (no tracking phase)
  std::size_t rows = 0;
  for (const auto& [t, est] : run.estimate) {
    if (est.state == attitude_estimate_t::STATE_UNINITIALISED) continue;
    const auto truth = run.truth.find(t);
    if (truth == run.truth.end()) continue;
    const Vec3 err = attitudeErrorVector(Quaternion::fromArray(est.q_ib),
                                         Quaternion::fromArray(truth->second.q_ib)) *
                     kArcsecPerRad;
    dat << num(seconds(t));
    for (int i = 0; i < 3; ++i) dat << ' ' << num(err[i]);
    bool inside = true;
    for (int i = 0; i < 3; ++i) {
      const double three_sigma = 3.0 * est.sigma_att_rad[i] * kArcsecPerRad;
      dat << ' ' << num(three_sigma);
      inside = inside && std::abs(err[i]) <= three_sigma;
      if (est.state == attitude_estimate_t::STATE_TRACKING) {
        range = std::max({range, three_sigma, std::abs(err[i])});
      }
      any_range = std::max({any_range, three_sigma, std::abs(err[i])});
    }
    dat << ' ' << static_cast<int>(est.state) << '\n';
    ++rows;
    ++figures->estimate_samples;
    if (inside) ++figures->estimate_inside_3sigma;
  }
  if (rows == 0) {
    plot.note = "skipped: no initialised ATT_ESTIMATE has an ATT_TRUTH at the same sim time";
    return plot;
  }
  if (figures->estimate_samples > 0) {
    std::ostringstream note;
    note << std::fixed << std::setprecision(1)
         << 100.0 * static_cast<double>(figures->estimate_inside_3sigma) /
                static_cast<double>(figures->estimate_samples)
         << " % of " << figures->estimate_samples
         << " initialised estimates have every axis inside ±3σ (99.7 % expected per axis for a "
            "consistent filter)";
    if (range == 0.0) range = any_range;
    plot.note = note.str();
  }
  std::ostringstream gp;
  gp << scriptHead(plot.name, 1100, 900) << "set multiplot layout 3,1 title "
     << "'estimation error attitudeErrorVector(q_est, q_true) and +-3 sigma_att'\n";
  if (range > 0.0) gp << "set yrange [" << -range * kRangeHeadroom << ":" << range * kRangeHeadroom << "]\n";
  const char* axes = "xyz";
  for (int i = 0; i < 3; ++i) {
    gp << "set ylabel '" << axes[i] << " [arcsec]'\n";
    if (i == 2) gp << "set xlabel 'sim time [s]'\n";
    gp << "plot '" << plot.name << ".dat' u 1:" << 2 + i << " w l lw 1.2 t 'error " << axes[i]
       << "', '' u 1:" << 5 + i << " w l lc 'red' dt 2 t '+3 sigma', '' u 1:(-$" << 5 + i
       << ") w l lc 'red' dt 2 t '-3 sigma'\n";
  }
  gp << "unset multiplot\n";
  writer->draw(&plot, dat.str(), gp.str());
  return plot;
}

ReportPlot ratesPlot(const RunData& run, const std::string& prefix, ReportWriter* writer) {
  ReportPlot plot = makePlot("body_rates", "Body rates (truth) and reference rates");
  plot.note = missing({{prefix + channels::kAttTruth, !run.truth.empty()}});
  if (!plot.note.empty()) return plot;
  std::ostringstream dat;
  dat << "# index 0: truth t_s omega_b x y z [deg/s]\n";
  for (const auto& [t, truth] : run.truth) {
    dat << num(seconds(t));
    for (double w : truth.omega_b) dat << ' ' << num(w * kDegPerRad);
    dat << '\n';
  }
  dat << "\n\n# index 1: reference t_s omega_b x y z [deg/s]\n";
  for (const auto& [t, ref] : run.reference) {
    dat << num(seconds(t));
    for (double w : ref.omega_b) dat << ' ' << num(w * kDegPerRad);
    dat << '\n';
  }
  if (run.reference.empty()) {
    plot.note = "no " + prefix + "ATT_REFERENCE messages: reference rates not shown";
    dat << "0 NaN NaN NaN\n";  // an empty block would make gnuplot fail
  }
  std::ostringstream gp;
  gp << scriptHead(plot.name, 1100, 600) << "set xlabel 'sim time [s]'\n"
     << "set ylabel 'rate [deg/s]'\nset title 'body rate omega_b (solid) and reference (dashed)'\n"
     << "plot '" << plot.name << ".dat' index 0 u 1:2 w l lc 1 t 'x', '' index 0 u 1:3 w l lc 2 "
     << "t 'y', '' index 0 u 1:4 w l lc 3 t 'z', '' index 1 u 1:2 w l lc 1 dt 2 t 'ref x', '' "
     << "index 1 u 1:3 w l lc 2 dt 2 t 'ref y', '' index 1 u 1:4 w l lc 3 dt 2 t 'ref z'\n";
  writer->draw(&plot, dat.str(), gp.str());
  return plot;
}

ReportPlot torquePlot(const RunData& run, const std::string& prefix, ReportWriter* writer) {
  ReportPlot plot =
      makePlot("torques", "Commanded (ACTUATOR_CMD) and applied (ATT_TRUTH) control torque");
  plot.note = missing({{prefix + channels::kAttTruth, !run.truth.empty()},
                       {prefix + channels::kActuatorCmd, !run.command.empty()}});
  if (!plot.note.empty()) return plot;
  std::ostringstream dat;
  dat << "# index 0: commanded t_s(valid_from) torque_b x y z [mN m]\n";
  for (const auto& [t, cmd] : run.command) {
    dat << num(seconds(cmd.valid_from_sim_utime));
    for (double v : cmd.torque_b) dat << ' ' << num(v * kMilliNewtonMetrePerNewtonMetre);
    dat << '\n';
  }
  dat << "\n\n# index 1: applied t_s torque_control_b x y z [mN m]\n";
  for (const auto& [t, truth] : run.truth) {
    dat << num(seconds(t));
    for (double v : truth.torque_control_b) dat << ' ' << num(v * kMilliNewtonMetrePerNewtonMetre);
    dat << '\n';
  }
  std::ostringstream gp;
  gp << scriptHead(plot.name, 1100, 900)
     << "set multiplot layout 3,1 title 'control torque: commanded (zero-order hold steps) and "
        "applied'\n";
  const char* axes = "xyz";
  for (int i = 0; i < 3; ++i) {
    gp << "set ylabel '" << axes[i] << " [mN m]'\n";
    if (i == 2) gp << "set xlabel 'sim time [s]'\n";
    gp << "plot '" << plot.name << ".dat' index 0 u 1:" << 2 + i
       << " w steps lw 2 t 'commanded', '' index 1 u 1:" << 2 + i
       << " w l lw 1 lc 'black' t 'applied'\n";
  }
  gp << "unset multiplot\n";
  writer->draw(&plot, dat.str(), gp.str());
  return plot;
}

ReportPlot wheelPlot(const RunData& run, const std::string& prefix, const Scenario& scenario,
                     ReportWriter* writer) {
  ReportPlot plot = makePlot("wheel_speeds", "Reaction wheel speeds and their limits");
  plot.note = missing({{prefix + channels::kAttTruth, !run.truth.empty()}});
  if (!plot.note.empty()) return plot;
  const int wheels = run.truth.begin()->second.num_wheels;
  if (wheels <= 0) {
    plot.note = "skipped: no reaction wheels (ideal body-torque actuator)";
    return plot;
  }
  std::set<double> limits;
  const std::size_t configured = scenario.listSize("spacecraft.wheels");
  for (std::size_t i = 0; i < configured; ++i) {
    const std::string key = "spacecraft.wheels[" + std::to_string(i) + "].max_speed";
    if (scenario.has(key)) limits.insert(scenario.getDouble(key));
  }
  std::ostringstream dat;
  dat << "# t_s wheel_speed[0.." << wheels - 1 << "] [rad/s]\n";
  for (const auto& [t, truth] : run.truth) {
    dat << num(seconds(t));
    for (int i = 0; i < wheels; ++i) {
      dat << ' ' << (i < truth.num_wheels ? num(truth.wheel_speed[i]) : "NaN");
    }
    dat << '\n';
  }
  std::ostringstream gp;
  gp << scriptHead(plot.name, 1100, 600) << "set xlabel 'sim time [s]'\n"
     << "set ylabel 'wheel speed [rad/s]'\nset title 'wheel speeds and +-max_speed'\n"
     << "plot ";
  for (int i = 0; i < wheels; ++i) {
    gp << (i == 0 ? "'" + plot.name + ".dat'" : std::string(", ''")) << " u 1:" << 2 + i
       << " w l lw 1.5 t 'wheel " << i << "'";
  }
  for (double limit : limits) {
    gp << ", " << num(limit) << " w l lc 'red' dt 2 t '+max_speed " << num(limit) << "', -"
       << num(limit) << " w l lc 'red' dt 2 t '-max_speed'";
  }
  gp << "\n";
  if (limits.empty()) plot.note = "the scenario names no max_speed: limits not drawn";
  writer->draw(&plot, dat.str(), gp.str());
  return plot;
}

// Allan deviation of the gyro's error: measured delta_theta_b minus the true increment of
// ATT_TRUTH.theta_b over the same interval, so the body's own motion does not enter.
ReportPlot allanPlot(const RunData& run, const std::string& prefix, const Scenario& scenario,
                     ReportWriter* writer, ReportFigures* figures) {
  ReportPlot plot = makePlot("gyro_allan", "Gyro Allan deviation against the configured noise");
  plot.note = missing({{prefix + channels::kAttTruth, !run.truth.empty()},
                       {prefix + channels::kGyro, !run.gyro.empty()}});
  if (!plot.note.empty()) return plot;
  figures->gyro_period_s = 1.0 / scenario.getDouble("sensors.gyro.rate_hz");
  figures->gyro_arw = scenario.getDouble("sensors.gyro.arw");
  figures->gyro_rrw = scenario.getDouble("sensors.gyro.rrw");
  const auto period_us =
      static_cast<std::int64_t>(std::llround(figures->gyro_period_s * kMicrosPerSecond));
  // The longest run of consecutive valid samples at the configured period with truth at both ends.
  std::vector<std::vector<double>> best(3), current(3);
  std::int64_t last_t = -1;
  auto closeRun = [&] {
    if (current[0].size() > best[0].size()) best = current;
    for (auto& axis : current) axis.clear();
  };
  for (const auto& [t, gyro] : run.gyro) {
    const auto interval_us = static_cast<std::int64_t>(std::llround(gyro.interval_s * kMicrosPerSecond));
    const auto end = run.truth.find(t);
    const auto start = run.truth.find(t - interval_us);
    const bool usable = gyro.valid && interval_us == period_us && end != run.truth.end() &&
                        start != run.truth.end();
    if (!usable) {
      closeRun();
      last_t = -1;
      continue;
    }
    if (last_t >= 0 && t - last_t != period_us) closeRun();
    for (int i = 0; i < 3; ++i) {
      const double true_increment = end->second.theta_b[i] - start->second.theta_b[i];
      current[i].push_back((gyro.delta_theta_b[i] - true_increment) / gyro.interval_s);
    }
    last_t = t;
  }
  closeRun();
  // Three samples make the smallest Allan variance (one second difference).
  if (best[0].size() < 3) {
    plot.note = "skipped: fewer than 3 consecutive valid GYRO samples with matching ATT_TRUTH";
    return plot;
  }
  for (int i = 0; i < 3; ++i) {
    figures->gyro_allan[i] =
        overlappingAllanDeviationCurve(best[i], figures->gyro_period_s, kAllanPointsPerDecade);
  }
  std::ostringstream dat;
  dat << "# tau_s adev_x adev_y adev_z [rad/s] (gyro minus truth, " << best[0].size()
      << " samples)\n";
  for (std::size_t k = 0; k < figures->gyro_allan[0].size(); ++k) {
    dat << num(figures->gyro_allan[0][k].tau_s);
    for (int i = 0; i < 3; ++i) dat << ' ' << num(figures->gyro_allan[i][k].deviation);
    dat << '\n';
  }
  std::ostringstream gp;
  gp << scriptHead(plot.name, 1000, 700) << "set logscale xy\nset format y '%.0e'\n"
     << "set xlabel 'averaging time tau [s]'\nset ylabel 'Allan deviation [rad/s]'\n"
     << "set title 'gyro error Allan deviation (" << best[0].size() << " samples)'\n"
     << "arw = " << num(figures->gyro_arw) << "\nrrw = " << num(figures->gyro_rrw) << "\n"
     << "plot '" << plot.name << ".dat' u 1:2 w lp pt 7 ps 0.6 t 'x', '' u 1:3 w lp pt 7 ps 0.6 "
     << "t 'y', '' u 1:4 w lp pt 7 ps 0.6 t 'z', arw/sqrt(x) w l lc 'black' dt 2 lw 2 t "
     << "'sigma_v/sqrt(tau)', rrw*sqrt(x/3) w l lc 'red' dt 2 lw 2 t 'sigma_u sqrt(tau/3)'\n";
  if (figures->gyro_rrw <= 0.0) {
    // log scale cannot draw an all-zero line; say so instead.
    std::string script = gp.str();
    const std::string rrw_term = ", rrw*sqrt(x/3) w l lc 'red' dt 2 lw 2 t 'sigma_u sqrt(tau/3)'";
    script.erase(script.find(rrw_term), rrw_term.size());
    gp.str(script);
    plot.note = "rrw = 0 in the scenario: no rate random walk line";
  }
  writer->draw(&plot, dat.str(), gp.str());
  return plot;
}

ReportPlot messagePlot(const logger::LogSummary& summary, ReportWriter* writer) {
  ReportPlot plot = makePlot("message_rates", "Message rates and sequence gaps per channel");
  if (summary.channels.empty()) {
    plot.note = "skipped: the log holds no messages";
    return plot;
  }
  std::ostringstream dat;
  dat << "# channel rate_per_sim_s rate_per_wall_s seq_gaps count\n";
  double max_rate = 0.0;
  std::int64_t max_gaps = 0;
  for (const auto& c : summary.channels) {
    dat << '"' << c.channel << "\" " << num(c.sim_rate_hz) << ' ' << num(c.rate_hz) << ' '
        << c.seq_gaps << ' ' << c.count << '\n';
    max_rate = std::max({max_rate, c.sim_rate_hz, c.rate_hz});
    max_gaps = std::max(max_gaps, c.seq_gaps);
  }
  std::ostringstream gp;
  gp << scriptHead(plot.name, 1100, 800) << "set multiplot layout 2,1\n"
     << "set style data histograms\nset style histogram clustered gap 1\n"
     << "set style fill solid 0.8 border -1\nset boxwidth 0.9\nset xtics rotate by -30\n"
     << "set yrange [0:" << num(max_rate > 0.0 ? max_rate * kRangeHeadroom : 1.0) << "]\n"
     << "set ylabel 'messages per second'\nset title 'message rate per channel'\n"
     << "plot '" << plot.name << ".dat' u 2:xtic(1) t 'per sim second', '' u 3 t "
     << "'per wall second'\n"
     << "set yrange [0:" << num(max_gaps > 0 ? static_cast<double>(max_gaps) * kRangeHeadroom : 1.0)
     << "]\nset ylabel 'missing seq numbers'\nset title 'sequence gaps per channel (holes left "
        "in the log)'\n"
     << "plot '" << plot.name << ".dat' u 4:xtic(1) lc 'red' t 'seq gaps'\n"
     << "unset multiplot\n";
  writer->draw(&plot, dat.str(), gp.str());
  return plot;
}

// A table of the summary's statistics objects ({count, mean, rms, p95, max, final}) and the
// whole document below it.
std::string summaryHtml(const fs::path& path) {
  if (!fs::exists(path)) return "<p>No summary.json in the run directory.</p>\n";
  nlohmann::json summary;
  try {
    std::ifstream in(path);
    summary = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    return "<p>summary.json could not be read: " + htmlEscape(e.what()) + "</p>\n";
  }
  std::ostringstream html;
  html << "<table>\n<tr><th>figure</th><th>value</th></tr>\n";
  std::function<void(const std::string&, const nlohmann::json&, int)> rows =
      [&](const std::string& key, const nlohmann::json& value, int depth) {
        if (value.is_object() && depth < 2 && key != "channels") {
          for (const auto& [k, v] : value.items()) rows(key.empty() ? k : key + "." + k, v, depth + 1);
        } else if (value.is_primitive()) {
          html << "<tr><td>" << htmlEscape(key) << "</td><td>" << htmlEscape(value.dump())
               << "</td></tr>\n";
        }
      };
  rows("", summary, 0);
  html << "</table>\n<details><summary>summary.json</summary><pre>" << htmlEscape(summary.dump(2))
       << "</pre></details>\n";
  return html.str();
}

}  // namespace

ReportResult buildReport(const std::string& run_dir, const ReportOptions& options) {
  const fs::path dir(run_dir);
  const fs::path log_path = dir / "log.lcm";
  const fs::path scenario_path = dir / "scenario.yaml";
  if (!fs::exists(log_path)) throw std::runtime_error("no log.lcm in " + run_dir);
  if (!fs::exists(scenario_path)) throw std::runtime_error("no scenario.yaml in " + run_dir);
  const Scenario scenario = Scenario::load(scenario_path.string());
  const std::string prefix = scenario.getString("run.prefix");
  const RunData run = readRun(log_path.string(), prefix);
  const logger::LogSummary log_summary = logger::summarizeLog(log_path.string());

  const fs::path report_dir = dir / "report";
  fs::create_directories(report_dir);
  ReportWriter writer(report_dir, options);
  ReportResult result;
  result.plots.push_back(pointingPlot(run, prefix, &writer, &result.figures));
  result.plots.push_back(estimationPlot(run, prefix, &writer, &result.figures));
  result.plots.push_back(ratesPlot(run, prefix, &writer));
  result.plots.push_back(torquePlot(run, prefix, &writer));
  result.plots.push_back(wheelPlot(run, prefix, scenario, &writer));
  result.plots.push_back(allanPlot(run, prefix, scenario, &writer, &result.figures));
  result.plots.push_back(messagePlot(log_summary, &writer));

  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>attsim report "
       << htmlEscape(dir.filename().string()) << "</title>\n<style>body{font-family:sans-serif;"
       << "margin:2em} img{max-width:100%;border:1px solid #ccc} table{border-collapse:collapse}"
       << " td,th{border:1px solid #ccc;padding:2px 8px;text-align:left} .note{color:#555}"
       << "</style></head><body>\n<h1>attsim report</h1>\n<p>Run directory: <code>"
       << htmlEscape(fs::absolute(dir).string()) << "</code>; log: " << log_summary.events
       << " events, sim time " << num(seconds(std::max<std::int64_t>(0, log_summary.first_sim_utime)))
       << " to " << num(seconds(std::max<std::int64_t>(0, log_summary.last_sim_utime))) << " s";
  if (!prefix.empty()) html << "; channel prefix <code>" << htmlEscape(prefix) << "</code>";
  if (run.decode_errors > 0) html << "; " << run.decode_errors << " messages did not decode";
  html << ".</p>\n<h2>Summary</h2>\n" << summaryHtml(dir / "summary.json");
  for (const ReportPlot& plot : result.plots) {
    html << "<h2>" << htmlEscape(plot.title) << "</h2>\n";
    if (plot.drawn) {
      html << "<img src=\"report/" << plot.name << ".png\" alt=\"" << htmlEscape(plot.title)
           << "\">\n";
    }
    if (!plot.note.empty()) html << "<p class=\"note\">" << htmlEscape(plot.note) << "</p>\n";
  }
  html << "</body></html>\n";
  result.html_path = (dir / "report.html").string();
  writeText(result.html_path, html.str());
  return result;
}

}  // namespace attsim::tools
