# One library per module; the sync core needs nothing but the standard library.
file(GLOB CHRONOSCAN_SYNC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sync/*.cpp)
chronoscan_library(sync SOURCES ${CHRONOSCAN_SYNC_SOURCES})

# Shared utilities (atomic file output, ...): standard library and POSIX only.
file(GLOB CHRONOSCAN_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/common/*.cpp)
chronoscan_library(common SOURCES ${CHRONOSCAN_COMMON_SOURCES})
