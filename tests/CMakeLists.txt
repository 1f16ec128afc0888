find_package(GTest REQUIRED)
add_executable(toonkit_tests
  unit/model_test.cpp
)
target_link_libraries(toonkit_tests PRIVATE toonkit_core GTest::gtest_main)
target_compile_definitions(toonkit_tests PRIVATE TOONKIT_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
include(GoogleTest)
gtest_discover_tests(toonkit_tests)
