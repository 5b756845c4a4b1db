# Finds CHOLMOD and UMFPACK (Debian's libsuitesparse-dev) and defines SuiteSparse::libs.
find_path(SUITESPARSE_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
foreach(lib cholmod umfpack amd colamd camd ccolamd suitesparseconfig)
  find_library(SUITESPARSE_${lib}_LIBRARY NAMES ${lib})
  list(APPEND SUITESPARSE_LIBRARIES ${SUITESPARSE_${lib}_LIBRARY})
endforeach()
find_library(SUITESPARSE_metis_LIBRARY NAMES metis)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(SuiteSparseLibs DEFAULT_MSG SUITESPARSE_INCLUDE_DIR
  SUITESPARSE_cholmod_LIBRARY SUITESPARSE_umfpack_LIBRARY)
if(SuiteSparseLibs_FOUND AND NOT TARGET SuiteSparse::libs)
  add_library(SuiteSparse::libs INTERFACE IMPORTED)
  set_target_properties(SuiteSparse::libs PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${SUITESPARSE_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES "${SUITESPARSE_LIBRARIES}")
endif()
