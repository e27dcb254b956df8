#include "chronoscan/common/os_error.hpp"

#include <cstring>

namespace chronoscan::common {

namespace {

// strerror_r comes in a GNU flavour (returns char*) and an XSI one (returns int); these
// overloads accept either without preprocessor tests.
[[maybe_unused]] const char* strerror_result(const char* gnu_message, const char*) {
  return gnu_message;
}
[[maybe_unused]] const char* strerror_result(int xsi_rc, const char* buffer) {
  return xsi_rc == 0 ? buffer : "unknown error";
}

}  // namespace

std::string os_error(int err) {
  char buffer[256] = {};
  return strerror_result(strerror_r(err, buffer, sizeof buffer), buffer);
}

}  // namespace chronoscan::common
