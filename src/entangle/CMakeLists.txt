add_library(entangle_lib)
add_library(entangle::entangle ALIAS entangle_lib)
target_include_directories(entangle_lib PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(entangle_lib
  PUBLIC Eigen3::Eigen yaml-cpp fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json
         OpenMP::OpenMP_CXX SuiteSparse::libs
  PRIVATE entangle_warnings HDF5::HDF5 Mumps::seq)
target_compile_definitions(entangle_lib PUBLIC SPDLOG_FMT_EXTERNAL)

# Version and git commit, recorded in every output folder: written at every build
# (cmake/WriteVersion.cmake), so that they are those of the code built.
set(version_cpp ${CMAKE_CURRENT_BINARY_DIR}/core/version.cpp)
add_custom_target(entangle_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
          -DIN=${CMAKE_CURRENT_SOURCE_DIR}/core/version.cpp.in -DOUT=${version_cpp}
          -P ${PROJECT_SOURCE_DIR}/cmake/WriteVersion.cmake
  BYPRODUCTS ${version_cpp}
  COMMENT "entangle version and git commit")
add_dependencies(entangle_lib entangle_version)
target_sources(entangle_lib PRIVATE ${version_cpp})

foreach(module core geometry beam contact model solver sample io simulation)
  add_subdirectory(${module})
endforeach()
