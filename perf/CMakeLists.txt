# Benchmarks and the paper's experiments: programs, not tests. Each prints a table.
add_executable(defaults_sweep defaults_sweep.cpp)
target_link_libraries(defaults_sweep PRIVATE lsproj)
add_executable(throughput throughput.cpp)
target_link_libraries(throughput PRIVATE lsproj TBB::tbb nlohmann_json::nlohmann_json)
add_executable(fast_path fast_path.cpp)
target_link_libraries(fast_path PRIVATE lsproj TBB::tbb nanoflann::nanoflann nlohmann_json::nlohmann_json)
add_executable(table1 table1.cpp)
target_link_libraries(table1 PRIVATE lsproj nlohmann_json::nlohmann_json)
