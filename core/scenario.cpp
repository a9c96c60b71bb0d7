// Scenario loading: merge (default <- file <- --set), validate against the default, normalise.
// See scenario.hpp for the rules. yaml-cpp nodes are handles: `a = b` on a bound node overwrites
// the node a refers to, so this file rebinds handles only with reset() and looks children up with
// const access (non-const operator[] inserts keys).
#include "core/scenario.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>

namespace attsim {
namespace {

// A quaternion written with ~7 digits (0.7071068) is off unit norm by ~1e-8; 1e-6 accepts
// hand-typed values and rejects real mistakes (a missing minus sign or a swapped component changes
// it by O(1)).
constexpr double kQuaternionNormTolerance = 1e-6;
// A direction vector shorter than this has no direction.
constexpr double kMinDirectionNorm = 1e-12;
// Inertia from CAD is symmetric to round-off; allow relative 1e-9 of the largest element.
constexpr double kInertiaSymmetryTolerance = 1e-9;
// The truth period must be a whole number of dynamics steps; 1e-9 relative absorbs the decimal
// representation of rates such as 1/0.001.
constexpr double kWholeStepsTolerance = 1e-9;

using Provenance = std::map<std::string, std::string>;

// ---------------------------------------------------------------- paths

struct Segment {
  bool is_index = false;
  std::string key;
  std::size_t index = 0;
};

std::string childPath(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}
std::string indexPath(const std::string& parent, std::size_t i) {
  return parent + "[" + std::to_string(i) + "]";
}

// "a.b[2].c" -> a, b, [2], c. Returns false on a malformed path.
bool parsePath(const std::string& path, std::vector<Segment>* segments) {
  segments->clear();
  std::size_t i = 0;
  if (path.empty()) return false;
  while (i < path.size()) {
    if (path[i] == '[') {
      const std::size_t close = path.find(']', i);
      if (close == std::string::npos || close == i + 1 || segments->empty()) return false;
      const std::string digits = path.substr(i + 1, close - i - 1);
      if (!std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
        return false;
      Segment s;
      s.is_index = true;
      s.index = static_cast<std::size_t>(std::stoull(digits));
      segments->push_back(s);
      i = close + 1;
      if (i < path.size() && path[i] == '.') {
        ++i;
        if (i == path.size()) return false;
      } else if (i < path.size() && path[i] != '[') {
        return false;
      }
      continue;
    }
    std::size_t end = i;
    while (end < path.size() && path[end] != '.' && path[end] != '[') ++end;
    if (end == i) return false;
    Segment s;
    s.key = path.substr(i, end - i);
    segments->push_back(s);
    i = end;
    if (i < path.size() && path[i] == '.') {
      ++i;
      if (i == path.size()) return false;
    }
  }
  return true;
}

// The path with list indices replaced by [] ("spacecraft.wheels[2].inertia" ->
// "...wheels[].inertia").
std::string patternOf(const std::string& path) {
  std::string out;
  for (std::size_t i = 0; i < path.size(); ++i) {
    out += path[i];
    if (path[i] == '[') {
      while (i + 1 < path.size() && path[i + 1] != ']') ++i;
    }
  }
  return out;
}

// Matches a pattern with '*' standing for one map key.
bool matchesPattern(const std::string& pattern, const std::string& path) {
  const std::string p = patternOf(path);
  std::size_t i = 0, j = 0;
  while (i < pattern.size() && j < p.size()) {
    if (pattern[i] == '*') {
      ++i;
      while (j < p.size() && p[j] != '.' && p[j] != '[') ++j;
    } else if (pattern[i] == p[j]) {
      ++i;
      ++j;
    } else {
      return false;
    }
  }
  return i == pattern.size() && j == p.size();
}

std::string lastKey(const std::string& path) {
  const std::size_t dot = path.rfind('.');
  std::string key = dot == std::string::npos ? path : path.substr(dot + 1);
  const std::size_t bracket = key.find('[');
  return bracket == std::string::npos ? key : key.substr(0, bracket);
}

// The source (file or --set) that last gave `path` or one of its parents.
std::string sourceOf(const Provenance& provenance, std::string path) {
  while (true) {
    const auto it = provenance.find(path);
    if (it != provenance.end()) return it->second;
    if (path.empty()) return Scenario::kDefaultSourceName;
    const std::size_t cut = path.find_last_of(".[");
    path = cut == std::string::npos ? std::string() : path.substr(0, cut);
  }
}

// A layer replaced `path` whole: what earlier layers said about its children no longer applies.
void recordReplaced(Provenance* provenance, const std::string& path, const std::string& source) {
  for (auto it = provenance->lower_bound(path); it != provenance->end();) {
    const std::string& p = it->first;
    if (p.compare(0, path.size(), path) != 0) break;
    if (p.size() > path.size() && (p[path.size()] == '.' || p[path.size()] == '['))
      it = provenance->erase(it);
    else
      ++it;
  }
  (*provenance)[path] = source;
}

[[noreturn]] void throwAt(const std::string& source, const std::string& path,
                          const std::string& problem) {
  throw ScenarioError(source + ": key '" + path + "' " + problem);
}

// ---------------------------------------------------------------- scalars

std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

std::string didYouMean(const std::string& key, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_distance = std::numeric_limits<std::size_t>::max();
  for (const std::string& c : candidates) {
    std::size_t d = editDistance(key, c);
    // A prefix ("rate" for "rate_hz") is as good a guess as a one-letter typo.
    const bool prefix = key.size() >= 3 && (c.rfind(key, 0) == 0 || key.rfind(c, 0) == 0);
    if (prefix) d = std::min<std::size_t>(d, 1);
    if (d < best_distance) {
      best_distance = d;
      best = c;
    }
  }
  const std::size_t limit = std::max<std::size_t>(2, key.size() / 3);
  if (best.empty() || best_distance > limit) return "";
  return " (did you mean '" + best + "'?)";
}

std::string describe(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Null:
      return "nothing (null)";
    case YAML::NodeType::Scalar:
      return "'" + n.Scalar() + "'";
    case YAML::NodeType::Sequence:
      return n.size() == 0 ? std::string("an empty list") : "a list of " + std::to_string(n.size());
    case YAML::NodeType::Map:
      return "a map";
    default:
      return "an undefined value";
  }
}

// Plain (unquoted) scalars are typed by their text; a quoted scalar is always a string.
bool isPlain(const YAML::Node& n) {
  return n.IsScalar() && n.Tag() != "!";
}

std::optional<double> asNumber(const YAML::Node& n) {
  if (!isPlain(n)) return std::nullopt;
  const std::string& text = n.Scalar();
  if (text.empty()) return std::nullopt;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v))
    return std::nullopt;
  // strtod reads "inf", "nan" and hex; only decimal numbers are meant here.
  for (char c : text) {
    if (!(std::isdigit(static_cast<unsigned char>(c)) || c == '.' || c == 'e' || c == 'E' ||
          c == '+' || c == '-'))
      return std::nullopt;
  }
  return v;
}

