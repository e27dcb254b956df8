#include "chronoscan/common/resource.hpp"

#include <sys/resource.h>

namespace chronoscan::common {

std::size_t peak_rss_bytes() {
  rusage ru{};
  ::getrusage(RUSAGE_SELF, &ru);
  return static_cast<std::size_t>(ru.ru_maxrss) * 1024;
}

}  // namespace chronoscan::common
