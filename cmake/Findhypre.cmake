# Findhypre: hypre 2.x (Debian libhypre-dev).
#   hypre_FOUND, imported target hypre::hypre
find_path(hypre_INCLUDE_DIR NAMES HYPRE.h PATH_SUFFIXES hypre DOC "directory holding HYPRE.h")
find_library(hypre_LIBRARY NAMES HYPRE DOC "the hypre library")
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(hypre
  REQUIRED_VARS hypre_LIBRARY hypre_INCLUDE_DIR
  REASON_FAILURE_MESSAGE "install Debian's libhypre-dev (scripts/setup does) or set hypre_ROOT")
if(hypre_FOUND AND NOT TARGET hypre::hypre)
  add_library(hypre::hypre UNKNOWN IMPORTED)
  set_target_properties(hypre::hypre PROPERTIES
    IMPORTED_LOCATION "${hypre_LIBRARY}"
    INTERFACE_SYSTEM_INCLUDE_DIRECTORIES "${hypre_INCLUDE_DIR}"
    INTERFACE_INCLUDE_DIRECTORIES "${hypre_INCLUDE_DIR}")
endif()
mark_as_advanced(hypre_INCLUDE_DIR hypre_LIBRARY)
