# Helpers that give every project target the same warnings, sanitizers and output
# directory without touching global CMake state.

add_library(chronoscan_project_options INTERFACE)
target_compile_options(chronoscan_project_options INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Werror>)
if(CHRONOSCAN_SANITIZE)
  target_compile_options(chronoscan_project_options INTERFACE
    -fsanitize=${CHRONOSCAN_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(chronoscan_project_options INTERFACE -fsanitize=${CHRONOSCAN_SANITIZE})
  # Tests that trim their work under the sanitizers test this (GCC and clang disagree on
  # which predefined macro says so).
  target_compile_definitions(chronoscan_project_options INTERFACE CHRONOSCAN_SANITIZED=1)
endif()

if(CHRONOSCAN_BUILD_FUZZ)
  # Coverage instrumentation for libFuzzer in every project target (the fuzz
  # executables add -fsanitize=fuzzer at link time).
  target_compile_options(chronoscan_project_options INTERFACE -fsanitize=fuzzer-no-link)
endif()

# chronoscan_library(<module> SOURCES ... [DEPS ...] [PRIVATE_DEPS ...])
# Defines target chronoscan_<module>, alias chronoscan::<module>, exported as <module>.
function(chronoscan_library module)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  set(tgt chronoscan_${module})
  add_library(${tgt} ${ARG_SOURCES})
  add_library(chronoscan::${module} ALIAS ${tgt})
  set_target_properties(${tgt} PROPERTIES EXPORT_NAME ${module} OUTPUT_NAME chronoscan_${module}
                                          POSITION_INDEPENDENT_CODE ON)
  target_compile_features(${tgt} PUBLIC cxx_std_17)
  target_include_directories(${tgt} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${tgt} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS}
                        $<BUILD_INTERFACE:chronoscan_project_options>)
  install(TARGETS ${tgt} EXPORT chronoscanTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
endfunction()

# chronoscan_executable(<name> SOURCES ... [DEPS ...]) -> build/bin/<name>
function(chronoscan_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_features(${name} PRIVATE cxx_std_17)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} chronoscan_project_options)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endfunction()
