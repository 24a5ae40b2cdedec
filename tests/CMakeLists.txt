# doctest suites mirroring the source folders; each test case is registered with ctest.
find_package(doctest REQUIRED)
include(${doctest_DIR}/doctest.cmake)

add_library(lsproj_test_main OBJECT main.cpp)
target_link_libraries(lsproj_test_main PUBLIC doctest::doctest)

foreach(suite kernels engine ops io cli)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${suite}/*.cpp)
  add_executable(test_${suite} ${sources} support.cpp)
  target_link_libraries(test_${suite} PRIVATE lsproj lsproj_cli_lib lsproj_test_main doctest::doctest TBB::tbb nlohmann_json::nlohmann_json)
  target_include_directories(test_${suite} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(test_${suite} PRIVATE LSPROJ_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp" LSPROJ_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # A case with nothing to compare on this machine (one instruction set) prints SKIPPED: and ctest
  # reports it skipped rather than passed.
  doctest_discover_tests(test_${suite} TEST_PREFIX "${suite}: " PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED:")
endforeach()
