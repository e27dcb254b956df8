// The text of an errno value, thread-safe (strerror_r in either of its flavours).
#pragma once

#include <string>

namespace chronoscan::common {

/// The message for errno value `err`, e.g. "Address already in use".
std::string os_error(int err);

}  // namespace chronoscan::common
