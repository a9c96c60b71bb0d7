// Tests of attsim::Random (core/random.hpp): the engine is checked against the published reference
// definitions (xoshiro256**, splitmix64, FNV-1a), the first outputs for fixed seeds are pinned, and the
// distributions are checked statistically with seeded, reproducible samples.
#include "core/random.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <iomanip>
#include <sstream>
#include <string>
#include <vector>

namespace attsim {
namespace {

// ---- Reference definitions, transcribed in the test from the published algorithms ----
// xoshiro256** 1.0, Blackman & Vigna, https://prng.di.unimi.it/xoshiro256starstar.c
// splitmix64, Vigna, https://prng.di.unimi.it/splitmix64.c
std::uint64_t refRotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

struct RefXoshiro256StarStar {
  std::array<std::uint64_t, 4> s;
  std::uint64_t next() {
    const std::uint64_t result = refRotl(s[1] * 5, 7) * 9;
    const std::uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = refRotl(s[3], 45);
    return result;
  }
};

std::uint64_t refSplitMix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// The state the header documents: four consecutive splitmix64 outputs of the seed.
RefXoshiro256StarStar refSeeded(std::uint64_t seed) {
  RefXoshiro256StarStar r{};
  for (auto& word : r.s) word = refSplitMix64(seed);
  return r;
}

// [0,1) from the top 53 bits, as the header documents.
double refUniform(RefXoshiro256StarStar& r) { return static_cast<double>(r.next() >> 11) * 0x1.0p-53; }

// Regularised upper incomplete gamma Q(a, x) (series for x < a + 1, Lentz continued fraction
// otherwise; Numerical Recipes §6.2), for chi-square p-values: p = Q(dof/2, chi2/2).
double upperRegularizedGamma(double a, double x) {
  constexpr double kEps = 1e-15;
  constexpr int kMaxIter = 100000;
  if (x <= 0.0) return 1.0;
  const double log_prefactor = -x + a * std::log(x) - std::lgamma(a);
  if (x < a + 1.0) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < kMaxIter; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::fabs(term) < std::fabs(sum) * kEps) break;
    }
    return 1.0 - sum * std::exp(log_prefactor);
  }
  constexpr double kTiny = 1e-300;
  double b = x + 1.0 - a, c = 1.0 / kTiny, d = 1.0 / b, h = d;
  for (int i = 1; i < kMaxIter; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = b + an / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::fabs(delta - 1.0) < kEps) break;
  }
  return std::exp(log_prefactor) * h;
}

double chiSquarePValue(double chi2, int dof) { return upperRegularizedGamma(0.5 * dof, 0.5 * chi2); }

// Measured values are recorded in the test XML (--gtest_output=xml) in scientific notation.
std::string sci(double x) {
  std::ostringstream out;
  out << std::setprecision(4) << std::scientific << x;
  return out.str();
}

double standardNormalCdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

// A goodness-of-fit test at this level fails by chance once in a thousand seeds; the seeds below are
// fixed, so the test is deterministic, and a real defect gives p-values many orders smaller.
constexpr double kMinPValue = 1e-3;
// Sample moments within this many standard errors of their expectation.
constexpr double kStandardErrors = 5.0;
constexpr int kStatSamples = 1000000;

// ---- The engine against the published reference ----

TEST(Random, ReferenceTranscriptionReproducesPublishedXoshiroVector) {
  // Published outputs of xoshiro256** from the state {1, 2, 3, 4} (the test vector of the reference
  // implementation, also used by Rust's rand_xoshiro).
  RefXoshiro256StarStar r{{1, 2, 3, 4}};
  const std::uint64_t published[] = {11520ULL,
                                     0ULL,
                                     1509978240ULL,
                                     1215971899390074240ULL,
                                     1216172134540287360ULL,
                                     607988272756665600ULL,
                                     16172922978634559625ULL,
                                     8476171486693032832ULL,
                                     10595114339597558777ULL,
                                     2904607092377533576ULL};
  for (std::uint64_t expected : published) EXPECT_EQ(r.next(), expected);
}

