#include "logger/message_flattening.hpp"

#include <cstdio>
#include <exception>

#include "core/message_checks.hpp"
#include "logger/log_event_format.hpp"

namespace attsim::logger {
namespace {

class FlattenVisitor {
 public:
  explicit FlattenVisitor(FlatMessage* out) : out_(out) {}
  void beginStruct(const char* name) { prefixes_.push_back(prefix() + name + "."); }
  void endStruct() { prefixes_.pop_back(); }
  void value(const char* name, const std::int8_t& x) { add(name, std::to_string(x)); }
  void value(const char* name, const std::int32_t& x) { add(name, std::to_string(x)); }
  void value(const char* name, const std::int64_t& x) { add(name, std::to_string(x)); }
  void value(const char* name, const double& x) { add(name, formatDoubleRoundTrip(x)); }
  void value(const char* name, const std::string& x) { add(name, x); }
  void array(const char* name, const double* x, int n) {
    for (int i = 0; i < n; ++i) add(indexed(name, i), formatDoubleRoundTrip(x[i]));
  }
  void vector(const char* name, const std::vector<double>& x, const char* /*length_name*/,
              int /*declared_length*/) {
    for (std::size_t i = 0; i < x.size(); ++i) {
      add(indexed(name, static_cast<int>(i)), formatDoubleRoundTrip(x[i]));
    }
  }

 private:
  std::string prefix() const { return prefixes_.empty() ? std::string() : prefixes_.back(); }
  static std::string indexed(const char* name, int i) {
    return std::string(name) + "[" + std::to_string(i) + "]";
  }
  void add(const std::string& name, std::string text) {
    out_->paths.push_back(prefix() + name);
    out_->values.push_back(std::move(text));
  }
  FlatMessage* out_;
  std::vector<std::string> prefixes_;
};

template <class T>
bool flattenAs(const void* data, std::size_t size, FlatMessage* out, std::string* error) {
  // Before the generated decode: it overflows on some string lengths (core/message_checks.hpp).
  if (std::string problem = wireLayoutProblem<T>(data, static_cast<int>(size)); !problem.empty()) {
    *error = "payload is not a whole " + std::string(T::getTypeName()) + ": " + problem;
    return false;
  }
  T msg{};  // value-initialised: decode() leaves vectors alone for a zero length
  int used = -1;
  try {
    used = msg.decode(data, 0, static_cast<int>(size));
  } catch (const std::exception& e) {
    *error = std::string("decode threw: ") + e.what();
    return false;
  }
  if (used < 0 || static_cast<std::size_t>(used) != size) {
    *error = std::string("payload is not a whole ") + T::getTypeName();
    return false;
  }
  out->type_name = std::string("attsim.") + T::getTypeName();
  out->paths.clear();
  out->values.clear();
  FlattenVisitor visitor(out);
  visitFields(msg, visitor);
  return true;
}

}  // namespace

std::string formatDoubleRoundTrip(double value) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", value);
  return buffer;
}

bool flattenAttsimPayload(const void* data, std::size_t size, FlatMessage* out,
                          std::string* error) {
  std::int64_t fingerprint = 0;
  if (!peekFingerprint(data, size, &fingerprint)) {
    *error = "payload shorter than a fingerprint";
    return false;
  }
#define ATTSIM_FLATTEN_CASE(T) \
  if (fingerprint == T::getHash()) return flattenAs<T>(data, size, out, error);
  ATTSIM_FOR_EACH_MESSAGE_TYPE(ATTSIM_FLATTEN_CASE)
#undef ATTSIM_FLATTEN_CASE
  *error = "unknown fingerprint (not an attsim type)";
  return false;
}

}  // namespace attsim::logger
