find_package(GTest REQUIRED)
include(GoogleTest)

# One GoogleTest executable per module: tests/<module>/*.cpp -> build/bin/chronoscan-tests-<module>
function(chronoscan_module_tests module)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.cpp)
  if(NOT sources)
    return()
  endif()
  chronoscan_executable(chronoscan-tests-${module} SOURCES ${sources}
                        DEPS chronoscan::${module} GTest::gtest GTest::gtest_main ${ARGN})
  target_include_directories(chronoscan-tests-${module} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  gtest_discover_tests(chronoscan-tests-${module} DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS ${module})
endfunction()

chronoscan_module_tests(sync)
