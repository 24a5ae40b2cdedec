# libFuzzer harnesses, one per reader (LSPROJ_FUZZ=ON, clang): tests/fuzz/fuzz_reader.cpp built
# once per file extension. scripts/fuzz.sh builds and runs them.
set(LSPROJ_FUZZ_TARGETS ply xyz csv las laz e57 pgm png json txt)
foreach(target ${LSPROJ_FUZZ_TARGETS})
  add_executable(fuzz_${target} fuzz_reader.cpp)
  target_compile_definitions(fuzz_${target} PRIVATE LSPROJ_FUZZ_EXT=".${target}")
  target_link_libraries(fuzz_${target} PRIVATE lsproj)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
