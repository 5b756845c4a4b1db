find_package(GTest REQUIRED)
include(GoogleTest)

# entangle_add_test(NAME LABEL SOURCES...): one GoogleTest executable, registered with ctest
# (each TEST a ctest test) and labelled `unit`, `validation` or `slow`.
function(entangle_add_test name label)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE entangle::entangle GTest::gtest_main entangle_warnings)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE
    ENTANGLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    ENTANGLE_BINARY="$<TARGET_FILE:entangle>")
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(unit)
add_subdirectory(validation)
