# libFuzzer targets (clang only), built by scripts/fuzz.sh in build-fuzz with ASan and UBSan.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PSR_BUILD_FUZZERS needs clang and libFuzzer: configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

set(psr_fuzz_flags -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                   -fno-omit-frame-pointer)
add_library(psr_fuzz_support STATIC ${PROJECT_SOURCE_DIR}/src/lib/psr/io.cpp ${PROJECT_SOURCE_DIR}/src/lib/psr/cli.cpp
                                    ${PROJECT_SOURCE_DIR}/src/lib/psr/qsr.cpp
                                    ${PROJECT_SOURCE_DIR}/src/lib/psr/evaluation.cpp)
target_include_directories(psr_fuzz_support PUBLIC ${PROJECT_SOURCE_DIR}/src/lib)
target_link_libraries(psr_fuzz_support PUBLIC Point_set_super_resolution)
target_compile_options(psr_fuzz_support PUBLIC ${psr_fuzz_flags})
target_link_options(psr_fuzz_support PUBLIC -fsanitize=fuzzer,address,undefined)

foreach(format xyz ply off)
  add_executable(fuzz_read_${format} fuzz_readers.cpp)
  target_compile_definitions(fuzz_read_${format} PRIVATE "PSR_FUZZ_FORMAT=\".${format}\"")
  target_link_libraries(fuzz_read_${format} PRIVATE psr_fuzz_support)
endforeach()
add_executable(fuzz_options fuzz_options.cpp)
target_link_libraries(fuzz_options PRIVATE psr_fuzz_support)
add_executable(fuzz_pipeline fuzz_pipeline.cpp)
target_link_libraries(fuzz_pipeline PRIVATE psr_fuzz_support)
