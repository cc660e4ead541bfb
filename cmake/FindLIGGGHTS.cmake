# FindLIGGGHTS: the LIGGGHTS-PUBLIC 3.8 library as Debian ships it (libliggghts-dev).
#   LIGGGHTS_FOUND, LIGGGHTS_INCLUDE_DIR, LIGGGHTS_LIBRARY, imported target LIGGGHTS::LIGGGHTS
find_path(LIGGGHTS_INCLUDE_DIR NAMES lammps.h modify.h PATH_SUFFIXES liggghts
  DOC "directory holding lammps.h and modify.h of LIGGGHTS")
find_library(LIGGGHTS_LIBRARY NAMES liggghts DOC "the LIGGGHTS shared library")
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(LIGGGHTS
  REQUIRED_VARS LIGGGHTS_LIBRARY LIGGGHTS_INCLUDE_DIR
  REASON_FAILURE_MESSAGE "install Debian's libliggghts-dev (scripts/setup does) or set LIGGGHTS_ROOT")
if(LIGGGHTS_FOUND AND NOT TARGET LIGGGHTS::LIGGGHTS)
  add_library(LIGGGHTS::LIGGGHTS UNKNOWN IMPORTED)
  # SYSTEM: LIGGGHTS headers are not warning-clean; our own code still builds with -Werror.
  set_target_properties(LIGGGHTS::LIGGGHTS PROPERTIES
    IMPORTED_LOCATION "${LIGGGHTS_LIBRARY}"
    INTERFACE_SYSTEM_INCLUDE_DIRECTORIES "${LIGGGHTS_INCLUDE_DIR}"
    INTERFACE_INCLUDE_DIRECTORIES "${LIGGGHTS_INCLUDE_DIR}")
endif()
mark_as_advanced(LIGGGHTS_INCLUDE_DIR LIGGGHTS_LIBRARY)
