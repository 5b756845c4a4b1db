# The entangle program as a user runs it: exit codes, error lines, output files.
entangle_add_test(test_cli unit test_cli.cpp)
target_link_libraries(test_cli PRIVATE nlohmann_json::nlohmann_json)
add_dependencies(test_cli entangle)