bool isIntegerLiteral(const std::string& text) {
  std::size_t i = (!text.empty() && (text[0] == '-' || text[0] == '+')) ? 1 : 0;
  if (i == text.size()) return false;
  for (; i < text.size(); ++i)
    if (!std::isdigit(static_cast<unsigned char>(text[i]))) return false;
  return true;
}

std::optional<bool> asBool(const YAML::Node& n) {
  // YAML 1.2 core schema booleans only: "yes", "on", "n" stay strings (no Norway problem).
  if (!isPlain(n)) return std::nullopt;
  const std::string& t = n.Scalar();
  if (t == "true" || t == "True" || t == "TRUE") return true;
  if (t == "false" || t == "False" || t == "FALSE") return false;
  return std::nullopt;
}

// The shortest text that reads back as the same double (at most 17 significant digits):
// lossless like %.17g, but 0.3 stays "0.3" instead of "0.29999999999999999".
std::string formatDouble(double v) {
  char buffer[64];
  const std::to_chars_result r = std::to_chars(buffer, buffer + sizeof buffer, v);
  return std::string(buffer, r.ptr);
}

// A real-valued key's text always looks real ("600.0", not "600"), so getInt() can tell the
// integer keys (seed, max_restarts) from the rest.
// The mantissa always has a point ("5.0e+05"), which YAML 1.1 readers (PyYAML) need to see a float.
std::string formatReal(double v) {
  std::string text = formatDouble(v);
  const std::size_t e = text.find('e');
  const std::size_t mantissa_end = e == std::string::npos ? text.size() : e;
  if (text.find('.') == std::string::npos) text.insert(mantissa_end, ".0");
  return text;
}

YAML::Node numberNode(double v) {
  return YAML::Node(formatReal(v));
}

YAML::Node numberList(const std::vector<double>& values) {
  YAML::Node list(YAML::NodeType::Sequence);
  for (double v : values) list.push_back(numberNode(v));
  list.SetStyle(YAML::EmitterStyle::Flow);
  return list;
}

// Child of a map by key, without inserting it.
std::optional<YAML::Node> lookup(const YAML::Node& map, const std::string& key) {
  if (!map.IsMap()) return std::nullopt;
  for (const auto& kv : map) {
    if (kv.first.IsScalar() && kv.first.Scalar() == key) return kv.second;
  }
  return std::nullopt;
}

std::vector<std::string> mapKeys(const YAML::Node& map) {
  std::vector<std::string> keys;
  for (const auto& kv : map) keys.push_back(kv.first.Scalar());
  return keys;
}

// ---------------------------------------------------------------- alternates

// Data-sheet keys accepted in place of an SI key (DESIGN.md §5); converted to SI on load.
struct Alternate {
  const char* section;
  const char* si_key;
  const char* datasheet_key;
  double factor;  // SI value = factor * data-sheet value
};
constexpr Alternate kAlternates[] = {
    {"sensors.gyro", "arw", "arw_deg_per_sqrt_hr", units::kDegPerSqrtHrToRadPerSqrtS},
    {"sensors.gyro", "rrw", "rrw_deg_per_hr_per_sqrt_hr", units::kDegPerHrPerSqrtHrToRadPerS15},
    {"sensors.gyro", "bias_instability", "bias_instability_deg_per_hr", units::kDegPerHrToRadPerS},
    {"sensors.gyro", "initial_bias_b", "initial_bias_deg_per_hr", units::kDegPerHrToRadPerS},
};

// ---------------------------------------------------------------- merging

// Keys must be scalars and unique within one map of one layer (yaml-cpp keeps duplicates silently).
void checkKeys(const YAML::Node& map, const std::string& path, const std::string& source) {
  std::set<std::string> seen;
  for (const auto& kv : map) {
    if (!kv.first.IsScalar())
      throw ScenarioError(source + ": a key of '" + (path.empty() ? "<top level>" : path) +
                          "' is not a plain name");
    const std::string& key = kv.first.Scalar();
    if (!seen.insert(key).second) throwAt(source, childPath(path, key), "is given twice");
  }
}

// Within one layer an SI key and its data-sheet alternate exclude each other; a later layer's
// choice replaces an earlier layer's.
void resolveAlternates(YAML::Node dst, const std::set<std::string>& layer_keys,
                       const std::string& path, const std::string& source) {
  for (const Alternate& a : kAlternates) {
    if (path != a.section) continue;
    const bool has_si = layer_keys.count(a.si_key) > 0;
    const bool has_datasheet = layer_keys.count(a.datasheet_key) > 0;
    if (has_si && has_datasheet)
      throwAt(source, childPath(path, a.datasheet_key),
              std::string("and '") + childPath(path, a.si_key) +
                  "' are both given; give only one (the same quantity in data-sheet and SI units)");
    if (has_datasheet && lookup(dst, a.si_key)) dst.remove(a.si_key);
    if (has_si && lookup(dst, a.datasheet_key)) dst.remove(a.datasheet_key);
  }
}

