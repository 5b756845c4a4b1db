find_package(GTest REQUIRED)
include(GoogleTest)

# entangle_add_test(NAME LABEL SOURCES...): one GoogleTest executable, registered with ctest
# (each TEST a ctest test) and labelled `unit`, `validation` or `slow`.
function(entangle_add_test name label)
  add_executable(${name} ${ARGN} ${PROJECT_SOURCE_DIR}/tests/support/test_main.cpp)
  target_link_libraries(${name} PRIVATE entangle::entangle GTest::gtest entangle_warnings)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE
    ENTANGLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    ENTANGLE_BINARY="$<TARGET_FILE:entangle>")
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(unit)
add_subdirectory(validation)
add_subdirectory(cli)

# Every example case runs to completion (CI runs them); their physics is checked by the
# validation tests.
file(GLOB example_cases CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/examples/*.yaml)
# The compression example runs to 0.5% here (its whole 90% is a long run).
set(example_compression_args --set compression.strain=0.005 --set compression.increments=20)
set(example_compression_si_args ${example_compression_args})
foreach(example ${example_cases})
  get_filename_component(example_name ${example} NAME_WE)
  add_test(NAME example_${example_name}
    COMMAND entangle run ${example} -o ${CMAKE_CURRENT_BINARY_DIR}/examples/${example_name} -q
            ${example_${example_name}_args})
  set_tests_properties(example_${example_name} PROPERTIES LABELS validation)
endforeach()

# The sample picture script (python3-matplotlib from Debian).
add_test(NAME plot_sample_script COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/test_plot_sample.py)
set_tests_properties(plot_sample_script PROPERTIES LABELS unit)

# The analysis of compression runs and studies (numpy, scipy, matplotlib from Debian).
add_test(NAME analyze_script COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/test_analyze.py)
set_tests_properties(analyze_script PROPERTIES LABELS unit)
