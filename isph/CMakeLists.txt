# The ISPH library. It knows nothing of LIGGGHTS: no LIGGGHTS header may be included here.
file(GLOB ISPH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(isph STATIC ${ISPH_SOURCES})
target_include_directories(isph PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(isph SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS})
target_link_libraries(isph PUBLIC Eigen3::Eigen MPI::MPI_CXX hypre::hypre ${HDF5_C_LIBRARIES}
                      PRIVATE isphdem_warnings)
# isph code is held to -Wshadow too; LIGGGHTS styles are not (their constructors shadow Pointers::lmp by convention)
target_compile_options(isph PRIVATE -Wshadow)
if(OpenMP_CXX_FOUND)
  target_link_libraries(isph PUBLIC OpenMP::OpenMP_CXX)
endif()
set_target_properties(isph PROPERTIES POSITION_INDEPENDENT_CODE ON)
# The pair pass of the surface normals (Eq. (62), terzaghi.cpp) is written for the vectoriser:
# std::sqrt may set errno only for a negative argument, which a squared distance never is, and
# the kernel's two pieces are both evaluated and one selected, which the vectoriser does only
# when it may assume that no floating-point operation traps. Neither option changes a value
# (IEEE arithmetic as before; no reassociation, no contraction).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/terzaghi.cpp PROPERTIES
                            COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
