add_library(entangle_lib)
add_library(entangle::entangle ALIAS entangle_lib)
target_include_directories(entangle_lib PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(entangle_lib
  PUBLIC Eigen3::Eigen yaml-cpp fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json
         OpenMP::OpenMP_CXX SuiteSparse::libs
  PRIVATE entangle_warnings HDF5::HDF5)
target_compile_definitions(entangle_lib PUBLIC SPDLOG_FMT_EXTERNAL)

configure_file(core/version.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/core/version.cpp @ONLY)
target_sources(entangle_lib PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/core/version.cpp)

foreach(module core geometry beam contact model solver sample io simulation)
  add_subdirectory(${module})
endforeach()