TEST(Random, ReferenceTranscriptionReproducesPublishedSplitMix64Vector) {
  std::uint64_t x = 0;  // published first outputs of splitmix64 seeded with 0
  EXPECT_EQ(refSplitMix64(x), 0xE220A8397B1DCDAFULL);
  EXPECT_EQ(refSplitMix64(x), 0x6E789E6AA1B965F4ULL);
  EXPECT_EQ(refSplitMix64(x), 0x06C45D188009454FULL);
  EXPECT_EQ(refSplitMix64(x), 0xF88BB8A8724C81ECULL);
}

TEST(Random, EngineIsXoshiro256StarStarSeededBySplitMix64) {
  for (std::uint64_t seed : {0ULL, 1ULL, 42ULL, 0xDEADBEEFCAFEF00DULL, ~0ULL}) {
    Random rng(seed);
    RefXoshiro256StarStar ref = refSeeded(seed);
    for (int i = 0; i < 1000; ++i) ASSERT_EQ(rng.nextU64(), ref.next()) << "seed " << seed << " draw " << i;
  }
}

TEST(Random, UniformIsTop53BitsOfTheEngine) {
  Random rng(7);
  RefXoshiro256StarStar ref = refSeeded(7);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(rng.uniform(), refUniform(ref));  // exact: no rounding
}

TEST(Random, NormalIsMarsagliaPolarOnTheEngineUniforms) {
  Random rng(11);
  RefXoshiro256StarStar ref = refSeeded(11);
  // Marsaglia & Bray (1964): (u, v) uniform in the unit disc, both u·f and v·f are N(0,1).
  constexpr double kRelTol = 1e-15;  // same formula, same libm: only the order of operations may differ
  for (int pair = 0; pair < 500; ++pair) {
    double u, v, s;
    do {
      u = 2.0 * refUniform(ref) - 1.0;
      v = 2.0 * refUniform(ref) - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt(-2.0 * std::log(s) / s);
    const double first = rng.normal(), second = rng.normal();
    ASSERT_NEAR(first, u * f, kRelTol * std::fabs(u * f) + 1e-300);
    ASSERT_NEAR(second, v * f, kRelTol * std::fabs(v * f) + 1e-300);
  }
}

TEST(Random, StreamNameHashIsFnv1a64) {
  // Published FNV-1a 64-bit test vectors (Fowler, Noll, Vo).
  EXPECT_EQ(hashName(""), 0xCBF29CE484222325ULL);
  EXPECT_EQ(hashName("a"), 0xAF63DC4C8601EC8CULL);
  EXPECT_EQ(hashName("foobar"), 0x85944171F73967E8ULL);
}

TEST(Random, NamedStreamSeedIsSeedXorRotatedNameHash) {
  // The documented derivation; it is part of the run-reproducibility contract (DESIGN.md §5).
  const std::uint64_t derived = 5ULL ^ refRotl(hashName("attsim-gyro"), 17);
  Random named(5, "attsim-gyro");
  RefXoshiro256StarStar ref = refSeeded(derived);
  for (int i = 0; i < 100; ++i) ASSERT_EQ(named.nextU64(), ref.next());
}

// ---- Pinned outputs ----
// These values were computed ONCE with this implementation and are pinned on purpose: any change
// to the engine, the seeding, the stream derivation, the uniform or the normal transform changes
// every recorded run and must be a deliberate, announced change, not a silent one. Do not "update"
// them to make the test pass; find out why they moved.

TEST(Random, PinnedFirstOutputsForSeed42) {
  Random rng(42);
  EXPECT_EQ(rng.nextU64(), 1546998764402558742ULL);
  EXPECT_EQ(rng.nextU64(), 6990951692964543102ULL);
  EXPECT_EQ(rng.nextU64(), 12544586762248559009ULL);
  EXPECT_EQ(rng.nextU64(), 17057574109182124193ULL);
}

TEST(Random, PinnedFirstUniformsAndNormalsForSeed1Gyro) {
  Random u(1, "gyro");
  // Uniforms are exact dyadic rationals: compared exactly.
  EXPECT_EQ(u.uniform(), 0.97043429507794099);
  EXPECT_EQ(u.uniform(), 0.096231067408024784);
  EXPECT_EQ(u.uniform(), 0.082079795807347256);
  EXPECT_EQ(u.uniform(), 0.20212872034893914);
  // Normals go through log and sqrt; libm's log may differ by an ulp between platforms.
  constexpr double kLibmTol = 1e-14;
  Random n(1, "gyro");
  EXPECT_NEAR(n.normal(), 1.3353671311354245, kLibmTol);
  EXPECT_NEAR(n.normal(), -0.41244563477678009, kLibmTol);
  EXPECT_NEAR(n.normal(), 0.23961113755518415, kLibmTol);
  EXPECT_NEAR(n.normal(), -1.343351930020164, kLibmTol);
}

// ---- Streams ----

TEST(Random, SameSeedSameSequence) {
  Random a(42), b(42);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.nextU64(), b.nextU64());
}

