# libFuzzer targets, built by scripts/fuzz.sh in the sanitizer build (clang, ASan, UBSan: see the top
# CMakeLists.txt), linking the tool's library that the sanitizer build's tests use.
foreach(format xyz ply off)
  add_executable(fuzz_read_${format} fuzz_readers.cpp)
  target_compile_definitions(fuzz_read_${format} PRIVATE "PSR_FUZZ_FORMAT=\".${format}\"")
  target_link_libraries(fuzz_read_${format} PRIVATE psr_tool)
  target_link_options(fuzz_read_${format} PRIVATE -fsanitize=fuzzer)
endforeach()
foreach(target fuzz_options fuzz_pipeline)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE psr_tool psr_baselines)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
