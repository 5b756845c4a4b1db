# Finds MUMPS's sequential double-precision library (Debian's libmumps-seq-5.5 and
# libmumps-headers-dev; no MPI) and defines Mumps::seq.
find_path(MUMPS_INCLUDE_DIR dmumps_c.h)
# Debian's libmumps-seq-dev (the unversioned link) pulls in the MPI build and Open MPI: the
# versioned library of libmumps-seq-5.5 is enough to link against.
find_library(MUMPS_dmumps_LIBRARY NAMES dmumps_seq-5.5 dmumps_seq)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(MumpsSeq DEFAULT_MSG MUMPS_INCLUDE_DIR MUMPS_dmumps_LIBRARY)
if(MumpsSeq_FOUND AND NOT TARGET Mumps::seq)
  add_library(Mumps::seq INTERFACE IMPORTED)
  set_target_properties(Mumps::seq PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${MUMPS_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES "${MUMPS_dmumps_LIBRARY}")
endif()
