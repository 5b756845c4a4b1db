add_executable(entangle main.cpp)
target_link_libraries(entangle PRIVATE entangle::entangle CLI11::CLI11 entangle_warnings)
target_compile_definitions(entangle PRIVATE ENTANGLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