TEST(Random, SameSeedAndStreamNameGiveSameSequence) {
  Random a(3, "star_tracker"), b(3, "star_tracker");
  for (int i = 0; i < 1000; ++i) {
    ASSERT_EQ(a.nextU64(), b.nextU64());
    ASSERT_EQ(a.normal(), b.normal());
  }
}

TEST(Random, DifferentStreamNamesOrSeedsGiveDifferentUncorrelatedSequences) {
  constexpr int kN = 100000;
  Random gyro(3, "gyro"), tracker(3, "star_tracker"), gyro_other_seed(4, "gyro");
  double sum_gt = 0.0, sum_gg = 0.0;
  int equal_gt = 0, equal_gg = 0;
  for (int i = 0; i < kN; ++i) {
    const double a = gyro.normal(), b = tracker.normal(), c = gyro_other_seed.normal();
    sum_gt += a * b;
    sum_gg += a * c;
    equal_gt += (a == b);
    equal_gg += (a == c);
  }
  EXPECT_EQ(equal_gt, 0);
  EXPECT_EQ(equal_gg, 0);
  // Sample correlation of independent N(0,1) streams has standard error 1/sqrt(N).
  const double se = 1.0 / std::sqrt(static_cast<double>(kN));
  EXPECT_LT(std::fabs(sum_gt / kN), kStandardErrors * se);
  EXPECT_LT(std::fabs(sum_gg / kN), kStandardErrors * se);
}

// ---- Distributions ----

TEST(Random, ChiSquarePValueMatchesClosedForms) {
  // Self-check of the p-value routine: dof 2 -> exp(-x/2); dof 1 -> erfc(sqrt(x/2)).
  for (double x : {0.1, 1.0, 5.0, 20.0, 80.0}) {
    EXPECT_NEAR(chiSquarePValue(x, 2), std::exp(-0.5 * x), 1e-13);
    EXPECT_NEAR(chiSquarePValue(x, 1), std::erfc(std::sqrt(0.5 * x)), 1e-13);
  }
  // Tabulated upper critical value for dof 100 at 0.001: 149.449 (NIST/SEMATECH e-Handbook,
  // table 1.3.6.7.4); the table's 3-decimal rounding moves p by < 1e-7.
  EXPECT_NEAR(chiSquarePValue(149.449, 100), 1e-3, 1e-5);
}

TEST(Random, NormalMomentsMatchStandardNormal) {
  Random rng(2024, "moments");
  double s1 = 0, s2 = 0, s3 = 0, s4 = 0;
  for (int i = 0; i < kStatSamples; ++i) {
    const double x = rng.normal();
    const double x2 = x * x;
    s1 += x;
    s2 += x2;
    s3 += x2 * x;
    s4 += x2 * x2;
  }
  const double n = kStatSamples;
  const double mean = s1 / n;
  const double var = s2 / n - mean * mean;
  // Standard errors of the moments of N(0,1): mean 1/sqrt(n), variance sqrt(2/n),
  // third moment sqrt(15/n), fourth moment sqrt(96/n) (Var x^3 = 15, Var x^4 = 105 - 9 = 96).
  RecordProperty("mean", sci(mean));
  RecordProperty("variance", sci(var));
  EXPECT_LT(std::fabs(mean), kStandardErrors / std::sqrt(n));
  EXPECT_LT(std::fabs(var - 1.0), kStandardErrors * std::sqrt(2.0 / n));
  EXPECT_LT(std::fabs(s3 / n), kStandardErrors * std::sqrt(15.0 / n));
  EXPECT_LT(std::fabs(s4 / n - 3.0), kStandardErrors * std::sqrt(96.0 / n));
}

