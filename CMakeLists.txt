cmake_minimum_required(VERSION 3.16)
project(Point_set_super_resolution VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

option(PSR_BUILD_TESTS "Build the test suite" ON)
option(PSR_BUILD_BENCHMARK "Build the benchmark" ON)
option(PSR_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PSR_BUILD_FUZZERS "Build the libFuzzer targets of test/fuzz (needs clang)" OFF)

find_package(CGAL 5.5 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
include(CGAL_Eigen3_support)
find_package(OpenMP REQUIRED)

if(PSR_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(PSR_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang" OR NOT PSR_SANITIZE)
    message(FATAL_ERROR "PSR_BUILD_FUZZERS needs clang and libFuzzer, with the sanitizers: configure with "
                        "-DCMAKE_CXX_COMPILER=clang++ -DPSR_SANITIZE=ON (scripts/configure_sanitize.sh)")
  endif()
  # libFuzzer's coverage in everything, so that the fuzz targets link the same support library as the
  # sanitizer build's tests (one compilation of the pipeline for both)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# The package: one public header and its internal headers.
add_library(Point_set_super_resolution INTERFACE)
add_library(CGAL::Point_set_super_resolution ALIAS Point_set_super_resolution)
target_include_directories(Point_set_super_resolution INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(Point_set_super_resolution INTERFACE CGAL::CGAL CGAL::Eigen3_support OpenMP::OpenMP_CXX)

# The tool's library: the pipeline instantiated once (through the public function), file I/O, the
# options and the preprocessing (normals, parts, outliers).
add_library(psr_tool STATIC
  src/lib/psr/qsr.cpp
  src/lib/psr/io.cpp
  src/lib/psr/cli.cpp
  src/lib/psr/preprocess.cpp)
target_include_directories(psr_tool PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src/lib)
target_link_libraries(psr_tool PUBLIC Point_set_super_resolution)
target_compile_options(psr_tool PRIVATE -Wall -Wextra)
# the tool's --version (on cli.cpp alone: the pipeline's translation unit keeps its flags)
set_source_files_properties(src/lib/psr/cli.cpp PROPERTIES COMPILE_DEFINITIONS "PSR_VERSION=\"${PROJECT_VERSION}\"")

# The classical methods the tool's --method runs and the benchmark compares with: APSS, RIMLS, CGAL's
# edge-aware upsampling, a local fit.
add_library(psr_baselines STATIC src/lib/psr/baselines.cpp)
target_link_libraries(psr_baselines PUBLIC psr_tool)
target_compile_options(psr_baselines PRIVATE -Wall -Wextra)

# The evaluation harness, which the tool does not link: ground-truth shapes and meshes, the degradation,
# the metrics.
add_library(psr_evaluation STATIC
  src/lib/psr/shapes.cpp
  src/lib/psr/mesh_shape.cpp
  src/lib/psr/evaluation.cpp)
target_link_libraries(psr_evaluation PUBLIC psr_baselines psr_tool)
target_compile_options(psr_evaluation PRIVATE -Wall -Wextra)

add_executable(super_resolve src/super_resolve.cpp)
target_link_libraries(super_resolve PRIVATE psr_tool psr_baselines)

add_executable(super_resolve_example examples/Point_set_super_resolution/super_resolve_example.cpp)
target_link_libraries(super_resolve_example PRIVATE Point_set_super_resolution)

add_executable(generate_shape src/generate_shape.cpp)
target_link_libraries(generate_shape PRIVATE psr_evaluation)

# before the tests, which register the benchmark's own checks when it is built
if(PSR_BUILD_BENCHMARK)
  add_executable(super_resolution_benchmark benchmark/super_resolution_benchmark.cpp)
  target_link_libraries(super_resolution_benchmark PRIVATE psr_evaluation)
endif()

if(PSR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()

if(PSR_BUILD_FUZZERS)
  add_subdirectory(test/fuzz)
endif()