// Maps merge key by key; anything else (lists included) replaces the earlier value whole.
void mergeMap(YAML::Node dst, const YAML::Node& src, const std::string& path,
              const std::string& source, Provenance* provenance) {
  checkKeys(src, path, source);
  std::set<std::string> layer_keys;
  for (const auto& kv : src) layer_keys.insert(kv.first.Scalar());
  resolveAlternates(dst, layer_keys, path, source);
  for (const auto& kv : src) {
    const std::string key = kv.first.Scalar();
    const std::string child = childPath(path, key);
    const std::optional<YAML::Node> existing = lookup(dst, key);
    if (existing && existing->IsMap() && kv.second.IsMap()) {
      (*provenance)[child] = source;
      mergeMap(*existing, kv.second, child, source, provenance);
    } else {
      dst[key] = YAML::Clone(kv.second);
      recordReplaced(provenance, child, source);
    }
  }
}

// --set a.b[1].c=value: walk (creating maps for unknown keys, which validation then names),
// then merge a map value into a map or replace.
void applySet(YAML::Node root, const std::string& assignment, Provenance* provenance) {
  const std::string source = "--set " + assignment;
  const std::size_t eq = assignment.find('=');
  if (eq == std::string::npos)
    throw ScenarioError(source + ": expected key=value (e.g. --set sensors.gyro.rate_hz=200)");
  const std::string path = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  std::vector<Segment> segments;
  if (!parsePath(path, &segments) || segments.front().is_index)
    throw ScenarioError(source + ": '" + path + "' is not a key path (a.b.c or a.b[0].c)");

  YAML::Node value;
  if (text.empty()) {
    value = YAML::Node(std::string());  // "--set run.prefix=" means the empty string
  } else {
    try {
      value = YAML::Load(text);
    } catch (const YAML::ParserException& e) {
      throw ScenarioError(source + ": the value is not valid YAML: " + e.msg);
    }
  }

  YAML::Node current = root;
  std::string current_path;
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const Segment& s = segments[i];
    const bool last = i + 1 == segments.size();
    const std::string next_path =
        s.is_index ? indexPath(current_path, s.index) : childPath(current_path, s.key);
    if (s.is_index) {
      if (!current.IsSequence() || s.index >= current.size())
        throwAt(source, next_path,
                "does not exist (" + current_path + " is " + describe(current) + ")");
    } else if (!current.IsMap()) {
      throwAt(source, current_path, "is " + describe(current) + ", not a map: cannot set " + path);
    }
    YAML::Node existing;
    bool found = false;
    if (s.is_index) {
      existing.reset(current[s.index]);
      found = true;
    } else if (const auto child = lookup(current, s.key)) {
      existing.reset(*child);
      found = true;
    }
    if (last) {
      if (!s.is_index) resolveAlternates(current, {s.key}, current_path, source);
      if (found && existing.IsMap() && value.IsMap()) {
        (*provenance)[next_path] = source;
        mergeMap(existing, value, next_path, source, provenance);
      } else if (s.is_index) {
        current[s.index] = value;
        recordReplaced(provenance, next_path, source);
      } else {
        current[s.key] = value;
        recordReplaced(provenance, next_path, source);
      }
      return;
    }
    if (!found) {
      current[s.key] = YAML::Node(YAML::NodeType::Map);
      existing.reset(*lookup(current, s.key));
      (*provenance)[next_path] = source;
    }
    current.reset(existing);
    current_path = next_path;
  }
}

// ---------------------------------------------------------------- validation

enum class RangeKind { kPositive, kNonNegative, kInterval };
struct RangeRule {
  const char* pattern;
  RangeKind kind;
  double low = 0.0;
  double high = 0.0;
};
// Range rules by path ('*' = any map key, [] = any list item). Keys ending in _hz (> 0) and keys
// starting with sigma_ (>= 0) need no entry.
const RangeRule kRangeRules[] = {
    {"run.duration", RangeKind::kPositive},
    {"run.step", RangeKind::kPositive},
    {"run.lockstep_timeout", RangeKind::kPositive},
    {"run.checkpoint_interval", RangeKind::kNonNegative},
    {"spacecraft.wheels[].inertia", RangeKind::kPositive},
    {"spacecraft.wheels[].max_torque", RangeKind::kPositive},
    {"spacecraft.wheels[].max_speed", RangeKind::kPositive},
    {"spacecraft.wheels[].viscous_friction", RangeKind::kNonNegative},
    {"orbit.altitude", RangeKind::kPositive},
    {"orbit.inclination_deg", RangeKind::kInterval, 0.0, 180.0},
    {"orbit.mu", RangeKind::kPositive},
    {"disturbances.torque_noise_sigma", RangeKind::kNonNegative},
    {"sensors.gyro.arw", RangeKind::kNonNegative},
    {"sensors.gyro.rrw", RangeKind::kNonNegative},
    {"sensors.gyro.bias_instability", RangeKind::kNonNegative},
    {"sensors.gyro.bias_correlation_time", RangeKind::kPositive},
    {"sensors.gyro.quantization_rad", RangeKind::kNonNegative},
    {"sensors.gyro.max_rate", RangeKind::kPositive},
    {"sensors.star_tracker.latency", RangeKind::kNonNegative},
    {"sensors.star_tracker.dropout_probability", RangeKind::kInterval, 0.0, 1.0},
    {"sensors.star_tracker.sun_exclusion_deg", RangeKind::kInterval, 0.0, 180.0},
    {"sensors.star_tracker.earth_exclusion_deg", RangeKind::kInterval, 0.0, 180.0},
    {"sensors.star_tracker.max_rate", RangeKind::kPositive},
    {"controller.gains.natural_frequency", RangeKind::kPositive},
    {"controller.gains.damping", RangeKind::kPositive},
    {"controller.gains.integral", RangeKind::kNonNegative},
    {"controller.limits.max_rate", RangeKind::kPositive},
    {"controller.limits.max_torque", RangeKind::kPositive},
    {"controller.detumble.threshold", RangeKind::kPositive},
    {"controller.detumble.dwell", RangeKind::kNonNegative},
    {"controller.command_timeout", RangeKind::kPositive},
    {"controller.schedule[].at", RangeKind::kNonNegative},
};

// Integer-valued keys (everything else numeric is a double) and their lower bound.
struct IntegerRule {
  const char* pattern;
  std::int64_t minimum;
};
const IntegerRule kIntegerRules[] = {{"run.seed", 0}, {"processes.*.max_restarts", 0}};

