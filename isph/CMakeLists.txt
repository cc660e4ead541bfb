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
