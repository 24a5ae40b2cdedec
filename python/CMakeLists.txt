# The Python module: lsproj/_lsproj (pybind11) beside lsproj/__init__.py and its stubs, laid out in
# the build tree as the package itself (PYTHONPATH=build/python) and installed into the prefix's
# dist-packages.
pybind11_add_module(_lsproj MODULE module.cpp)
target_link_libraries(_lsproj PRIVATE lsproj TBB::tbb)
target_compile_options(_lsproj PRIVATE -Wall -Wextra)
set(package_dir ${CMAKE_CURRENT_BINARY_DIR}/lsproj)
set_target_properties(_lsproj PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${package_dir})
set(package_files lsproj/__init__.py lsproj/__init__.pyi lsproj/py.typed)
foreach(file ${package_files})
  add_custom_command(TARGET _lsproj POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/${file} ${CMAKE_CURRENT_BINARY_DIR}/${file})
endforeach()

set(LSPROJ_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
    CACHE STRING "where the lsproj package is installed, relative to the prefix")
install(TARGETS _lsproj LIBRARY DESTINATION ${LSPROJ_PYTHON_INSTALL_DIR}/lsproj)
install(FILES ${package_files} DESTINATION ${LSPROJ_PYTHON_INSTALL_DIR}/lsproj)

# The pytest suite, through ctest like the doctest suites.
add_test(NAME "python: pytest suite" COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
         ${CMAKE_CURRENT_SOURCE_DIR}/tests)
set_tests_properties("python: pytest suite" PROPERTIES
  ENVIRONMENT "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};LSPROJ_BINARY=$<TARGET_FILE:lsproj_cli>;LSPROJ_TEST_TMP=${CMAKE_BINARY_DIR}/tests/tmp/python"
  SKIP_RETURN_CODE 77)