struct EnumRule {
  const char* pattern;
  std::vector<std::string> values;
};
const std::vector<EnumRule>& enumRules() {
  static const std::vector<EnumRule> rules = {
      {"run.clock", {"lockstep", "realtime"}},
      {"run.cpu_affinity", {"auto", "none"}},
      {"controller.estimator", {"mekf", "truth"}},
      {"processes.*.restart", {"on-failure", "always", "never"}},
  };
  return rules;
}

// Vectors normalised on load (any non-zero length accepted).
bool isDirectionKey(const std::string& key) {
  return key == "axis_b" || key == "boresight_s" || key == "sun_direction_i" || key == "axis_i";
}
bool isQuaternionKey(const std::string& key) {
  return key.rfind("q_", 0) == 0;
}

std::string joinWords(const std::vector<std::string>& words) {
  std::string out;
  for (std::size_t i = 0; i < words.size(); ++i) out += (i ? " | " : "") + words[i];
  return out;
}

class Validator {
 public:
  Validator(const YAML::Node& schema_root, const Provenance& provenance)
      : schema_root_(schema_root), provenance_(provenance) {}

  void validateRoot(YAML::Node root) {
    validateMap(root, schema_root_, "");
    crossChecks(root);
  }

 private:
  [[noreturn]] void fail(const std::string& path, const std::string& problem) const {
    throwAt(sourceOf(provenance_, path), path, problem);
  }

  std::vector<std::string> candidateKeys(const YAML::Node& schema, const std::string& path) const {
    std::vector<std::string> keys = mapKeys(schema);
    for (const Alternate& a : kAlternates)
      if (path == a.section) keys.push_back(a.datasheet_key);
    return keys;
  }

  void validateMap(YAML::Node value, const YAML::Node& schema, const std::string& path) {
    if (!value.IsMap()) fail(path, "must be a map of keys, got " + describe(value));
    convertAlternates(value, schema, path);
    for (const auto& kv : value) {
      const std::string key = kv.first.Scalar();
      const std::string child = childPath(path, key);
      const std::optional<YAML::Node> child_schema = lookup(schema, key);
      if (!child_schema) fail(child, "is unknown" + didYouMean(key, candidateKeys(schema, path)));
      validateValue(kv.second, *child_schema, child);
    }
    for (const auto& kv : schema) {
      if (!lookup(value, kv.first.Scalar())) fail(childPath(path, kv.first.Scalar()), "is missing");
    }
    orderLikeSchema(value, schema);
  }

  // Keys in the default's order (an alternate converted to SI lands where the SI key belongs), so
  // the resolved text does not depend on which units a file used.
  static void orderLikeSchema(YAML::Node map, const YAML::Node& schema) {
    YAML::Node ordered(YAML::NodeType::Map);
    for (const auto& kv : schema) {
      if (const auto v = lookup(map, kv.first.Scalar())) ordered[kv.first.Scalar()] = *v;
    }
    for (const auto& kv : map) {
      if (!lookup(schema, kv.first.Scalar())) ordered[kv.first.Scalar()] = kv.second;
    }
    ordered.SetStyle(map.Style());
    map = ordered;
  }

  void convertAlternates(YAML::Node map, const YAML::Node& schema, const std::string& path) {
    for (const Alternate& a : kAlternates) {
      if (path != a.section) continue;
      const std::optional<YAML::Node> datasheet = lookup(map, a.datasheet_key);
      if (!datasheet) continue;
      const std::string alt_path = childPath(path, a.datasheet_key);
      const YAML::Node si_schema = *lookup(schema, a.si_key);
      YAML::Node converted;
      if (si_schema.IsSequence()) {
        const std::vector<double> v = numbers(*datasheet, si_schema.size(), alt_path);
        std::vector<double> si;
        for (double x : v) si.push_back(x * a.factor);
        converted = numberList(si);
      } else {
        converted = numberNode(number(*datasheet, alt_path) * a.factor);
      }
      map.remove(a.datasheet_key);
      map[a.si_key] = converted;
    }
  }

  double number(const YAML::Node& value, const std::string& path) const {
    const std::optional<double> v = asNumber(value);
    if (!v) fail(path, "must be a finite number, got " + describe(value));
    return *v;
  }

  std::vector<double> numbers(const YAML::Node& value, std::size_t length,
                              const std::string& path) const {
    if (!value.IsSequence() || value.size() != length)
      fail(path,
           "must be a list of " + std::to_string(length) + " numbers, got " + describe(value));
    std::vector<double> out;
    for (std::size_t i = 0; i < length; ++i) out.push_back(number(value[i], indexPath(path, i)));
    return out;
  }

  void checkRange(double v, const std::string& path) const {
    const std::string key = lastKey(path);
    const bool hz = key.size() > 3 && key.compare(key.size() - 3, 3, "_hz") == 0;
    if (hz && !(v > 0)) fail(path, "must be > 0 (a rate), got " + formatDouble(v));
    if (key.rfind("sigma_", 0) == 0 && v < 0)
      fail(path, "must be >= 0 (a standard deviation), got " + formatDouble(v));
    for (const RangeRule& r : kRangeRules) {
      if (!matchesPattern(r.pattern, path)) continue;
      if (r.kind == RangeKind::kPositive && !(v > 0))
        fail(path, "must be > 0, got " + formatDouble(v));
      if (r.kind == RangeKind::kNonNegative && v < 0)
        fail(path, "must be >= 0, got " + formatDouble(v));
      if (r.kind == RangeKind::kInterval && (v < r.low || v > r.high))
        fail(path, "must be in [" + formatDouble(r.low) + ", " + formatDouble(r.high) + "], got " +
                       formatDouble(v));
    }
  }

  void validateValue(YAML::Node value, const YAML::Node& schema, const std::string& path) {
    if (path == "spacecraft.wheels") return validateWheels(value, schema, path);
    if (path == "controller.schedule") return validateSchedule(value, path);
    if (path == "processes") return validateProcesses(value, schema, path);
    if (path == "fleet") return validateFleet(value, path);
    if (schema.IsMap()) return validateMap(value, schema, path);
    if (schema.IsScalar()) return validateScalar(value, schema, path);
    if (schema.IsSequence()) return validateList(value, schema, path);
    fail(path, "has no usable default (fix scenarios/default.yaml)");
  }

