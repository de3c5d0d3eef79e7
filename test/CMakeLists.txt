find_package(GTest REQUIRED)
include(GoogleTest)

# Stage tests include the internal headers directly; the others use the compiled support library.
add_executable(test_stages test_stages.cpp)
target_link_libraries(test_stages PRIVATE Point_set_super_resolution psr_support GTest::gtest_main)
gtest_discover_tests(test_stages DISCOVERY_TIMEOUT 60)

add_executable(test_end_to_end test_end_to_end.cpp test_interface.cpp)
target_link_libraries(test_end_to_end PRIVATE Point_set_super_resolution psr_support GTest::gtest_main)
gtest_discover_tests(test_end_to_end DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
