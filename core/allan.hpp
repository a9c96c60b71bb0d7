// Overlapping Allan deviation (IEEE Std 952-1997 annex C; Riley, NIST SP 1065 §5.2.4), the
// standard way to read a gyro's noise terms off its output:
//   angle random walk   sigma(tau) = sigma_v / sqrt(tau)        (slope -1/2)
//   rate random walk    sigma(tau) = sigma_u * sqrt(tau / 3)    (slope +1/2)
//   quantisation        sigma(tau) = sqrt(3) * Q / tau          (slope -1; Q = quantum / sqrt(12))
// Computed from the integrated angle so every cluster size costs O(N):
//   sigma^2(tau) = sum_k (theta_{k+2m} - 2 theta_{k+m} + theta_k)^2 / (2 tau^2 (N - 2m)), tau = m
//   tau0.
#pragma once

#include <cstddef>
#include <vector>

namespace attsim {

struct AllanPoint {
  double tau_s = 0.0;            // [s] averaging time m * tau0
  double deviation = 0.0;        // [unit of the rate samples] overlapping Allan deviation
  std::size_t cluster_size = 0;  // [-] m, samples per cluster
  std::size_t num_terms = 0;     // [-] overlapping second differences averaged (N - 2m)
};

// Overlapping Allan deviation of rate samples y_k (each the mean over sample_period_s) at
// tau = cluster_size * sample_period_s. Throws std::invalid_argument if the data hold fewer than
// 2 * cluster_size + 1 samples or the period is not positive.
double overlappingAllanDeviation(const std::vector<double>& rate, double sample_period_s,
                                 std::size_t cluster_size);

// The same from the integrated angle theta_k at the sample instants (theta has N + 1 entries for
// N rate samples), e.g. a gyro's accumulated delta_theta.
double overlappingAllanDeviationFromAngle(const std::vector<double>& angle, double sample_period_s,
                                          std::size_t cluster_size);

// Deviation at cluster sizes spaced about points_per_decade per decade, from 1 up to N / 2.
std::vector<AllanPoint> overlappingAllanDeviationCurve(const std::vector<double>& rate,
                                                       double sample_period_s,
                                                       int points_per_decade = 10);

}  // namespace attsim