  void validateScalar(YAML::Node value, const YAML::Node& schema, const std::string& path) {
    for (const IntegerRule& r : kIntegerRules) {
      if (!matchesPattern(r.pattern, path)) continue;
      if (!isPlain(value) || !isIntegerLiteral(value.Scalar()))
        fail(path, "must be an integer, got " + describe(value));
      errno = 0;
      const long long v = std::strtoll(value.Scalar().c_str(), nullptr, 10);
      if (errno == ERANGE) fail(path, "is out of the 64-bit integer range");
      if (v < r.minimum) fail(path, "must be >= " + std::to_string(r.minimum));
      return;
    }
    if (asBool(schema)) {
      if (!asBool(value)) fail(path, "must be true or false, got " + describe(value));
      return;
    }
    if (asNumber(schema)) return checkRange(number(value, path), path);
    // String.
    if (!value.IsScalar()) fail(path, "must be a string, got " + describe(value));
    for (const EnumRule& r : enumRules()) {
      if (matchesPattern(r.pattern, path) &&
          std::find(r.values.begin(), r.values.end(), value.Scalar()) == r.values.end())
        fail(path, "must be one of " + joinWords(r.values) + ", got " + describe(value) +
                       didYouMean(value.Scalar(), r.values));
    }
  }

  void validateList(YAML::Node value, const YAML::Node& schema, const std::string& path) {
    if (schema.size() == 0) fail(path, "has an empty default list (fix scenarios/default.yaml)");
    const YAML::Node first = schema[0];
    if (asNumber(first)) return validateVector(value, schema.size(), path);
    if (first.IsSequence()) return validateMatrix(value, schema.size(), first.size(), path);
    if (first.IsScalar()) {  // list of strings, e.g. a process command line
      if (!value.IsSequence() || value.size() == 0)
        fail(path, "must be a non-empty list of strings, got " + describe(value));
      for (std::size_t i = 0; i < value.size(); ++i)
        if (!value[i].IsScalar() || value[i].Scalar().empty())
          fail(indexPath(path, i), "must be a non-empty string, got " + describe(value[i]));
      value.SetStyle(YAML::EmitterStyle::Flow);
      return;
    }
    fail(path, "has a list default of unsupported kind (fix scenarios/default.yaml)");
  }

  void validateVector(YAML::Node value, std::size_t length, const std::string& path) {
    std::vector<double> v = numbers(value, length, path);
    for (std::size_t i = 0; i < v.size(); ++i) checkRange(v[i], indexPath(path, i));
    const std::string key = lastKey(path);
    double norm = 0.0;
    for (double x : v) norm += x * x;
    norm = std::sqrt(norm);
    if (length == 4 && isQuaternionKey(key)) {
      if (std::abs(norm - 1.0) > kQuaternionNormTolerance)
        fail(path, "must be a unit quaternion [q1 q2 q3 q4] (scalar last), but its norm is " +
                       formatDouble(norm));
      for (double& x : v) x /= norm;
      value = numberList(v);
    } else if (length == 3 && isDirectionKey(key)) {
      if (norm < kMinDirectionNorm) fail(path, "is a direction and must not be zero");
      for (double& x : v) x /= norm;
      value = numberList(v);
    } else {
      value.SetStyle(YAML::EmitterStyle::Flow);
    }
  }

  void validateMatrix(YAML::Node value, std::size_t rows, std::size_t cols,
                      const std::string& path) {
    if (!value.IsSequence() || value.size() != rows)
      fail(path, "must be a " + std::to_string(rows) + "x" + std::to_string(cols) +
                     " matrix (a list of " + std::to_string(rows) + " rows), got " +
                     describe(value));
    Eigen::MatrixXd m(rows, cols);
    for (std::size_t r = 0; r < rows; ++r) {
      const std::vector<double> row = numbers(value[r], cols, indexPath(path, r));
      for (std::size_t c = 0; c < cols; ++c) m(r, c) = row[c];
      value[r].SetStyle(YAML::EmitterStyle::Flow);
    }
    value.SetStyle(YAML::EmitterStyle::Flow);
    if (path == "spacecraft.inertia") checkInertia(m, path);
  }

  // A rigid body's inertia is symmetric positive definite and its principal moments obey the
  // triangle inequality I1 + I2 >= I3 (the mass is at real positions).
  void checkInertia(const Eigen::MatrixXd& J, const std::string& path) const {
    const double scale = J.cwiseAbs().maxCoeff();
    if ((J - J.transpose()).cwiseAbs().maxCoeff() > kInertiaSymmetryTolerance * scale)
      fail(path, "must be symmetric");
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(J);
    const Eigen::VectorXd moments = solver.eigenvalues();  // ascending
    if (!(moments(0) > 0))
      fail(path,
           "must be positive definite; smallest principal moment " + formatDouble(moments(0)));
    if (moments(0) + moments(1) < moments(2) * (1.0 - kInertiaSymmetryTolerance))
      fail(path, "violates the triangle inequality of principal moments (" +
                     formatDouble(moments(0)) + " + " + formatDouble(moments(1)) + " < " +
                     formatDouble(moments(2)) + "): no rigid body has this inertia");
  }

  // Items default to the first default wheel's values except the axis.
  void validateWheels(YAML::Node value, const YAML::Node& schema, const std::string& path) {
    if (!value.IsSequence()) fail(path, "must be a list of wheels, got " + describe(value));
    if (!schema.IsSequence() || schema.size() == 0 || !schema[0].IsMap())
      fail(path, "needs a default wheel in scenarios/default.yaml");
    const YAML::Node item_schema = schema[0];
    for (std::size_t i = 0; i < value.size(); ++i) {
      const std::string item_path = indexPath(path, i);
      YAML::Node item = value[i];
      if (!item.IsMap())
        fail(item_path, "must be a map {axis_b, inertia, ...}, got " + describe(item));
      checkKeys(item, item_path, sourceOf(provenance_, item_path));
      if (!lookup(item, "axis_b")) fail(childPath(item_path, "axis_b"), "is required");
      for (const auto& kv : item_schema) {
        if (!lookup(item, kv.first.Scalar())) item[kv.first.Scalar()] = YAML::Clone(kv.second);
      }
      validateMap(item, item_schema, item_path);
      item.SetStyle(YAML::EmitterStyle::Flow);
    }
  }

