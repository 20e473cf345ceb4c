// Shared helpers of the benchmark executables: wall clock, peak RSS, JSON-lines records.
#pragma once
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace tetdeform::bench {

inline double now() {
  using clock = std::chrono::steady_clock;
  return std::chrono::duration<double>(clock::now().time_since_epoch()).count();
}

// Peak resident set size of this process so far, in MiB.
inline double peakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

// One JSON object, fields in insertion order; non-finite numbers become null.
class Record {
 public:
  Record& set(const std::string& key, const std::string& value) {
    fields_.emplace_back(key, "\"" + value + "\"");
    return *this;
  }
  Record& set(const std::string& key, const char* value) { return set(key, std::string(value)); }
  Record& set(const std::string& key, double value) {
    std::ostringstream s;
    if (std::isfinite(value))
      s << std::setprecision(9) << value;
    else
      s << "null";
    fields_.emplace_back(key, s.str());
    return *this;
  }
  Record& set(const std::string& key, int value) { return set(key, static_cast<double>(value)); }
  // The fields of another record, after these.
  Record& extend(const Record& other) {
    fields_.insert(fields_.end(), other.fields_.begin(), other.fields_.end());
    return *this;
  }
  std::string json() const {
    std::string out = "{";
    for (size_t i = 0; i < fields_.size(); ++i)
      out += (i ? ", \"" : "\"") + fields_[i].first + "\": " + fields_[i].second;
    return out + "}";
  }
  // Appends the record as one line to path and echoes it to stdout.
  void append(const std::string& path) const;

 private:
  std::vector<std::pair<std::string, std::string>> fields_;
};

inline void Record::append(const std::string& path) const {
  std::ofstream f(path, std::ios::app);
  f << json() << "\n";
  std::printf("%s\n", json().c_str());
  std::fflush(stdout);
}

// Median of the values (copies; small vectors).
inline double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace tetdeform::bench
