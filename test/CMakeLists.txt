find_package(GTest REQUIRED)
include(GoogleTest)

# Stage tests include the internal headers directly; the others use the compiled support library.
add_executable(test_stages test_stages.cpp)
target_link_libraries(test_stages PRIVATE Point_set_super_resolution psr_evaluation GTest::gtest_main)
gtest_discover_tests(test_stages DISCOVERY_TIMEOUT 60)

add_executable(test_end_to_end test_end_to_end.cpp test_interface.cpp)
target_link_libraries(test_end_to_end PRIVATE Point_set_super_resolution psr_evaluation GTest::gtest_main)
target_compile_definitions(test_end_to_end PRIVATE PSR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# the sanitizer build runs 3 to 10 times slower (scripts/sanitize.sh raises this)
set(PSR_END_TO_END_TIMEOUT 300 CACHE STRING "Timeout of each test of test_end_to_end, in seconds")
gtest_discover_tests(test_end_to_end DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${PSR_END_TO_END_TIMEOUT})

add_test(NAME tool COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool_test.sh $<TARGET_FILE:super_resolve>
                                $<TARGET_FILE:generate_shape>)
# about 150 s alone, 250 s beside the other tests (ctest -j 2), with the multi-scan runs
set_tests_properties(tool PROPERTIES TIMEOUT 600)

add_test(NAME example COMMAND bash -c "$<TARGET_FILE:generate_shape> bumpy-sphere example_in.xyz --points 3000 && $<TARGET_FILE:super_resolve_example> example_in.xyz example_out.xyz && test -s example_out.xyz")


add_executable(test_evaluation test_evaluation.cpp)
target_link_libraries(test_evaluation PRIVATE psr_evaluation GTest::gtest_main)
gtest_discover_tests(test_evaluation DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

if(TARGET super_resolution_benchmark)
# every row of the ablation runs and is within 1% of the diagonal of the true surface (2,000 points: at
# 4,000 the merged row alone took 80 of this test's 284 s in a clean-clone CI run)
add_test(NAME benchmark_quick
         COMMAND bash -c "$<TARGET_FILE:super_resolution_benchmark> --quick --ablation --points 2000 --no-merge | awk -F'|' '/^\\| (QSR|local fit)/ { n++; a = $6; sub(/%/, \"\", a); if (!(a + 0 > 0 && a + 0 < 1)) bad++ } END { print n \" rows, \" bad + 0 \" not within 1% of the diagonal\"; exit !(n == 13 && bad == 0) }'")
set_tests_properties(benchmark_quick PROPERTIES TIMEOUT 300)
# --methods gives the rows asked for and refuses a name it does not know
add_test(NAME benchmark_methods COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/benchmark_methods_test.sh
                                        $<TARGET_FILE:super_resolution_benchmark>)
set_tests_properties(benchmark_methods PROPERTIES TIMEOUT 300)

# Table 2 in quick size: the quadric+height descriptor finds more cross-shape similar patches than the
# plane+height one, at every similarity radius.
add_test(NAME table2_quadric_beats_plane
         COMMAND bash -c "$<TARGET_FILE:super_resolution_benchmark> --quick --table2 | awk -F'|' '/^\\| [0-9]/ { n++; split($3, p, \" \"); split($4, q, \" \"); if (q[1] + 0 <= p[1] + 0) bad++ } END { print n \" radii, \" bad + 0 \" where plane+height found as many\"; exit !(n >= 5 && bad == 0) }'")
set_tests_properties(table2_quadric_beats_plane PROPERTIES TIMEOUT 300)

# The error budget in quick size: the patches' own samples, written in patch coordinates and back, are
# as accurate as the input (within 5%), the truth as a fine field is more accurate than the patch
# alone, and every stage down to the output is measured.
add_test(NAME diagnose_budget
         COMMAND bash -c "$<TARGET_FILE:super_resolution_benchmark> --quick --diagnose --no-merge --shape sinusoid-plane | awk -F'|' '/^\\| input points/ { i = $3 } /^\\| own samples/ { o = $3 } /^\\| fine field, patch alone/ { a = $3 } /^\\| the truth as a fine field/ { t = $3 } /^\\| output/ { out = $3 } END { print \"input \" i \" own \" o \" alone \" a \" truth \" t \" output \" out; exit !(i > 0 && o < 1.05 * i && o > 0.95 * i && t > 0 && t < a && out > 0) }'")
set_tests_properties(diagnose_budget PROPERTIES TIMEOUT 300)
endif()
