#include "core/allan.hpp"

#include <cmath>
#include <stdexcept>

namespace attsim {

namespace {
std::vector<double> integrate(const std::vector<double>& rate, double sample_period_s) {
  // Kahan-compensated running sum: hours of 100 Hz data would otherwise lose digits in theta.
  std::vector<double> angle(rate.size() + 1, 0.0);
  double sum = 0.0, compensation = 0.0;
  for (std::size_t k = 0; k < rate.size(); ++k) {
    const double term = rate[k] * sample_period_s - compensation;
    const double next = sum + term;
    compensation = (next - sum) - term;
    sum = next;
    angle[k + 1] = sum;
  }
  return angle;
}
}  // namespace

double overlappingAllanDeviationFromAngle(const std::vector<double>& angle, double sample_period_s,
                                          std::size_t cluster_size) {
  if (!(sample_period_s > 0.0)) throw std::invalid_argument("Allan: sample period must be > 0");
  if (cluster_size == 0) throw std::invalid_argument("Allan: cluster size must be >= 1");
  if (angle.size() < 2 * cluster_size + 1) {
    throw std::invalid_argument("Allan: need at least 2 m + 1 angle samples");
  }
  const std::size_t m = cluster_size;
  const std::size_t terms = angle.size() - 2 * m;
  double sum = 0.0;
  for (std::size_t k = 0; k < terms; ++k) {
    const double second_difference = angle[k + 2 * m] - 2.0 * angle[k + m] + angle[k];
    sum += second_difference * second_difference;
  }
  const double tau = static_cast<double>(m) * sample_period_s;
  return std::sqrt(sum / (2.0 * tau * tau * static_cast<double>(terms)));
}

double overlappingAllanDeviation(const std::vector<double>& rate, double sample_period_s,
                                 std::size_t cluster_size) {
  return overlappingAllanDeviationFromAngle(integrate(rate, sample_period_s), sample_period_s,
                                            cluster_size);
}

std::vector<AllanPoint> overlappingAllanDeviationCurve(const std::vector<double>& rate,
                                                       double sample_period_s,
                                                       int points_per_decade) {
  if (points_per_decade < 1) throw std::invalid_argument("Allan: points_per_decade must be >= 1");
  const std::vector<double> angle = integrate(rate, sample_period_s);
  std::vector<AllanPoint> curve;
  const std::size_t max_m = rate.size() / 2;
  std::size_t previous = 0;
  for (int i = 0;; ++i) {
    const auto m = static_cast<std::size_t>(
        std::floor(std::pow(10.0, static_cast<double>(i) / points_per_decade)));
    if (m > max_m) break;
    if (m == previous) continue;
    previous = m;
    AllanPoint point;
    point.cluster_size = m;
    point.tau_s = static_cast<double>(m) * sample_period_s;
    point.num_terms = angle.size() - 2 * m;
    point.deviation = overlappingAllanDeviationFromAngle(angle, sample_period_s, m);
    curve.push_back(point);
  }
  return curve;
}

}  // namespace attsim