TEST(Random, NormalPassesChiSquareGoodnessOfFit) {
  // Bins of width 0.1 on [-4, 4] plus the two tails; the smallest expected count (~16) is > 5.
  constexpr double kLow = -4.0, kHigh = 4.0, kWidth = 0.1;
  constexpr int kInner = 80;
  std::vector<long> counts(kInner + 2, 0);
  Random rng(99, "chi2-normal");
  for (int i = 0; i < kStatSamples; ++i) {
    const double x = rng.normal();
    int bin;
    if (x < kLow) bin = 0;
    else if (x >= kHigh) bin = kInner + 1;
    else bin = 1 + std::min(kInner - 1, static_cast<int>((x - kLow) / kWidth));
    ++counts[bin];
  }
  double chi2 = 0.0, min_expected = 1e300;
  for (int b = 0; b < kInner + 2; ++b) {
    const double lo = (b == 0) ? -INFINITY : kLow + (b - 1) * kWidth;
    const double hi = (b == kInner + 1) ? INFINITY : kLow + b * kWidth;
    const double expected = kStatSamples * (standardNormalCdf(hi) - standardNormalCdf(lo));
    min_expected = std::min(min_expected, expected);
    chi2 += (counts[b] - expected) * (counts[b] - expected) / expected;
  }
  ASSERT_GT(min_expected, 5.0);
  const double p = chiSquarePValue(chi2, kInner + 1);
  RecordProperty("chi2", sci(chi2));
  RecordProperty("p_value", sci(p));
  EXPECT_GT(p, kMinPValue) << "chi2 = " << chi2;
}

TEST(Random, UniformIsInHalfOpenUnitIntervalAndFlat) {
  constexpr int kBins = 100;
  std::vector<long> counts(kBins, 0);
  Random rng(5, "chi2-uniform");
  double sum = 0.0, lo = 1.0, hi = 0.0;
  for (int i = 0; i < kStatSamples; ++i) {
    const double u = rng.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    lo = std::min(lo, u);
    hi = std::max(hi, u);
    sum += u;
    ++counts[static_cast<int>(u * kBins)];
  }
  const double n = kStatSamples;
  EXPECT_LT(std::fabs(sum / n - 0.5), kStandardErrors * std::sqrt(1.0 / 12.0 / n));
  double chi2 = 0.0;
  const double expected = n / kBins;
  for (long c : counts) chi2 += (c - expected) * (c - expected) / expected;
  const double p = chiSquarePValue(chi2, kBins - 1);
  RecordProperty("chi2", sci(chi2));
  RecordProperty("p_value", sci(p));
  EXPECT_GT(p, kMinPValue) << "chi2 = " << chi2;
  // With 1e6 draws the extremes are within ~1e-5 of the ends (P(all > 1e-4) = e^-100).
  EXPECT_LT(lo, 1e-4);
  EXPECT_GT(hi, 1.0 - 1e-4);
}

TEST(Random, ScaledUniformNormalAndBernoulliHaveTheirMoments) {
  constexpr int kN = 200000;
  Random rng(8, "scaled");
  double su = 0, sn = 0, sn2 = 0;
  int hits = 0;
  for (int i = 0; i < kN; ++i) {
    const double u = rng.uniform(-2.0, 3.0);
    ASSERT_GE(u, -2.0);
    ASSERT_LT(u, 3.0);
    su += u;
    const double x = rng.normal(10.0, 0.5);
    sn += x;
    sn2 += (x - 10.0) * (x - 10.0);
    hits += rng.bernoulli(0.3);
  }
  const double n = kN;
  EXPECT_LT(std::fabs(su / n - 0.5), kStandardErrors * 5.0 / std::sqrt(12.0 * n));
  EXPECT_LT(std::fabs(sn / n - 10.0), kStandardErrors * 0.5 / std::sqrt(n));
  EXPECT_LT(std::fabs(sn2 / n - 0.25), kStandardErrors * 0.25 * std::sqrt(2.0 / n));
  EXPECT_LT(std::fabs(hits / n - 0.3), kStandardErrors * std::sqrt(0.3 * 0.7 / n));
}

}  // namespace
}  // namespace attsim