  // Items by verb; keys' types from one template.
  void validateSchedule(YAML::Node value, const std::string& path) {
    struct VerbSchema {
      std::vector<std::string> required;
      std::vector<std::string> optional;
    };
    static const std::map<std::string, VerbSchema> verbs = {
        {"detumble", {{"at", "verb"}, {}}},
        {"idle", {{"at", "verb"}, {}}},
        {"slew", {{"at", "verb", "q_ib"}, {}}},
        {"hold", {{"at", "verb"}, {"q_ib"}}},
        {"track", {{"at", "verb", "reference"}, {"axis_i", "rate"}}},
    };
    static const YAML::Node types = YAML::Load(
        "{at: 0.0, verb: hold, q_ib: [0, 0, 0, 1], reference: nadir, axis_i: [0, 0, 1], rate: "
        "0.01}");
    std::vector<std::string> verb_names;
    for (const auto& v : verbs) verb_names.push_back(v.first);

    if (!value.IsSequence()) fail(path, "must be a list of commands, got " + describe(value));
    double previous_at = 0.0;
    for (std::size_t i = 0; i < value.size(); ++i) {
      const std::string item_path = indexPath(path, i);
      YAML::Node item = value[i];
      if (!item.IsMap()) fail(item_path, "must be a map {at, verb, ...}, got " + describe(item));
      checkKeys(item, item_path, sourceOf(provenance_, item_path));
      const std::optional<YAML::Node> verb = lookup(item, "verb");
      if (!verb) fail(childPath(item_path, "verb"), "is required (" + joinWords(verb_names) + ")");
      const auto schema = verbs.find(verb->IsScalar() ? verb->Scalar() : "");
      if (schema == verbs.end())
        fail(childPath(item_path, "verb"),
             "must be one of " + joinWords(verb_names) + ", got " + describe(*verb) +
                 didYouMean(verb->IsScalar() ? verb->Scalar() : "", verb_names));
      std::vector<std::string> allowed = schema->second.required;
      allowed.insert(allowed.end(), schema->second.optional.begin(), schema->second.optional.end());
      for (const auto& kv : item) {
        const std::string key = kv.first.Scalar();
        const std::string key_path = childPath(item_path, key);
        if (std::find(allowed.begin(), allowed.end(), key) == allowed.end())
          fail(key_path, "is not a parameter of '" + verb->Scalar() +
                             "' (allowed: " + joinWords(allowed) + ")" + didYouMean(key, allowed));
        if (key != "verb") validateValue(kv.second, *lookup(types, key), key_path);
      }
      for (const std::string& key : schema->second.required)
        if (!lookup(item, key))
          fail(childPath(item_path, key), "is required for '" + verb->Scalar() + "'");
      if (verb->Scalar() == "track") {
        const std::string reference = lookup(item, "reference")->Scalar();
        const bool spin_keys = lookup(item, "axis_i") || lookup(item, "rate");
        if (reference == "spin" && !(lookup(item, "axis_i") && lookup(item, "rate")))
          fail(childPath(item_path, "reference"), "'spin' needs axis_i and rate");
        if (reference == "nadir" && spin_keys)
          fail(childPath(item_path, "reference"), "'nadir' takes no axis_i or rate");
        if (reference != "spin" && reference != "nadir")
          fail(childPath(item_path, "reference"), "must be nadir | spin, got '" + reference + "'");
      }
      const double at = *asNumber(*lookup(item, "at"));
      if (at < previous_at)
        fail(childPath(item_path, "at"),
             "is " + formatDouble(at) + ", before the previous command's " +
                 formatDouble(previous_at) + " (keep the schedule in time order)");
      previous_at = at;
      item.SetStyle(YAML::EmitterStyle::Flow);
    }
  }

