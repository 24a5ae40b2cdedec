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
  # A case that cannot run here skips before its first check (test::available, tests/main.cpp) and
  # its process exits 77: ctest reports it skipped. A failed check exits 1 whatever was printed.
  doctest_discover_tests(test_${suite} TEST_PREFIX "${suite}: " PROPERTIES SKIP_RETURN_CODE 77)
endforeach()
