// What this process has used so far (for reports of a run's cost).
#pragma once

#include <cstddef>

namespace chronoscan::common {

/// Peak resident set of this process so far, bytes (getrusage ru_maxrss).
std::size_t peak_rss_bytes();

}  // namespace chronoscan::common