  // Open set of names; a new entry needs a command, its other keys default to the first entry's.
  void validateProcesses(YAML::Node value, const YAML::Node& schema, const std::string& path) {
    if (!value.IsMap()) fail(path, "must be a map of processes, got " + describe(value));
    if (!schema.IsMap() || schema.size() == 0) fail(path, "needs a default process entry");
    const YAML::Node entry_schema = schema.begin()->second;
    for (const auto& kv : value) {
      const std::string name = kv.first.Scalar();
      const std::string entry_path = childPath(path, name);
      const bool valid_name = !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
      });
      if (!valid_name) fail(entry_path, "is not a process name (use a-z, 0-9, _ and -)");
      YAML::Node entry = kv.second;
      if (!entry.IsMap())
        fail(entry_path,
             "must be a map {command, restart, enabled, max_restarts}, got " + describe(entry));
      if (!lookup(entry, "command")) fail(childPath(entry_path, "command"), "is required");
      for (const auto& field : entry_schema) {
        if (!lookup(entry, field.first.Scalar()))
          entry[field.first.Scalar()] = YAML::Clone(field.second);
      }
      validateMap(entry, entry_schema, entry_path);
      entry.SetStyle(YAML::EmitterStyle::Flow);
    }
  }

  // Several spacecraft (default.yaml "fleet"): the shape of each item is checked here; the keys
  // inside `overrides` are checked when `attsim run` lays them over the scenario (their schema is
  // the whole default, with full paths).
  void validateFleet(YAML::Node value, const std::string& path) {
    if (!value.IsSequence()) fail(path, "must be a list of spacecraft, got " + describe(value));
    std::set<std::string> names;
    std::set<std::string> prefixes;
    for (std::size_t i = 0; i < value.size(); ++i) {
      YAML::Node item = value[i];
      const std::string item_path = indexPath(path, i);
      if (!item.IsMap())
        fail(item_path, "must be a map {name, prefix, overrides}, got " + describe(item));
      for (const auto& kv : item) {
        const std::string key = kv.first.Scalar();
        if (key != "name" && key != "prefix" && key != "overrides")
          fail(childPath(item_path, key),
               "is unknown" + didYouMean(key, {"name", "prefix", "overrides"}));
      }
      const auto name_node = lookup(item, "name");
      if (!name_node) fail(childPath(item_path, "name"), "is required");
      if (!name_node->IsScalar()) fail(childPath(item_path, "name"), "must be a string");
      const std::string name = name_node->Scalar();
      const bool valid_name = !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
      });
      if (!valid_name)
        fail(childPath(item_path, "name"), "is not a spacecraft name (use a-z, 0-9, _ and -)");
      if (!names.insert(name).second) fail(childPath(item_path, "name"), "repeats " + name);
      // Default prefix: the name in upper case and "_" (sc1 -> SC1_).
      if (!lookup(item, "prefix")) {
        std::string prefix;
        for (char c : name) prefix += c == '-' ? '_' : static_cast<char>(std::toupper(c));
        item["prefix"] = prefix + "_";
      }
      const YAML::Node prefix_node = item["prefix"];
      if (!prefix_node.IsScalar() || prefix_node.Scalar().empty())
        fail(childPath(item_path, "prefix"), "must be a non-empty channel prefix");
      if (!prefixes.insert(prefix_node.Scalar()).second)
        fail(childPath(item_path, "prefix"), "repeats " + prefix_node.Scalar());
      if (const auto overrides = lookup(item, "overrides"); overrides && !overrides->IsMap())
        fail(childPath(item_path, "overrides"),
             "must be a map of scenario keys, got " + describe(*overrides));
      if (!lookup(item, "overrides")) item["overrides"] = YAML::Node(YAML::NodeType::Map);
    }
  }

  // Rates and the dynamics step must fit together (DESIGN.md §4: sensors sample on truth instants).
  void crossChecks(const YAML::Node& root) const {
    const double step = *asNumber(root["run"]["step"]);
    const double truth_rate = *asNumber(root["run"]["truth_rate_hz"]);
    const double steps_per_truth = 1.0 / (truth_rate * step);
    if (steps_per_truth < 1.0 - kWholeStepsTolerance ||
        std::abs(steps_per_truth - std::round(steps_per_truth)) >
            kWholeStepsTolerance * steps_per_truth)
      fail("run.truth_rate_hz", "gives a truth period of " + formatDouble(1.0 / truth_rate) +
                                    " s, not a whole number of run.step = " + formatDouble(step) +
                                    " s");
    for (const char* p :
         {"sensors.gyro.rate_hz", "sensors.star_tracker.rate_hz", "controller.rate_hz"}) {
      std::vector<Segment> segments;
      parsePath(p, &segments);
      YAML::Node n = root;
      for (const Segment& s : segments) n.reset(*lookup(n, s.key));
      const double rate = *asNumber(n);
      if (rate > truth_rate * (1.0 + kWholeStepsTolerance))
        fail(p, "is " + formatDouble(rate) + " Hz, above run.truth_rate_hz = " +
                    formatDouble(truth_rate) + " Hz (samples are taken on truth instants)");
    }
  }

  const YAML::Node schema_root_;
  const Provenance& provenance_;
};

// ---------------------------------------------------------------- parsing

YAML::Node parseDocument(const std::string& text, const std::string& source) {
  YAML::Node doc;
  try {
    doc = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw ScenarioError(source + ":" + std::to_string(e.mark.line + 1) + ":" +
                        std::to_string(e.mark.column + 1) + ": YAML syntax error: " + e.msg);
  }
  if (doc.IsNull()) return YAML::Node(YAML::NodeType::Map);  // an empty file changes nothing
  if (!doc.IsMap())
    throw ScenarioError(source +
                        ": the top level must be a map of sections (run, spacecraft, ...), got " +
                        describe(doc));
  return doc;
}

const YAML::Node& defaultDocument() {
  static const YAML::Node doc =
      parseDocument(std::string(defaultScenarioYaml()), Scenario::kDefaultSourceName);
  return doc;
}

bool isIntegerKey(const std::string& path) {
  for (const IntegerRule& r : kIntegerRules)
    if (matchesPattern(r.pattern, path)) return true;
  return false;
}

// Every number of a real-valued key is rewritten as the shortest text of its double (formatReal),
// so toYaml() reads back as the same doubles; integer keys keep their literal.
void canonicaliseNumbers(YAML::Node n, const std::string& path) {
  if (n.IsMap()) {
    for (auto kv : n) canonicaliseNumbers(kv.second, childPath(path, kv.first.Scalar()));
  } else if (n.IsSequence()) {
    for (std::size_t i = 0; i < n.size(); ++i) canonicaliseNumbers(n[i], indexPath(path, i));
  } else if (n.IsScalar()) {
    const std::optional<double> v = asNumber(n);
    if (v && !isIntegerKey(path)) n = formatReal(*v);
  }
}

// yaml-cpp computes map and list sizes lazily, writing a cache on the first size() call even
// through a const node. Calling size() on every node once, at load, leaves later const reads
// (the getters) without writes, so threads may share a loaded Scenario.
void fillSizeCaches(const YAML::Node& n) {
  if (n.IsMap()) {
    (void)n.size();
    for (const auto& kv : n) fillSizeCaches(kv.second);
  } else if (n.IsSequence()) {
    for (std::size_t i = 0; i < n.size(); ++i) fillSizeCaches(n[i]);
  }
}

// Loading reads the shared default document, whose const reads may write yaml-cpp's caches.
std::mutex& loadMutex() {
  static std::mutex m;
  return m;
}

}  // namespace

// ---------------------------------------------------------------- Scenario

Scenario Scenario::load(const std::string& path, const std::vector<std::string>& sets) {
  if (path.empty()) return loadText("", kDefaultSourceName, sets);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(path + ": cannot open the scenario file");
  std::ostringstream text;
  text << in.rdbuf();
  return loadText(text.str(), path, sets);
}

