// Forwards to the project's one thread pool (chronoscan/common/parallel.hpp); kept so that
// cloud and depth code can keep writing cloud::parallel_for. New code includes the common one.
#pragma once

#include "chronoscan/common/parallel.hpp"

namespace chronoscan::cloud {

using common::parallel_for;
using common::thread_count;

}  // namespace chronoscan::cloud
