find_package(GTest REQUIRED)
include(GoogleTest)

# Pure isph tests: no LIGGGHTS.
file(GLOB ISPH_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/isph/*.cpp)
if(ISPH_TEST_SOURCES)
  add_executable(isph_unit_tests ${ISPH_TEST_SOURCES})
  target_link_libraries(isph_unit_tests PRIVATE isph GTest::gtest GTest::gtest_main isphdem_warnings)
  gtest_discover_tests(isph_unit_tests DISCOVERY_TIMEOUT 60)
endif()

# main() of the test executables run under mpirun.
add_library(mpi_gtest_main STATIC support/mpi_gtest_main.cpp)
target_link_libraries(mpi_gtest_main PUBLIC GTest::gtest MPI::MPI_CXX PRIVATE isphdem_warnings)

# Coupling tests run a LIGGGHTS instance inside the test; each is registered at 1, 2 and 4 ranks.
file(GLOB COUPLING_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/coupling/*.cpp)
add_executable(coupling_unit_tests ${COUPLING_TEST_SOURCES})
target_link_libraries(coupling_unit_tests PRIVATE coupling mpi_gtest_main isphdem_warnings)
foreach(np 1 2 4)
  add_test(NAME coupling_np${np}
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} --oversubscribe
                   $<TARGET_FILE:coupling_unit_tests>)
  set_tests_properties(coupling_np${np} PROPERTIES
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1"
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} TIMEOUT 300)
endforeach()

# MPI tests of isph (decomposition, halo, migration, distributed PPE): one executable, written to
# work at any rank count, registered at 1, 2 and 4 ranks (oversubscribed on small machines).
file(GLOB ISPH_MPI_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/isph_mpi/*.cpp)
# The fluid solver's decomposed runs (test_fluid_*: a few thousand particles, hundreds of steps)
# have their own executable and timeout, so that the infrastructure tests stay quick.
set(ISPH_FLUID_MPI_TEST_SOURCES ${ISPH_MPI_TEST_SOURCES})
list(FILTER ISPH_FLUID_MPI_TEST_SOURCES INCLUDE REGEX "/test_fluid_[^/]*\\.cpp$")
list(FILTER ISPH_MPI_TEST_SOURCES EXCLUDE REGEX "/test_fluid_[^/]*\\.cpp$")
set(isph_mpi_timeout 120)
# At 4 ranks on a 2-core machine the fluid suite runs oversubscribed: 31 s alone, but 656 s when
# another process took a core (the spinning ranks starve); 600 s was exceeded that way.
set(isph_fluid_mpi_timeout 1500)
foreach(suite isph_mpi isph_fluid_mpi)
  string(TOUPPER ${suite} SUITE)
  add_executable(${suite}_tests ${${SUITE}_TEST_SOURCES})
  target_link_libraries(${suite}_tests PRIVATE isph mpi_gtest_main isphdem_warnings)
  foreach(np 1 2 4)
    add_test(NAME ${suite}_np${np}
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} --oversubscribe
                     $<TARGET_FILE:${suite}_tests>)
    set_tests_properties(${suite}_np${np} PROPERTIES
      ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1"
      TIMEOUT ${${suite}_timeout})
  endforeach()
endforeach()