Scenario Scenario::loadText(const std::string& yaml_text, const std::string& source_name,
                            const std::vector<std::string>& sets) {
  const std::lock_guard<std::mutex> lock(loadMutex());
  Scenario s;
  s.source_name_ = source_name;
  const YAML::Node& schema = defaultDocument();
  s.root_ = YAML::Clone(schema);
  const YAML::Node overlay = parseDocument(yaml_text, source_name);
  mergeMap(s.root_, overlay, "", source_name, &s.provenance_);
  for (const std::string& assignment : sets) applySet(s.root_, assignment, &s.provenance_);
  Validator(schema, s.provenance_).validateRoot(s.root_);
  canonicaliseNumbers(s.root_, "");
  s.root_ = YAML::Clone(s.root_);  // fresh nodes: no pending (undefined) entries left by editing
  fillSizeCaches(s.root_);
  return s;
}

void Scenario::fail(const std::string& path, const std::string& problem) const {
  throwAt(source_name_, path, problem);
}

YAML::Node Scenario::find(const std::string& path) const {
  std::vector<Segment> segments;
  if (!parsePath(path, &segments)) fail(path, "is not a key path (a.b.c or a.b[0].c)");
  YAML::Node n = root_;
  std::string walked;
  for (const Segment& s : segments) {
    if (s.is_index) {
      if (!n.IsSequence() || s.index >= n.size())
        fail(path, "does not exist (" + walked + " is " + describe(n) + ")");
      const YAML::Node item = n[s.index];
      n.reset(item);
      walked = indexPath(walked, s.index);
    } else {
      const std::optional<YAML::Node> child = lookup(n, s.key);
      if (!child) fail(path, "is not in the scenario (is it in scenarios/default.yaml?)");
      n.reset(*child);
      walked = childPath(walked, s.key);
    }
  }
  return n;
}

bool Scenario::has(const std::string& path) const {
  try {
    find(path);
    return true;
  } catch (const ScenarioError&) {
    return false;
  }
}

double Scenario::getDouble(const std::string& path) const {
  const std::optional<double> v = asNumber(find(path));
  if (!v) fail(path, "is not a number");
  return *v;
}

std::int64_t Scenario::getInt(const std::string& path) const {
  const YAML::Node n = find(path);
  if (!isPlain(n) || !isIntegerLiteral(n.Scalar())) fail(path, "is not an integer");
  errno = 0;
  const long long v = std::strtoll(n.Scalar().c_str(), nullptr, 10);
  if (errno == ERANGE) fail(path, "is out of the 64-bit integer range");
  return v;
}

bool Scenario::getBool(const std::string& path) const {
  const std::optional<bool> v = asBool(find(path));
  if (!v) fail(path, "is not true or false");
  return *v;
}

std::string Scenario::getString(const std::string& path) const {
  const YAML::Node n = find(path);
  if (!n.IsScalar()) fail(path, "is not a string");
  return n.Scalar();
}

std::vector<double> Scenario::getVector(const std::string& path) const {
  const YAML::Node n = find(path);
  if (!n.IsSequence()) fail(path, "is not a list of numbers");
  std::vector<double> out;
  for (std::size_t i = 0; i < n.size(); ++i) {
    const std::optional<double> v = asNumber(n[i]);
    if (!v) fail(indexPath(path, i), "is not a number");
    out.push_back(*v);
  }
  return out;
}

std::vector<std::string> Scenario::getStringList(const std::string& path) const {
  const YAML::Node n = find(path);
  if (!n.IsSequence()) fail(path, "is not a list of strings");
  std::vector<std::string> out;
  for (std::size_t i = 0; i < n.size(); ++i) {
    if (!n[i].IsScalar()) fail(indexPath(path, i), "is not a string");
    out.push_back(n[i].Scalar());
  }
  return out;
}

Vec3 Scenario::getVec3(const std::string& path) const {
  const std::vector<double> v = getVector(path);
  if (v.size() != 3) fail(path, "is not a list of 3 numbers");
  return Vec3(v[0], v[1], v[2]);
}

Mat3 Scenario::getMat3(const std::string& path) const {
  const YAML::Node n = find(path);
  if (!n.IsSequence() || n.size() != 3) fail(path, "is not a 3x3 matrix (3 rows)");
  Mat3 m;
  for (int r = 0; r < 3; ++r) {
    const Vec3 row = getVec3(indexPath(path, static_cast<std::size_t>(r)));
    m.row(r) = row.transpose();
  }
  return m;
}

Quaternion Scenario::getQuaternion(const std::string& path) const {
  const std::vector<double> v = getVector(path);
  if (v.size() != 4) fail(path, "is not a quaternion (4 numbers, scalar last)");
  const Quaternion q(v[0], v[1], v[2], v[3]);
  if (std::abs(q.norm() - 1.0) > kQuaternionNormTolerance)
    fail(path, "is not a unit quaternion (norm " + formatDouble(q.norm()) + ")");
  return q.normalized();
}

YAML::Node Scenario::node(const std::string& path) const {
  return YAML::Clone(find(path));
}

std::size_t Scenario::listSize(const std::string& path) const {
  const YAML::Node n = find(path);
  if (!n.IsSequence()) fail(path, "is not a list");
  return n.size();
}

std::vector<std::string> Scenario::keys(const std::string& path) const {
  const YAML::Node n = find(path);
  if (!n.IsMap()) fail(path, "is not a map");
  return mapKeys(n);
}

double Scenario::getSiOrDatasheet(const std::string& section, const std::string& si_key,
                                  const std::string& datasheet_key, double factor) const {
  const std::string si_path = childPath(section, si_key);
  const std::string datasheet_path = childPath(section, datasheet_key);
  const bool has_si = has(si_path);
  const bool has_datasheet = has(datasheet_path);
  if (has_si && has_datasheet)
    fail(datasheet_path, "and '" + si_path + "' are both given; give only one");
  if (has_datasheet) return getDouble(datasheet_path) * factor;
  return getDouble(si_path);
}

std::string Scenario::toYaml() const {
  YAML::Emitter out;
  out.SetIndent(2);
  out << root_;
  return std::string(out.c_str()) + "\n";
}

}  // namespace attsim
